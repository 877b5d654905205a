"""Maximal reachability probabilities with a certified error bound.

Pmax(◇ T) is computed as a probabilistic model checker does (Baier & Katoen §10.6): the
qualitative sets Prob0/Prob1 first, then the remaining states U, whose end components are
collapsed into single states (a MEC inside U has one value), so that the quotient has no end
components and its Bellman operator a unique fixpoint. Policy iteration with exact linear
solves (every policy of the quotient is absorbing) then gives the values, and the bound
``δ`` is certified by brackets around the fixpoint μ of the quotient's (monotone) operator B:

* B(u) ≤ u implies μ ≤ u (μ = lim Bᵏ(0) ≤ Bᵏ(u) ≤ u), and B(l) ≥ l implies l ≤ μ (Bᵏ(l)
  increases to a fixpoint, and the fixpoint of an EC-free quotient is unique).
* The inequalities must hold exactly, so the computed B is required to beat them by a slack
  s covering its rounding (``_rounding_slack``). A tolerance the other way (B(u) ≤ u + s)
  is unsound: it admits errors up to s × the expected time to leave U.
* u = x + δw and l = x − δw with w = t/‖t‖∞ ∈ (0, 1], t the maximal expected time to leave
  U (``_exit_time``). As t ≥ 1 + T_a t for every choice a, B(u) − u ≤ B(x) − x − δ/‖t‖∞ and
  B(l) − l ≥ B(x) − x + δ/‖t‖∞: the checks succeed once δ ≳ ‖t‖∞·(‖B(x) − x‖∞ + s), the
  classical bound, and then |x − μ| ≤ δ as w ≤ 1. (With uniform weights a state whose
  choices all stay in U is never strict.) t only steers the search: soundness rests on the
  checks alone.
* Coordinates clipped at 1 (upper) or 0 (lower) need no check: values are probabilities.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ltlcert.errors import ModelError
from ltlcert.mdp.model import FiniteMDP
from ltlcert.mdp.qualitative import (_choices_leaving, _search, attractor_policy,
                                     backward_reachable, maximal_end_components, prob1_max)
from ltlcert.mdp.solve import bellman, greedy, policy_matrix, solve_linear

__all__ = ["ReachResult", "max_reachability", "max_first_hit"]

@dataclass(frozen=True)
class ReachResult:
    """``values`` (n,) Pmax(◇ T); ``policy`` (n,) an optimal memoryless choice per state;
    ``error_bound`` certified bound on ‖values − Pmax‖∞ (rounding included, module doc);
    ``prob0``/``prob1`` the qualitative sets; ``iterations`` of policy iteration."""

    values: np.ndarray
    policy: np.ndarray
    error_bound: float
    prob0: np.ndarray
    prob1: np.ndarray
    iterations: int


def max_reachability(mdp: FiniteMDP, target: np.ndarray, *, max_iter: int = 10_000) -> ReachResult:
    """Pmax(◇ target) per state and an optimal memoryless policy.

    Parameters
    ----------
    mdp : FiniteMDP
    target : (n_states,) bool

    Returns
    -------
    ReachResult
    """
    target = np.asarray(target, dtype=bool)
    if target.shape != (mdp.n_states,):
        raise ModelError(f"target has shape {target.shape}, expected ({mdp.n_states},)")
    return max_first_hit(mdp, target, target.astype(np.float64), max_iter=max_iter)


def max_first_hit(mdp: FiniteMDP, fixed: np.ndarray, fixed_values: np.ndarray, *,
                  max_iter: int = 10_000) -> ReachResult:
    """max_π E[value of the first ``fixed`` state hit] (0 if none), values in [0, 1].

    Reachability is the case of values 1 on the target. The automaton layers of a co-safety
    product (``pmax``) are the case of the exit values computed for the later layers.
    Policies of ``fixed`` states are left at their first choice.
    """
    inner = ~fixed
    values = np.where(fixed, fixed_values, 0.0)
    positive = fixed & (fixed_values > 0)
    search = _search(mdp, positive, inner[mdp.choice_state])
    s0 = inner & ~search[0]
    one = fixed & (fixed_values >= 1.0)
    # Prob1 ⊆ ¬Prob0: start its greatest fixpoint from the states that may reach a value
    # (reachability: the same target, so Prob0's search can be its first iteration).
    s1, policy = prob1_max(mdp, one, within=inner & ~s0, return_policy=True,
                           search=search if np.array_equal(one, positive) else None)
    s1 &= inner
    values[s1] = 1.0
    u = inner & ~(s0 | s1)
    if not u.any():
        return ReachResult(values, policy, 0.0, s0, s1 | one, 0)

    cs = mdp.choice_state
    inside = u[cs] & ~_choices_leaving(mdp, u)
    mecs = maximal_end_components(mdp, inside)
    quotient = _Quotient(mdp, u, values, mecs)
    x, q_policy, iters = _policy_iteration_absorbing(quotient, max_iter)
    bound = _certify_bound(quotient, x)
    values[u] = x[quotient.qid[u]]

    # Lift the quotient policy: a collapsed MEC leaves by its chosen exit choice, and its other
    # states move inside the MEC toward the state that owns the exit.
    exit_choice = quotient.choice_index[q_policy]
    exit_state = np.zeros(mdp.n_states, dtype=bool)
    exit_state[cs[exit_choice]] = True
    goal = np.zeros(mdp.n_choices, dtype=bool)
    goal[exit_choice] = True
    _, toward = backward_reachable(mdp, exit_state, mecs.choices)
    in_mec_policy = attractor_policy(mdp, np.where(exit_state, -1, toward), mecs.choices, goal)
    in_mec = mecs.state_component >= 0
    policy = np.where(in_mec, in_mec_policy, policy)
    lone = u & ~in_mec
    policy[lone] = exit_choice[quotient.qid[lone]]
    return ReachResult(values, policy, bound, s0, s1 | one, iters)


class _Quotient:
    """The MDP on U with its MECs collapsed: ``trans`` (choices × nq), ``b`` = expected fixed
    value (outside U) one step ahead."""

    def __init__(self, mdp: FiniteMDP, u: np.ndarray, fixed: np.ndarray, mecs) -> None:
        cs = mdp.choice_state
        comp = mecs.state_component
        lone = u & (comp < 0)
        qid = np.full(mdp.n_states, -1, dtype=np.int64)
        qid[comp >= 0] = comp[comp >= 0]
        qid[lone] = mecs.count + np.arange(int(lone.sum()))
        self.qid, self.n = qid, mecs.count + int(lone.sum())
        keep = np.flatnonzero(u[cs] & ~mecs.choices)              # choices that leave a MEC
        order = keep[np.argsort(qid[cs[keep]], kind="stable")]      # group rows by quotient state
        self.choice_index = order
        rows = mdp.transitions[order]
        self.b = rows @ np.where(u, 0.0, fixed)
        er = np.repeat(np.arange(order.size), np.diff(rows.indptr))
        in_u = u[rows.indices]
        self.max_row = int(np.diff(rows.indptr).max(initial=0))    # for the rounding slack
        self.trans = sp.csr_matrix((rows.data[in_u], (er[in_u], qid[rows.indices[in_u]])),
                                   shape=(order.size, self.n))
        counts = np.bincount(qid[cs[order]], minlength=self.n)
        if (counts == 0).any():   # cannot happen: every state of U has a way out
            raise ModelError("internal error: a collapsed end component has no exit")
        self.groups = np.concatenate([[0], np.cumsum(counts)])
        self.choice_state = np.repeat(np.arange(self.n), counts)


def _policy_iteration_absorbing(qt: _Quotient, max_iter: int):
    """Policy iteration for max reachability on an EC-free quotient (every policy absorbs)."""
    x = np.zeros(qt.n)
    v, q = bellman(qt.trans, qt.b, qt.groups, x, 1.0)
    policy = greedy(q, v, qt.groups, qt.choice_state)
    for k in range(1, max_iter + 1):
        x = solve_linear(policy_matrix(qt.trans, policy), qt.b[policy], 1.0, x0=x)
        x = np.clip(x, 0.0, 1.0)
        v, q = bellman(qt.trans, qt.b, qt.groups, x, 1.0)
        new = greedy(q, v, qt.groups, qt.choice_state, previous=policy, tie=1e-13)
        if np.array_equal(new, policy):
            return x, policy, k
        policy = new
    raise ModelError(f"policy iteration did not converge within {max_iter} iterations")


def _certify_bound(qt: _Quotient, x: np.ndarray) -> float:
    """The smallest δ on a ×2 ladder with B(x + δw) ≤ x + δw − s and B(x − δw) ≥ x − δw + s
    where not clipped (module doc); 1 if none up to 1."""
    t = _exit_time(qt)
    w = t / t.max()
    slack = _rounding_slack(qt)
    v, _ = bellman(qt.trans, qt.b, qt.groups, x, 1.0)
    residual = float(np.abs(v - x).max(initial=0.0))
    # Start about where the checks first succeed when t is the exact exit time (module doc).
    delta = max(2.0 * (residual + slack) * float(t.max()), 1e-13)
    while delta <= 1.0:
        upper = np.minimum(x + delta * w, 1.0)
        lower = np.maximum(x - delta * w, 0.0)
        bu, _ = bellman(qt.trans, qt.b, qt.groups, upper, 1.0)
        bl, _ = bellman(qt.trans, qt.b, qt.groups, lower, 1.0)
        if ((bu <= upper - slack) | (upper >= 1.0)).all() and \
                ((bl >= lower + slack) | (lower <= 0.0)).all():
            # |x − μ| ≤ δ·max w = δ, plus the rounding of x ± δw.
            return delta + float(np.finfo(float).eps)
        delta *= 2.0
    return 1.0


def _rounding_slack(qt: _Quotient) -> float:
    """A bound on the rounding of a computed B(y) for y ∈ [0, 1], k = the longest row.

    b (precomputed) and b + T y each sum at most k + 1 terms whose sum is ≤ 1, so each is
    off by ≤ (k + 1)·u: (2k + 2)·u in all. Doubled (eps = 2u) to cover the subtraction of the
    slack itself and rows whose sums are 1 only up to a few ulps.
    """
    return 2.0 * (qt.max_row + 2) * float(np.finfo(float).eps)


def _exit_time(qt: _Quotient, max_iter: int = 100) -> np.ndarray:
    """(n,) t = max_π E[steps before leaving U] ≥ 1 (policy iteration on t = 1 + max_a T_a t;
    finite as every policy of the quotient absorbs).

    Falls back to all ones if the solve is not usable: the weights t/‖t‖∞ never decide
    soundness (module doc), only how small a δ is found.
    """
    ones = np.ones(qt.trans.shape[0])
    t = np.zeros(qt.n)
    v, q = bellman(qt.trans, ones, qt.groups, t, 1.0)
    policy = greedy(q, v, qt.groups, qt.choice_state)
    with np.errstate(all="ignore"):
        for _ in range(max_iter):
            t = solve_linear(policy_matrix(qt.trans, policy), ones[policy], 1.0, x0=t)
            if not np.isfinite(t).all():
                break
            v, q = bellman(qt.trans, ones, qt.groups, t, 1.0)
            new = greedy(q, v, qt.groups, qt.choice_state, previous=policy,
                         tie=1e-12 * float(np.abs(t).max(initial=1.0)))
            if np.array_equal(new, policy):
                break
            policy = new
        # B(t) ≥ t where policy iteration stopped short; t ≥ 1 up to the solve's rounding.
        t = np.maximum(np.maximum(t, v), 1.0)
    return t if np.isfinite(t).all() else np.ones(qt.n)
