"""The shaped reward R_p (Eq. R_p, trap reading of docs/design.md §7) on a finite product.

One number per product choice c at x = (s, q, v), with automaton edge e and target q':
``r_d`` if q' is a trap; else ``r_g`` if b_v(e) = 1; else ``r_n · d(s, E_{q,v})``.
Letter choices read σ = L(s); ε-choices use the ε-edge's mark (``marked_eps``). Two trap
semantics: ``"terminate"`` (Algorithm 2 line 12, and ``ProductEnv``: entering a trap pays r_d
once and ends the episode, so every choice of a trap state pays 0 and the trap states are
absorbing) and ``"absorb"`` (trap states keep paying r_d).

:func:`potential_reward` is the other reward kind (issue 14, proofs/theorem.md §5), from the
same code as the car env (``ltlcert.automata.reward_kinds``): per choice c at x, the accepting
reward r_g (1 − γ_B) and discount Γ(c) = γ_B on progress choices (0 and γ elsewhere), plus the
expected shaping Γ(c) Σ_x' P(c, x') Φ(x') − Φ(x), Φ = 0 at trap states (absorbing, reward 0:
the terminal states of the episode). r_d is not paid, so both trap semantics coincide.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ltlcert.automata.reward_kinds import (accepting_discount, level_table, potential,
                                           potential_step)
from ltlcert.errors import ModelError
from ltlcert.mdp.product import ProductMDP

__all__ = ["ShapedReward", "Marks", "shaped_reward", "marks_of", "state_distances",
           "workspace_distances", "TRAP_SEMANTICS", "PotentialReward", "potential_reward",
           "state_potential", "progress_choices"]

TRAP_SEMANTICS = ("terminate", "absorb")


@dataclass(frozen=True, eq=False)
class Marks:
    """The annotation the reward needs (an ``AnnotatedLDBA`` or a variant of Algorithm 1).

    marked : (2**m, n, 2**k) bool — b_v on letter edges (row v = 0 unused).
    marked_eps : (2**m, n_eps) bool — b_v on ε-edges, in ``ldba.eps_edges()`` order.
    trap : (n,) bool — automaton traps (exact, over Σ_W).
    e_letters : (2**m, n, 2**k) bool — letters σ with a b_v-marked edge out of q.
    """

    marked: np.ndarray
    marked_eps: np.ndarray
    trap: np.ndarray
    e_letters: np.ndarray


@dataclass(frozen=True, eq=False)
class ShapedReward:
    """R_p per product choice and the pieces it is made of (all (n_choices,))."""

    reward: np.ndarray
    kind: np.ndarray          # 0 = r_n·d, 1 = r_g, 2 = r_d, 3 = after a trap (terminate: 0)
    distance: np.ndarray      # d(s, E_{q,v}) (also where unused)
    progress: np.ndarray      # Lemma 1: an F_i edge with v[i] = 1
    r_g: float
    r_n: float
    r_d: float
    trap_semantics: str

    @property
    def is_rg(self) -> np.ndarray:
        return self.kind == 1

    @property
    def d_max(self) -> float:
        """Largest d over the choices paying r_n·d (0 if none)."""
        used = self.kind == 0
        return float(self.distance[used].max()) if used.any() else 0.0

    @property
    def M(self) -> float:
        """max(|r_n| d_max, |r_d|): every reward is ≥ −M (theorem.md §1)."""
        return max(abs(self.r_n) * self.d_max, abs(self.r_d))


def marks_of(annotated) -> Marks:
    """The :class:`Marks` of an ``AnnotatedLDBA`` (ltlcert.automata.annotate)."""
    return Marks(np.asarray(annotated.marked(), dtype=bool),
                 np.asarray(annotated.marked_eps(), dtype=bool).reshape(
                     1 << annotated.ldba.n_acc, -1),
                 np.asarray(annotated.trap, dtype=bool),
                 np.asarray(annotated.e_letters(), dtype=bool))


def _eps_index(ldba) -> np.ndarray:
    """(n, n) int: index of the ε-edge q → q' in ``ldba.eps_edges()`` (-1 if none)."""
    n = ldba.n_states
    idx = np.full((n, n), -1, dtype=np.int64)
    edges = ldba.eps_edges()
    if edges.size:
        idx[edges[:, 0], edges[:, 1]] = np.arange(len(edges))
    return idx


def shaped_reward(prod: ProductMDP, marks: Marks, distance: np.ndarray, *, r_g: float,
                  r_n: float, r_d: float = 0.0, trap_semantics: str = "terminate") -> ShapedReward:
    """R_p for every choice of ``prod`` (Eq. R_p).

    Parameters
    ----------
    prod : ProductMDP
    marks : Marks — see :func:`marks_of`.
    distance : ndarray (2**m, n_q, n_s) — d(s, E_{q,v}) per V, automaton state and MDP state
        (see :func:`state_distances`, :func:`workspace_distances`).
    r_g, r_n, r_d : float — need r_g > 0, r_n ≤ 0, r_d ≤ 0 (theorem.md §1).
    """
    if not (r_g > 0 and r_n <= 0 and r_d <= 0):
        raise ModelError(f"the audit needs r_g > 0, r_n ≤ 0, r_d ≤ 0; got r_g={r_g}, "
                         f"r_n={r_n}, r_d={r_d}")
    if trap_semantics not in TRAP_SEMANTICS:
        raise ModelError(f"trap_semantics must be one of {TRAP_SEMANTICS}, got {trap_semantics!r}")
    if not prod.tracks_v and prod.ldba.n_acc > 1:
        # b(e) and E depend on V once m ≥ 2: a product without V would pay r_g for sets
        # already visited (and Lemma 1's progress would be wrong).
        raise ModelError(f"R_p needs V: the LDBA has {prod.ldba.n_acc} acceptance sets, build "
                         f"the product with track_v=True")
    cs = prod.choice_state
    s, q, v = prod.state_s[cs], prod.state_q[cs], prod.state_v[cs]
    if not prod.tracks_v:
        v = np.full_like(v, prod.full_v)
    sigma, q2 = prod.choice_letter, prod.choice_q_next
    eps = prod.is_epsilon
    marked = marks.marked[v, q, sigma]
    if eps.any():
        e_idx = _eps_index(prod.ldba)[q[eps], q2[eps]]
        marked[eps] = marks.marked_eps[v[eps], e_idx]
    dist = np.asarray(distance)[v, q, s]
    dist = np.where(np.isfinite(dist), dist, 0.0)
    kind = np.where(marks.trap[q2], 2, np.where(marked, 1, 0))
    if trap_semantics == "terminate":
        kind = np.where(marks.trap[q], 3, kind)
    reward = np.select([kind == 0, kind == 1, kind == 2], [r_n * dist, r_g, r_d], 0.0)
    acc = prod.choice_acc
    progress = ~eps & ((acc & v) != 0)
    return ShapedReward(reward, kind, dist, progress, float(r_g), float(r_n), float(r_d),
                        trap_semantics)


def progress_choices(prod: ProductMDP) -> np.ndarray:
    """(n_choices,) bool: Lemma 1's progress choices (a letter edge of some F_i with v[i] = 1)."""
    v = prod.state_v[prod.choice_state]
    if not prod.tracks_v:
        v = np.full_like(v, prod.full_v)
    return ~prod.is_epsilon & ((prod.choice_acc & v) != 0)


@dataclass(frozen=True, eq=False)
class PotentialReward:
    """The potential reward per product choice: ``reward`` and ``discount`` Γ (n_choices,),
    ``progress`` (n_choices,), ``phi`` Φ per product state (n,), γ and γ_B."""

    reward: np.ndarray
    discount: np.ndarray
    progress: np.ndarray
    phi: np.ndarray
    r_g: float
    gamma: float
    gamma_b: float

    @property
    def tie_tol(self) -> float:
        """A tie tolerance on the scale of the values: every value lies in
        [−max|Φ|, r_g + max|Φ|] (v − Φ with v ∈ [0, r_g], Ng et al.), while max|R|/(1 − γ),
        ``optimal_policy``'s default scale, grows without bound as γ → 1 once Φ ≠ 0."""
        return 1e-9 * max(1.0, self.r_g + float(np.abs(self.phi).max(initial=0.0)))


def state_potential(prod: ProductMDP, trap: np.ndarray, sweep: np.ndarray,
                    distance: np.ndarray, *, r_g: float, shaping: float,
                    diameter: float | None = None) -> np.ndarray:
    """Φ(s, q, v) per product state (n,): ``reward_kinds.potential`` of the level h_v(q)
    (from Algorithm 1's ``sweep``) and d(s, E_{q,v}); 0 at trap states. ``diameter``: the
    distance scale D (a car abstraction: its workspace's, as the env uses); None: the
    largest finite distance in ``distance`` (1 if there is none)."""
    lv, top = level_table(sweep)
    s, q, v = prod.state_s, prod.state_q, prod.state_v
    if not prod.tracks_v:
        v = np.full_like(v, prod.full_v)
    d = np.asarray(distance)[v, q, s]
    d = np.where(np.isfinite(d), d, 0.0)
    if diameter is None:
        diameter = float(d.max(initial=0.0)) or 1.0
    phi = potential(lv[v, q], d, r_g=r_g, shaping=shaping, top=top, diameter=diameter)
    return np.where(np.asarray(trap, bool)[q], 0.0, phi)


def potential_reward(prod: ProductMDP, marks: Marks, distance: np.ndarray, sweep: np.ndarray,
                     *, r_g: float, gamma: float, shaping: float = 1.0,
                     diameter: float | None = None,
                     ends: np.ndarray | None = None) -> PotentialReward:
    """The potential reward of every choice of ``prod`` (module docstring).

    Parameters
    ----------
    prod, marks, distance : as for :func:`shaped_reward` (only ``marks.trap`` is read).
    sweep : (m, n_q) int — ``AnnotatedLDBA.sweep`` (Algorithm 1's levels; −1 = never).
    r_g : float > 0; gamma : float in (0, 1); shaping : κ ≥ 0.
    diameter : the distance scale D of Φ (:func:`state_potential`).
    ends : (n_choices,) bool, optional — choices that complete an acceptance round and end
        the episode (``end_on_acceptance``; ``ltlcert.certify.episodes.round_choices``): they
        pay r_g − Φ(x), with Φ(x') = 0, as in the env. None: infinite runs.
    """
    if not (r_g > 0 and shaping >= 0):
        raise ModelError(f"the potential reward needs r_g > 0 and shaping ≥ 0; got "
                         f"r_g={r_g}, shaping={shaping}")
    if not 0.0 < gamma < 1.0:
        raise ModelError(f"gamma must be in (0, 1), got {gamma}")
    if not prod.tracks_v and prod.ldba.n_acc > 1:
        raise ModelError(f"the potential reward needs V: the LDBA has {prod.ldba.n_acc} "
                         "acceptance sets, build the product with track_v=True")
    phi = state_potential(prod, marks.trap, sweep, distance, r_g=r_g, shaping=shaping,
                          diameter=diameter)
    cs = prod.choice_state
    progress = progress_choices(prod)
    at_trap = np.asarray(marks.trap, bool)[prod.state_q[cs]]
    ends = (np.zeros(prod.n_choices, dtype=bool) if ends is None
            else np.asarray(ends, dtype=bool) & ~at_trap)
    reward, discount = potential_step(progress & ~at_trap, phi[cs], prod.transitions @ phi,
                                      ends, ends, r_g=r_g, gamma=gamma)
    return PotentialReward(reward, discount, progress, phi, float(r_g), float(gamma),
                           accepting_discount(gamma))


def state_distances(positions: np.ndarray, state_letters: np.ndarray,
                    e_letters: np.ndarray, block: np.ndarray | None = None) -> np.ndarray:
    """d(s, E_{q,v}) for an abstract MDP whose states have planar ``positions`` (n_s, 2).

    E_{q,v} is the set of states whose letter is in ``e_letters[v, q]``; d = 0 where E is
    empty (as in ``ProductEnv``). ``block`` (n_s,) int, optional: only states of the same block
    count (disjoint MDPs side by side). Returns (2**m, n_q, n_s).
    """
    pos = np.asarray(positions, dtype=np.float64)
    if block is not None:        # one small problem per block (states of a block contiguous)
        block = np.asarray(block)
        cuts = np.flatnonzero(np.diff(block)) + 1
        parts = [state_distances(p, sl, e_letters) for p, sl in
                 zip(np.split(pos, cuts), np.split(np.asarray(state_letters), cuts))]
        return np.concatenate(parts, axis=2)
    pair = np.sqrt(((pos[:, None, :] - pos[None, :, :]) ** 2).sum(-1))       # (n_s, n_s)
    in_e = e_letters[:, :, state_letters]                                     # (V, n_q, n_s)
    big = np.where(in_e[:, :, None, :], pair[None, None], np.inf)             # (V, n_q, s, s'')
    d = big.min(axis=3)
    return np.where(np.isfinite(d), d, 0.0)


def workspace_distances(annotated, workspace, xy: np.ndarray) -> np.ndarray:
    """d(s, E_{q,v}) from positions ``xy`` (n_s, 2) via the workspace's cube distances.

    E's guard is ``annotated.e_cubes(q, v)`` (unrealizable letters as don't-cares); the
    distance to a cube ignores its negative literals (docs/design.md §7). d = 0 where E is empty.
    Returns (2**m, n_q, n_s).
    """
    ldba = annotated.ldba
    n_v, n_q = 1 << ldba.n_acc, ldba.n_states
    out = np.zeros((n_v, n_q, len(xy)))
    for v in range(1, n_v):
        for q in range(n_q):
            cubes = annotated.e_cubes(q, v)
            if cubes:
                out[v, q] = workspace.guard_distance(xy, cubes, ldba.aps)
    return np.where(np.isfinite(out), out, 0.0)
