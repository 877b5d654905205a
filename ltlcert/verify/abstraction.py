"""Boxes × automaton states → nondeterministic multi-step transitions (issue 13, item 1).

An abstract state is (leaf box B, s) with s = (q, V) a state of the annotated LDBA's product
with the V vector (``ltlcert.envs.product_env``'s semantics: the automaton reads the label of
the *current* car state, q' = δ(q, L(s_t)), V' = next_v[V, q, L(s_t)]).

**Progress: multi-step transitions with the policy re-bounded at every step** (``hold`` = K).
One control step moves the car 0.1 at most, less than a box, so one-step transitions would
loop on every box. A transition from (B, s) instead follows the *set* of product states
reachable in K car steps, one box per automaton state ("slot"):

1. slot s starts with the box B;
2. at each step, for every occupied slot (q, V) with box R: the controller's actions over R
   (at this q and V) are bounded and, for every letter σ that R can carry
   (:func:`box_letters`), the successor box of the part of R labelled σ
   (:func:`letter_box`; :mod:`~ltlcert.verify.successors`) is merged (interval hull) into
   the slot δ((q, V), σ) — so a box straddling a region's edge sends only its outside part
   on in the old automaton state;
3. a slot whose q is a trap makes the transition *fail*; in co-safety mode a slot whose q is
   an accepting sink (every letter loops there and the loop is in every F_i) is *accepted*
   and dropped (success is then certain: every later step takes an accepting edge);
4. after K steps, the successors are every (leaf meeting the slot's box, slot).

Every car trajectory of K steps from a state of B in s, under the controller, stays in these
boxes (each step's box contains all states reachable so far in that automaton state), so the
abstraction over-approximates the closed loop; since the box after K steps has moved K·0.1·v,
it leaves B when the car moves, and transitions make progress. For recurrence (Büchi mode,
no accepting sink) a slot also carries a flag: a round of V completed on the way.

Labels are over-approximated: a box can carry letter σ if σ is realizable, every region of
σ meets the box and every region containing the box is in σ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ltlcert.errors import ConfigError
from ltlcert.verify.successors import successor_box, successor_box_mean_value

__all__ = ["AutomatonTables", "box_letters", "letter_box", "MacroSteps", "macro_steps",
           "DIRECTIONS"]

#: Unit directions u (D, 2) along which each transition's least move per car step, u · Δp, is
#: bounded (``MacroSteps.progress``): the progress measure of
#: :func:`~ltlcert.verify.fixpoint.bounded_attractor`.
DIRECTIONS = np.stack([np.cos(np.arange(16) * np.pi / 8), np.sin(np.arange(16) * np.pi / 8)], 1)


@dataclass(frozen=True)
class AutomatonTables:
    """The product of the annotated LDBA with V as dense tables over slots.

    States s = q·full + (V − 1) for V ∈ 1 … full; in Büchi mode slots are s + n_s·flag.

    Attributes
    ----------
    n_s, n_slots : product states and slots.
    q_of, v_of : (n_s,) int — q and V of each state.
    next_slot : (n_slots, 2**k) int — successor slot on each letter.
    trap, sink : (n_slots,) bool — q is a trap / an accepting sink.
    letters : (2**k,) bool — Σ_W.
    buchi : bool — no accepting sink: slots carry the round flag.
    initial : int — the state of (q₀, V full).
    """

    n_s: int
    n_slots: int
    q_of: np.ndarray
    v_of: np.ndarray
    next_slot: np.ndarray
    trap: np.ndarray
    sink: np.ndarray
    letters: np.ndarray
    buchi: bool
    initial: int
    region_lo: np.ndarray
    region_hi: np.ndarray

    @classmethod
    def from_task(cls, task) -> "AutomatonTables":
        ldba, ann, ws = task.ldba, task.annotated, task.workspace
        if any(len(e) for e in ldba.eps):
            raise ConfigError("the LDBA has ε-edges: the critic's choice of ε-jumps is not "
                              "bounded by ltlcert.verify yet; certify a formula whose "
                              "translation has none")
        full, n_q = ann.full, ldba.n_states
        letters = np.asarray(ann.letters, dtype=bool)
        nxt = np.asarray(ldba.next, dtype=np.int64)                  # (n_q, 2**k)
        accb = np.asarray(ldba.acc_bits(), dtype=np.int64)           # (n_q, 2**k)
        nv = np.asarray(ann.next_v(), dtype=np.int64)                # (2**m, n_q, 2**k)
        q_of = np.repeat(np.arange(n_q), full)
        v_of = np.tile(np.arange(1, full + 1), n_q)
        next_s = nxt[q_of] * full + nv[v_of, q_of] - 1               # (n_s, 2**k)
        rounds = (v_of[:, None] & ~accb[q_of]) == 0
        loops = (nxt == np.arange(n_q)[:, None]) & (accb == full)
        sink_q = np.where(letters[None], loops, True).all(axis=1)
        trap_q = np.asarray(ann.trap, dtype=bool)
        buchi = not sink_q.any()
        n_s = n_q * full
        if buchi:
            flag = np.arange(2 * n_s) >= n_s
            base = np.arange(2 * n_s) % n_s
            next_slot = next_s[base] + n_s * (flag[:, None] | rounds[base])
            trap, sink = trap_q[q_of][base], np.zeros(2 * n_s, dtype=bool)
        else:
            next_slot, trap, sink = next_s, trap_q[q_of], sink_q[q_of]
        idx = ws._ap_indices(ldba.aps)
        return cls(n_s, len(next_slot), q_of, v_of, next_slot, trap, sink, letters, buchi,
                   int(ldba.initial) * full + full - 1, ws._lo[idx], ws._hi[idx])

    def state_of_slot(self, slot: np.ndarray) -> np.ndarray:
        return np.asarray(slot) % self.n_s


def box_letters(tables: AutomatonTables, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(N, 2**k) bool: the letters a box [lo, hi] (N, ≥2) can carry (over-approximation)."""
    p_lo, p_hi = lo[:, None, :2], hi[:, None, :2]
    meets = ((p_lo <= tables.region_hi) & (p_hi >= tables.region_lo)).all(axis=2)
    inside = ((p_lo >= tables.region_lo) & (p_hi <= tables.region_hi)).all(axis=2)
    w = np.int64(1) << np.arange(meets.shape[1], dtype=np.int64)
    meet_mask, in_mask = meets @ w, inside @ w
    sigma = np.arange(len(tables.letters), dtype=np.int64)
    ok = ((sigma[None] & ~meet_mask[:, None]) == 0) & ((in_mask[:, None] & ~sigma[None]) == 0)
    return ok & tables.letters[None]


def letter_box(tables: AutomatonTables, lo: np.ndarray, hi: np.ndarray, sigma: int
               ) -> tuple[np.ndarray, np.ndarray]:
    """A box containing every state of [lo, hi] (N, 3) whose label is σ: the box cut to
    the regions of σ, then, for each region not in σ that spans the box across x (or y), cut
    to the side of it that the box reaches beyond (closed regions: a state carrying σ is
    strictly outside them). Boxes that σ cannot label are returned unchanged (they are only
    passed for letters ``box_letters`` allows)."""
    lo, hi = lo.copy(), hi.copy()
    for r in range(len(tables.region_lo)):
        rl, rh = tables.region_lo[r], tables.region_hi[r]
        if sigma >> r & 1:
            lo[:, :2], hi[:, :2] = np.maximum(lo[:, :2], rl), np.minimum(hi[:, :2], rh)
            continue
        for d in (0, 1):
            o = 1 - d
            spans = (rl[o] <= lo[:, o]) & (rh[o] >= hi[:, o])   # r covers the box along o
            left = spans & (rl[d] <= lo[:, d]) & (rh[d] < hi[:, d])
            right = spans & (rh[d] >= hi[:, d]) & (rl[d] > lo[:, d])
            lo[:, d] = np.where(left, np.maximum(lo[:, d], rh[d]), lo[:, d])
            hi[:, d] = np.where(right, np.minimum(hi[:, d], rl[d]), hi[:, d])
    bad = (lo[:, :2] > hi[:, :2]).any(axis=1)      # σ impossible: keep a degenerate box
    hi[bad, :2] = lo[bad, :2] = np.minimum(lo[bad, :2], hi[bad, :2])
    return lo, hi


@dataclass
class MacroSteps:
    """Transitions of N abstract states (box, state).

    Attributes
    ----------
    fail : (N,) bool — some path may enter a trap.
    accept_step : (N,) int — the last step at which a slot was accepted (0: none).
    end_lo, end_hi : (N, n_slots, 3) — the boxes after ``hold`` steps.
    end_valid : (N, n_slots) bool — slots occupied after ``hold`` steps.
    progress : (N, D) — a lower bound of u · (p' − p) over every car step of the transition
        (every slot, every state of its box), for each direction u of :data:`DIRECTIONS`.
    hold : int
    """

    fail: np.ndarray
    accept_step: np.ndarray
    end_lo: np.ndarray
    end_hi: np.ndarray
    end_valid: np.ndarray
    progress: np.ndarray
    hold: int

    @classmethod
    def failing(cls, n: int, hold: int, n_slots: int) -> "MacroSteps":
        """``n`` abstract states given up as failing (e.g. not computed before a deadline)."""
        return cls(np.ones(n, dtype=bool), np.zeros(n, dtype=np.int64),
                   np.zeros((n, n_slots, 3)), np.zeros((n, n_slots, 3)),
                   np.zeros((n, n_slots), dtype=bool), np.zeros((n, len(DIRECTIONS))), hold)

    @classmethod
    def concat(cls, parts: list["MacroSteps"], hold: int, n_slots: int) -> "MacroSteps":
        if not parts:
            return cls.failing(0, hold, n_slots)
        return cls(*(np.concatenate([getattr(p, f) for p in parts]) for f in _FIELDS), hold)

    def take(self, idx: np.ndarray) -> "MacroSteps":
        return MacroSteps(*(getattr(self, f)[idx] for f in _FIELDS), self.hold)


_FIELDS = ("fail", "accept_step", "end_lo", "end_hi", "end_valid", "progress")


def _step(controller, lo, hi, q, v, **dyn):
    """Successor boxes and moves of N boxes under the controller: mean-value form when the
    controller gives its Jacobian, natural interval extension otherwise."""
    if hasattr(controller, "bounds_with_jacobian"):
        alo, ahi, jlo, jhi, err = controller.bounds_with_jacobian(lo, hi, q, v)
        c = 0.5 * (lo + hi)
        calo, cahi = controller.action_bounds(c, c, q, v)
        return successor_box_mean_value(lo, hi, alo, ahi, jlo, jhi, err, calo, cahi, **dyn)
    alo, ahi = controller.action_bounds(lo, hi, q, v)
    return successor_box(lo, hi, alo, ahi, displacement=True, **dyn)


def macro_steps(controller, tables: AutomatonTables, lo: np.ndarray, hi: np.ndarray,
                state: np.ndarray, hold: int, *, dt: float, integrator: str, bounds,
                cell: np.ndarray | None = None, max_span: float = np.inf) -> MacroSteps:
    """The ``hold``-step transitions of N abstract states (module docstring).

    Parameters
    ----------
    controller : :class:`~ltlcert.verify.controllers.Controller`
    tables : AutomatonTables
    lo, hi : (N, 3) boxes; state : (N,) product states s (slot s, flag 0).
    hold : K ≥ 1.
    dt, integrator, bounds : the car's dynamics (as the env's).
    cell, max_span : a transition whose slot boxes, measured in cells of size ``cell`` (3,),
        span more than ``max_span`` cells in total at some step is given up as failing (it
        could not be certified; this only saves work).
    """
    n, k = len(lo), tables.n_slots
    cur_lo, cur_hi = np.zeros((n, k, 3)), np.zeros((n, k, 3))
    valid = np.zeros((n, k), dtype=bool)
    rows = np.arange(n)
    cur_lo[rows, state], cur_hi[rows, state], valid[rows, state] = lo, hi, True
    fail = tables.trap[state].copy()
    accept_step = np.zeros(n, dtype=np.int64)
    progress = np.full((n, len(DIRECTIONS)), np.inf)
    valid[fail] = False
    for j in range(int(hold)):
        i, sl = np.nonzero(valid)
        if not len(i):
            break
        blo, bhi = cur_lo[i, sl], cur_hi[i, sl]
        s = tables.state_of_slot(sl)
        can = box_letters(tables, blo, bhi)
        new_lo, new_hi = np.full((n, k, 3), np.inf), np.full((n, k, 3), -np.inf)
        new_valid = np.zeros((n, k), dtype=bool)
        for sigma in np.flatnonzero(tables.letters):
            sel = np.flatnonzero(can[:, sigma])
            tgt, ii = tables.next_slot[sl[sel], sigma], i[sel]
            fail[ii[tables.trap[tgt]]] = True
            accept_step[ii[tables.sink[tgt]]] = j + 1
            keep = ~tables.trap[tgt] & ~tables.sink[tgt]
            sel, ii, tgt = sel[keep], ii[keep], tgt[keep]
            if not len(sel):
                continue
            # only the states of the box that carry σ take this branch
            rlo, rhi = letter_box(tables, blo[sel], bhi[sel], int(sigma))
            plo, phi, mlo, mhi = _step(controller, rlo, rhi, tables.q_of[s[sel]],
                                       tables.v_of[s[sel]], dt=dt, integrator=integrator,
                                       bounds=bounds)
            # least u · move over the box: per component, the smaller of u_c·lo and u_c·hi
            least = np.minimum(mlo[:, None, :] * DIRECTIONS[None],
                               mhi[:, None, :] * DIRECTIONS[None]).sum(axis=2)
            np.minimum.at(progress, ii, least)
            np.minimum.at(new_lo, (ii, tgt), plo)
            np.maximum.at(new_hi, (ii, tgt), phi)
            new_valid[ii, tgt] = True
        cur_lo, cur_hi = np.where(new_valid[..., None], new_lo, 0.0), \
            np.where(new_valid[..., None], new_hi, 0.0)
        if cell is not None:
            span = np.prod((new_hi - new_lo) / cell + 2, axis=2)
            fail |= np.where(new_valid, span, 0.0).sum(axis=1) > max_span
        valid = new_valid & ~fail[:, None]
    return MacroSteps(fail, accept_step, cur_lo, cur_hi, valid & ~fail[:, None], progress,
                      int(hold))
