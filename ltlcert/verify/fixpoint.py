"""Fixed points on the finite abstraction (issue 13, item 2).

The abstraction is a nondeterministic transition system over abstract states x = (leaf, s),
given as CSR successor lists (``ptr`` (X+1,), ``succ`` (E,), optionally ``flag`` (E,)), with
``fail`` (X,) (a path may enter a trap) and ``accept_step`` (X,) (co-safety: the step by which
accepted slots were dropped). "Certified" means: for *every* path of the abstraction — hence
for every trajectory of the closed loop it over-approximates — the property holds. These are
the controlled-predecessor fixed points of abstraction-based synthesis (SCOTS: Rungger &
Zamani 2016, "SCOTS: A tool for the synthesis of symbolic controllers"), with the controller
already fixed, so every choice is the adversary's.

* :func:`bounded_attractor` (co-safety): worst-case car steps d(x) until every path has
  been accepted; ∞ where some path may enter a trap, run for ever, or need more than the
  horizon. Two rules, applied until neither changes anything (every value they give is a
  valid bound, so taking the minimum keeps it valid):

  1. *Predecessor rule* (the attractor): d(x) ≤ max(accept_step(x), K + max_{y ∈ succ(x)}
     d(y)) — x's transition takes K car steps (or accepts within accept_step).
  2. *Transient sets* — the progress argument that makes certificates possible at all. One
     car step moves less than a box, so the abstraction has cycles everywhere; most are
     spurious. Take a direction u of the plane and a least move δ > 0, and let S be the
     largest set of uncertified states, each with progress(x, u) ≥ δ (every car step of its
     transition, from every state of its boxes, moves u · p by ≥ δ), whose every edge ends
     in S or in a certified state. Along any path, u · p grows by ≥ K·δ per transition in
     S, and the transitions start in S's leaves, so at most ⌊(P_S − P(x)) / (K δ)⌋ + 1
     transitions start in S from x, where P(x) is the least u · p over x's leaf and P_S the
     largest over S's leaves (δ is then the least move over S, ≥ the threshold); then the
     path is in a certified state y. Hence
     d(x) ≤ K·(⌊(P_S − P(x)) / (K δ)⌋ + 1) + max_{exits y} d(y), whatever cycles S has.
     S is found as the candidates minus everything that can reach, inside the candidates,
     an edge to an uncertified non-candidate (one backward breadth-first search).

* :func:`buchi` (recurrence): νZ. μY. {x ∉ fail : every edge (x, y, f) has y ∈ Y, or f and
  y ∈ Z} — every path completes a round of V (visits every F_i) infinitely often.
"""

from __future__ import annotations

import numpy as np

__all__ = ["bounded_attractor", "buchi"]


def _predecessor_rule(ptr: np.ndarray, succ: np.ndarray, fail: np.ndarray,
                      accept_step: np.ndarray, hold: int, horizon: int, d: np.ndarray
                      ) -> np.ndarray:
    """Rule 1 iterated to its fixed point from the valid bounds ``d``."""
    nonempty = np.flatnonzero(ptr[1:] > ptr[:-1])
    while True:
        worst = np.full(len(d), -np.inf)
        if len(succ):
            worst[nonempty] = np.maximum.reduceat(d[succ], ptr[:-1][nonempty])
        new = np.maximum(accept_step.astype(float), hold + worst)
        new = np.minimum(d, np.where(fail | (new > horizon), np.inf, new))
        if np.array_equal(new, d):
            return d
        d = new


def _transient_set(ptr: np.ndarray, succ: np.ndarray, src: np.ndarray, cand: np.ndarray,
                   done: np.ndarray) -> np.ndarray:
    """The largest S ⊆ cand whose edges all end in S ∪ done (module docstring, rule 2)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    n = len(cand)
    inside = cand[src]
    leaks = inside & ~cand[succ] & ~done[succ]
    bad = np.zeros(n, dtype=bool)
    bad[src[leaks]] = True
    if not bad.any():
        return cand.copy()
    keep = inside & cand[succ]
    # reversed candidate edges, plus a root (node n) pointing at every leaking state
    rows = np.concatenate([succ[keep], np.full(int(bad.sum()), n)])
    cols = np.concatenate([src[keep], np.flatnonzero(bad)])
    graph = csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n + 1, n + 1))
    reached = breadth_first_order(graph, n, directed=True, return_predecessors=False)
    out = cand.copy()
    out[reached[reached < n]] = False
    return out


#: Least moves δ per car step tried by rule 2 (largest first: tighter bounds).
DELTAS = (0.06, 0.03, 0.01)


def bounded_attractor(ptr: np.ndarray, succ: np.ndarray, fail: np.ndarray,
                      accept_step: np.ndarray, hold: int, horizon: int,
                      progress: np.ndarray | None = None, proj_lo: np.ndarray | None = None,
                      proj_hi: np.ndarray | None = None) -> np.ndarray:
    """Worst-case car steps until acceptance, (X,) float (∞: not certified within horizon).

    Parameters
    ----------
    ptr, succ : CSR successors; fail (X,) bool; accept_step (X,) int.
    hold : K, the length of a transition that continues.
    horizon : values above it become ∞.
    progress : (X, D) least move per car step along D directions (module docstring); None:
        rule 2 is not used, and any cycle defeats the certificate.
    proj_lo, proj_hi : (X, D) range of u · p over each state's leaf.
    """
    n = len(fail)
    src = np.repeat(np.arange(n), np.diff(ptr))
    d = _predecessor_rule(ptr, succ, fail, accept_step, hold, horizon, np.full(n, np.inf))
    if progress is None:
        return d
    while True:
        changed = False
        for delta in DELTAS:
            for u in range(progress.shape[1]):
                done = np.isfinite(d)
                cand = ~done & ~fail & (progress[:, u] >= delta)
                if not cand.any():
                    continue
                s = _transient_set(ptr, succ, src, cand, done)
                if not s.any():
                    continue
                exits = s[src] & ~s[succ]
                tail = d[succ[exits]].max() if exits.any() else 0.0
                top = proj_hi[s, u].max()
                least = progress[s, u].min()         # ≥ delta
                count = np.floor((top - proj_lo[s, u]) / (hold * least)) + 1
                bound = hold * count + tail
                bound = np.where(bound > horizon, np.inf, bound)
                if np.isfinite(bound).any():
                    d[np.flatnonzero(s)] = np.minimum(d[s], bound)
                    changed = True
        if not changed:
            return d
        d = _predecessor_rule(ptr, succ, fail, accept_step, hold, horizon, d)


def buchi(ptr: np.ndarray, succ: np.ndarray, flag: np.ndarray, fail: np.ndarray
          ) -> np.ndarray:
    """(X,) bool: every path visits flagged edges infinitely often and never fails."""
    z = ~fail
    rows = np.repeat(np.arange(len(fail)), np.diff(ptr))
    while True:
        y = np.zeros_like(z)
        while True:
            good = y[succ] | (flag & z[succ])
            bad_rows = np.zeros(len(fail), dtype=bool)
            bad_rows[rows[~good]] = True
            new = ~fail & ~bad_rows & (np.diff(ptr) > 0)
            new &= z
            if np.array_equal(new, y):
                break
            y = new
        if np.array_equal(y, z):
            return z
        z = y
