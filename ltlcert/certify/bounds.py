"""The constants of the corrected theorem on an instance (proofs/theorem.md §3–4).

* :func:`lure_count` — C(x) per product state (H_C): the largest number of r_g-choices on a
  path from x that can still be continued into a non-accepting run (+inf if unbounded).
* :func:`keep_set` — 𝒢, the greatest set where r_g can be collected at every step forever.
* :func:`reach_profile` — p_k(x) = max probability of being in 𝒢 at step k, k = 0..K.
* :func:`theorem_bound` — r_g*(x) and γ*(x; r_g) of Theorem A from C, p_k and M.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ltlcert.mdp.model import FiniteMDP
from ltlcert.mdp.product import reachable_states

__all__ = ["Lure", "lure_count", "keep_set", "reach_profile", "theorem_bound", "Bound",
           "gamma_root"]


def _edges(mdp: FiniteMDP, choices: np.ndarray | None = None):
    """(src, dst, choice) of every positive-probability step through allowed choices."""
    er = mdp.entry_rows()
    keep = slice(None) if choices is None else choices[er]
    return mdp.choice_state[er][keep], mdp.transitions.indices[keep].astype(np.int64), er[keep]


def _graph(n: int, src: np.ndarray, dst: np.ndarray) -> sp.csr_matrix:
    return sp.csr_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(n, n))


@dataclass(frozen=True, eq=False)
class Lure:
    """Lure structure (theorem.md §3–4).

    C : (n,) float — C'(x): most r_g-choices *outside* cycles on a path from x that can be
        continued into a non-accepting run (−inf where no such run exists).
    cyclic_rg : (n_choices,) bool — r_g-choices on a cycle of such paths (lure cycles).
    reaches_cycle : (n,) bool — x reaches a lure cycle (then H_C fails at x).
    ell : float — min number of steps between two lure-cycle r_g-choices on a path (+inf if
        there is no lure cycle).
    """

    C: np.ndarray
    cyclic_rg: np.ndarray
    reaches_cycle: np.ndarray
    ell: float


def lure_count(mdp: FiniteMDP, is_rg: np.ndarray, progress: np.ndarray) -> Lure:
    """The lure structure of a product (vectorised graph searches, no loop over states).

    N = states from which an infinite non-accepting path exists (they reach a cycle of
    non-progress steps); H = the graph of steps inside N. An r_g-step is *cyclic* if it lies in
    a strongly connected component of H. C'(x) counts the other r_g-steps layer by layer:
    L_0 = N, L_{j+1} = states reaching, in H, a non-cyclic r_g-step into L_j.
    """
    n = mdp.n_states
    src, dst, ch = _edges(mdp)
    np_mask = ~progress[ch]
    g0 = _graph(n, src[np_mask], dst[np_mask])
    n_comp, comp = csgraph.connected_components(g0, directed=True, connection="strong")
    size = np.bincount(comp, minlength=n_comp)
    self_loop = np.zeros(n_comp, dtype=bool)
    loops = np_mask & (src == dst)
    self_loop[comp[src[loops]]] = True
    cyclic = (size > 1) | self_loop
    in_n = reachable_states(_graph(n, dst, src), np.flatnonzero(cyclic[comp]))
    inside = in_n[src] & in_n[dst]
    h = _graph(n, src[inside], dst[inside])
    _, hc = csgraph.connected_components(h, directed=True, connection="strong")
    rg_step = inside & is_rg[ch]
    cyc_step = rg_step & (hc[src] == hc[dst])
    cyclic_rg = np.bincount(ch[cyc_step], minlength=mdp.n_choices) > 0
    rev = _graph(n, dst[inside], src[inside])
    u = np.unique(src[cyc_step])
    reaches = reachable_states(rev, u) & in_n if u.size else np.zeros(n, bool)
    ell = np.inf
    if u.size:
        # shortest H-path from the target of a cyclic r_g-step back to a state having one
        dist = _distance_to(h, u)
        ell = 1.0 + float(dist[dst[cyc_step]].min())
    count = np.where(in_n, 0.0, -np.inf)
    layer, plain = in_n, rg_step & ~cyc_step
    for j in range(1, n + 2):
        seeds = np.unique(src[plain & layer[dst]])
        if not seeds.size:
            break
        layer = reachable_states(rev, seeds) & in_n
        count[layer] = j
    return Lure(count, cyclic_rg, reaches, ell)


def _distance_to(graph: sp.csr_matrix, targets: np.ndarray) -> np.ndarray:
    """(n,) number of steps from each state to the nearest target along ``graph`` (inf if none)."""
    n = graph.shape[0]
    rev = graph.T.tocsr()
    indptr = np.concatenate([rev.indptr, [rev.indptr[-1] + targets.size]])
    indices = np.concatenate([rev.indices, targets]).astype(np.int32)
    g = sp.csr_matrix((np.ones(indices.size), indices, indptr), shape=(n + 1, n + 1))
    d = csgraph.shortest_path(g, indices=n, unweighted=True, directed=True)
    return d[:n] - 1.0


def keep_set(mdp: FiniteMDP, is_rg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(𝒢 (n,) bool, keep (n_choices,) bool): greatest fixpoint of "has an r_g-choice whose
    successors all lie in 𝒢"; ``keep`` marks those choices."""
    inside = np.ones(mdp.n_states, dtype=bool)
    while True:
        stays = np.asarray(mdp.transitions @ inside.astype(np.float64)).ravel() >= 1 - 1e-12
        keep = is_rg & stays & inside[mdp.choice_state]
        new = np.bincount(mdp.choice_state[keep], minlength=mdp.n_states) > 0
        if np.array_equal(new, inside):
            return inside, keep
        inside = new


def reach_profile(mdp: FiniteMDP, target: np.ndarray, k_max: int):
    """Yield (k, p_k) for k = 0..k_max: p_k(x) = max probability to be in ``target`` (a set
    that can be kept surely) at step k, by finite-horizon value iteration."""
    u = target.astype(np.float64)
    starts = mdp.row_groups[:-1]
    yield 0, u
    for k in range(1, k_max + 1):
        u = np.maximum(np.maximum.reduceat(mdp.transitions @ u, starts), target)
        yield k, u


def gamma_root(p: np.ndarray, k: int, r_g: float, M: float, C: np.ndarray,
               ell: np.ndarray | float = np.inf, iters: int = 60) -> np.ndarray:
    """inf{γ ∈ [0, 1) : f(γ) > 0} for (★'): f(γ) = p(r_g + M)γ^k − M − (1 − γ) r_g (C +
    [ℓ<∞]/(1 − γ^ℓ)) — the root in (0, 1) when f(0) < 0, else 0 — by vectorised bisection
    (f is increasing); +inf where f(1⁻) ≤ 0 or C = +inf."""
    p, C, ell = np.broadcast_arrays(np.asarray(p, float), np.asarray(C, float),
                                    np.asarray(ell, float))
    cyc = np.isfinite(ell)
    e = np.where(cyc, ell, 1.0)
    ok = (p * (r_g + M) - M - np.where(cyc, r_g / e, 0.0) > 0) & np.isfinite(C)
    lo, hi = np.zeros(p.shape), np.ones(p.shape)
    Cf = np.where(np.isfinite(C), C, 0.0)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            lure = np.where(cyc, (1 - mid) / (1 - mid ** e), 0.0)
        f = p * (r_g + M) * mid ** k - M - r_g * ((1 - mid) * Cf + lure)
        lo, hi = np.where(f > 0, lo, mid), np.where(f > 0, mid, hi)
    return np.where(ok, hi, np.inf)


@dataclass(frozen=True, eq=False)
class Bound:
    """Theorem A per state: gamma (γ*(x; r_g), +inf where no bound), k_best, rg_star (min over
    k of the r_g threshold), lure (the :class:`Lure`), in_keep (𝒢)."""

    gamma: np.ndarray
    k_best: np.ndarray
    rg_star: np.ndarray
    lure: Lure
    in_keep: np.ndarray


def theorem_bound(mdp: FiniteMDP, is_rg: np.ndarray, progress: np.ndarray, M: float,
                  r_g: float, k_max: int = 400, lure: Lure | None = None) -> Bound:
    """γ*(x; r_g) = min over k ≤ k_max of the root of (★'), per state (theorem.md Theorem A)."""
    lure = lure_count(mdp, is_rg, progress) if lure is None else lure
    target, _ = keep_set(mdp, is_rg)
    n = mdp.n_states
    ell = np.where(lure.reaches_cycle, lure.ell, np.inf)
    inv = np.where(np.isfinite(ell), 1.0 / np.where(np.isfinite(ell), ell, 1.0), 0.0)
    best = np.full(n, np.inf)
    k_best = np.full(n, -1, dtype=np.int64)
    rg_star = np.full(n, np.inf)
    Cc = np.maximum(lure.C, 0.0)
    prev = None
    for k, p in reach_profile(mdp, target, k_max):
        den = p - inv
        with np.errstate(divide="ignore", invalid="ignore"):
            rg_star = np.minimum(rg_star, np.where(den > 0, M * (1 - p) / den, np.inf))
        g = gamma_root(p, k, r_g, M, Cc, ell)
        better = g < best
        best, k_best = np.where(better, g, best), np.where(better, k, k_best)
        if prev is not None and np.array_equal(p, prev):
            break  # p_k has converged: larger k only lowers γ^k
        prev = p
    return Bound(best, k_best, rg_star, lure, target)
