"""Exact solution of the shaped-reward product and Markov-chain analysis of its policies.

* :func:`optimal_policy` — discounted optimum by policy iteration with exact sparse linear
  solves, warm-startable, with an explicit tie rule (lowest choice index among the choices
  within ``tie_tol`` of the best) and a certified error bound (Bellman residual / (1 − γ)).
* :func:`satisfaction` — P_π(x) for a deterministic stationary policy: bottom SCCs of the
  induced chain, accepting iff one of their chosen choices is a progress choice (Lemma 1 of
  proofs/theorem.md), then a linear solve for the probability of reaching them.
* :func:`positive_pmax` — the states with Pmax > 0 (reach an accepting end component).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ltlcert.errors import ModelError
from ltlcert.mdp.model import FiniteMDP
from ltlcert.mdp.product import reachable_states
from ltlcert.mdp.qualitative import maximal_end_components
from ltlcert.mdp.solve import solve_linear

#: Default ``max_error`` of :func:`optimal_policy`, relative to max(1, max|R|/(1 − γ)): with
#: the default tie tolerance (1e-9 of that scale) the bound is about 1e-9/(1 − γ) of it, so
#: this refuses discounts within about 1e-6 of 1.
MAX_RELATIVE_ERROR = 1e-3

__all__ = ["Optimum", "optimal_policy", "MAX_RELATIVE_ERROR", "policy_values", "q_values", "satisfaction", "positive_satisfaction",
           "positive_pmax", "accepting_states", "group_argmax"]


@dataclass(frozen=True, eq=False)
class Optimum:
    """values (n,), policy (n,) chosen row, q (n_choices,), ties (n,) bool (another choice within
    tie_tol of the best), gap (n,) best − second best Q, error_bound, iterations."""

    values: np.ndarray
    policy: np.ndarray
    q: np.ndarray
    ties: np.ndarray
    gap: np.ndarray
    error_bound: float
    iterations: int


def group_argmax(mdp: FiniteMDP, q: np.ndarray, tol: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Per state: (first choice with q ≥ max − tol, max). Vectorised over row groups."""
    starts = mdp.row_groups[:-1]
    best = np.maximum.reduceat(q, starts)
    ok = q >= best[mdp.choice_state] - tol
    idx = np.where(ok, np.arange(mdp.n_choices), mdp.n_choices)
    return np.minimum.reduceat(idx, starts), best


def _chain(mdp: FiniteMDP, policy: np.ndarray) -> sp.csr_matrix:
    return mdp.transitions[policy]


def _discounted(mdp: FiniteMDP, gamma) -> tuple[sp.csr_matrix, float]:
    """(Γ P, 1.0) for a per-choice discount Γ (n_choices,), (P, γ) for a number."""
    if np.ndim(gamma) == 0:
        return mdp.transitions, float(gamma)
    g = np.asarray(gamma, dtype=np.float64)
    if g.shape != (mdp.n_choices,) or not ((g > 0) & (g < 1)).all():
        raise ModelError(f"a per-choice discount must be ({mdp.n_choices},) in (0, 1)")
    return sp.diags(g) @ mdp.transitions, 1.0


def policy_values(mdp: FiniteMDP, policy: np.ndarray, reward: np.ndarray, gamma,
                  x0: np.ndarray | None = None) -> np.ndarray:
    """v_π = (I − γ P_π)^{-1} r_π (SuperLU when small, else GMRES from ``x0``). (n,).
    ``gamma`` is a number or a per-choice discount Γ (n_choices,): (I − (Γ P)_π)^{-1} r_π."""
    trans, g = _discounted(mdp, gamma)
    return solve_linear(trans[policy].tocsr(), reward[policy], g, x0=x0)


def q_values(mdp: FiniteMDP, values: np.ndarray, reward: np.ndarray, gamma) -> np.ndarray:
    """Q(x, c) = R(c) + Γ(c) Σ P(c, y) v(y), (n_choices,) (Γ a number or per choice)."""
    trans, g = _discounted(mdp, gamma)
    return reward + g * (trans @ values)


def optimal_policy(mdp: FiniteMDP, reward: np.ndarray, gamma: float, *,
                   init_policy: np.ndarray | None = None, init_values: np.ndarray | None = None,
                   tie_tol: float | None = None, max_iter: int = 500,
                   max_error: float | None = None) -> Optimum:
    """The discounted optimum by policy iteration (Howard), exact up to linear-solve rounding.

    ``gamma`` is a number in (0, 1) or a per-choice discount Γ (n_choices,) in (0, 1) (the
    potential reward's state-dependent discount); bounds then use max Γ.

    A choice replaces the current one only if it improves Q by more than ``tie_tol``
    (default 1e-9 · max(1, max|R|/(1 − γ))), so PI terminates; the returned policy is then
    re-chosen by the tie rule (lowest index within tie_tol of the best), which keeps it
    optimal up to tie_tol/(1 − γ).

    ``max_error`` (default :data:`MAX_RELATIVE_ERROR` · max(1, max|R|/(1 − γ))) is the
    largest certified ``error_bound`` returned: above it, ModelError. Near γ = 1 the tie
    tolerance over 1 − γ reaches the values' own scale (at 1 − γ = 1.7e-9 a policy 1.0 below
    the greedy one came back with a bound of 5.9e8): that is no answer, so it is not returned.
    """
    if np.ndim(gamma) == 0 and not 0.0 < gamma < 1.0:
        raise ModelError(f"gamma must be in (0, 1), got {gamma}")
    _discounted(mdp, gamma)   # checks a per-choice discount
    g_max = float(np.max(gamma))
    r = np.asarray(reward, dtype=np.float64)
    scale = max(1.0, float(np.abs(r).max(initial=0.0)) / (1.0 - g_max))
    tol = 1e-9 * scale if tie_tol is None else float(tie_tol)
    pol = (mdp.row_groups[:-1].copy() if init_policy is None
           else np.asarray(init_policy, dtype=np.int64).copy())
    it, v = 0, init_values
    for it in range(1, max_iter + 1):
        v = policy_values(mdp, pol, r, gamma, v)
        q = q_values(mdp, v, r, gamma)
        best_idx, best = group_argmax(mdp, q)
        improve = best > q[pol] + tol
        if not improve.any():
            break
        pol = np.where(improve, best_idx, pol)
    else:
        raise ModelError(f"policy iteration did not converge in {max_iter} iterations")
    chosen, best = group_argmax(mdp, q, tol)
    if (chosen != pol).any():
        pol = chosen
        v = policy_values(mdp, pol, r, gamma, v)
        q = q_values(mdp, v, r, gamma)
        best = np.maximum.reduceat(q, mdp.row_groups[:-1])
    gap = _second_gap(mdp, q, pol)
    residual = float(np.abs(best - v).max(initial=0.0))
    bound = residual / (1.0 - g_max) + tol / (1.0 - g_max)
    limit = MAX_RELATIVE_ERROR * scale if max_error is None else float(max_error)
    if not bound <= limit:       # also NaN
        raise ModelError(f"policy iteration's certified error bound {bound:.3g} exceeds "
                         f"{limit:.3g} (max_error) at gamma = {g_max!r} (1 - gamma = "
                         f"{1.0 - g_max:.3g}): float64 cannot certify the optimum here")
    return Optimum(v, pol, q, gap <= tol, gap, bound, it)


def _second_gap(mdp: FiniteMDP, q: np.ndarray, pol: np.ndarray) -> np.ndarray:
    """Q of the chosen choice minus the best other choice (+inf for single-choice states)."""
    other = q.copy()
    other[pol] = -np.inf
    second = np.maximum.reduceat(other, mdp.row_groups[:-1])
    return q[pol] - second


def accepting_states(mdp: FiniteMDP, policy: np.ndarray, progress: np.ndarray) -> np.ndarray:
    """(n,) bool: states in accepting bottom SCCs of the chain of ``policy`` (Lemma 1)."""
    p = _chain(mdp, policy)
    n_comp, comp = csgraph.connected_components(p, directed=True, connection="strong")
    coo = p.tocoo()
    leaving = comp[coo.row] != comp[coo.col]
    bottom = np.ones(n_comp, dtype=bool)
    bottom[comp[coo.row[leaving]]] = False
    good = np.zeros(n_comp, dtype=bool)
    good[comp[progress[policy]]] = True
    return (bottom & good)[comp]


def satisfaction(mdp: FiniteMDP, policy: np.ndarray, progress: np.ndarray) -> np.ndarray:
    """P_π(x): probability that the run of the deterministic stationary ``policy`` from x is
    accepting, (n,) float64 (exact: BSCCs and one sparse linear solve)."""
    target = accepting_states(mdp, policy, progress)
    p = _chain(mdp, policy)
    can = reachable_states(p.T.tocsr(), np.flatnonzero(target)) if target.any() else target
    out = target.astype(np.float64)
    maybe = can & ~target
    if maybe.any():
        idx = np.flatnonzero(maybe)
        sub = p[idx]
        b = np.asarray(sub @ target.astype(np.float64)).ravel()
        # Transient part of an absorbing chain: (I − P_TT) x = b is nonsingular.
        out[idx] = np.clip(solve_linear(sub[:, idx].tocsr(), b, 1.0), 0.0, 1.0)
    return out


def positive_satisfaction(mdp: FiniteMDP, policy: np.ndarray, progress: np.ndarray) -> np.ndarray:
    """(n,) bool: P_π(x) > 0 ⇔ x reaches an accepting bottom SCC of π's chain (graph search)."""
    target = accepting_states(mdp, policy, progress)
    if not target.any():
        return target
    return reachable_states(_chain(mdp, policy).T.tocsr(), np.flatnonzero(target))


def positive_pmax(mdp: FiniteMDP, progress: np.ndarray) -> np.ndarray:
    """(n,) bool: Pmax(x) > 0 ⇔ x reaches (with positive probability) a maximal end component
    containing a progress choice (Lemma 1)."""
    mecs = maximal_end_components(mdp)
    comp = mecs.state_component
    good = np.zeros(int(comp.max(initial=-1)) + 2, dtype=bool)
    inside = mecs.choices & progress
    good[comp[mdp.choice_state[inside]] + 1] = True
    good[0] = False
    target = good[comp + 1]
    if not target.any():
        return target
    return reachable_states(mdp.state_graph().T.tocsr(), np.flatnonzero(target))
