"""Optimal discounted values of finite MDPs: value iteration, policy iteration, LP.

All three methods maximise v(s) = max_a [ r(a) + γ Σ_s' P(a, s') v(s') ] and return the same
:class:`SolveResult`. Each result is certified the same way. With B the Bellman operator, v the
method's last iterate, d = B(v) − v and c = γ / (1 − γ), the MacQueen bounds

    B(v) + c · min(d)  ≤  v*  ≤  B(v) + c · max(d)

hold (B is monotone and B(v + k·1) = B(v) + γk), so the returned values are the midpoint
B(v) + c·(max d + min d)/2 and ``error_bound`` = c·(max d − min d)/2 ≤ c·‖d‖∞, the classical
contraction bound. Value iteration stops as soon as that bound is ≤ ``tol``: the span of d
shrinks much faster than its norm when the chains mix (the norm shrinks only like γ^k).
``error_bound`` also covers floating point (``_rounding_allowance``): the rounding of the
computed B(v), and rows whose exact sums differ from 1 by a few ulps (checked against exact
rational solutions in the tests). Near γ = 1 this floor, ~ ulp(v*)/(1 − γ), can exceed
``tol``: the bound then says so rather than claim ``tol``, and ``converged`` is False
(``ltlcert mdp discounted`` prints that and exits 1). Rewards so large that the values or
their bounds could overflow (``max |r| / (1 − γ)² > MAX_SCALE``) are refused up front, and a
result that is not finite is an error, never a return value.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ltlcert.errors import ModelError
from ltlcert.mdp.model import FiniteMDP

__all__ = ["SolveResult", "solve_discounted", "bellman", "greedy", "policy_matrix",
           "solve_linear", "check_gamma", "check_policy", "check_scale", "MAX_SCALE"]

#: Below this many unknowns linear systems are solved directly (SuperLU), above iteratively.
DIRECT_SOLVE_LIMIT = 5_000
#: Largest ``max |r| / (1 − γ)²`` solved: the values are at most max |r| / (1 − γ), and the
#: MacQueen bounds multiply differences of values by γ / (1 − γ); far below float's 1.8e308.
MAX_SCALE = 1e280


@dataclass(frozen=True)
class SolveResult:
    """Values and a policy of an MDP, with a certified error bound.

    values : (n_states,) float — optimal (or evaluated) values per state;
    policy : (n_states,) int — chosen choice (row index) per state;
    error_bound : float — certified bound on ‖values − exact‖∞ (see the method's docstring);
    iterations : int; method : str; time_s : float (wall time);
    converged : bool — whether ``error_bound`` ≤ the requested ``tol`` (False: the values
    are only as good as ``error_bound`` says, which is more than was asked for).
    """

    values: np.ndarray
    policy: np.ndarray
    error_bound: float
    iterations: int
    method: str
    time_s: float
    converged: bool = True


def check_gamma(gamma: float) -> float:
    """γ as a float; ModelError unless 0 < γ < 1."""
    g = float(gamma)
    if not 0.0 < g < 1.0:
        raise ModelError(f"discount factor gamma must lie in (0, 1), got {gamma!r}")
    return g


def check_policy(mdp: FiniteMDP, policy) -> np.ndarray:
    """A policy as (n_states,) int64 choice indices; ModelError on shape or range errors."""
    pol = np.asarray(policy)
    if pol.shape != (mdp.n_states,):
        raise ModelError(f"policy has shape {pol.shape}, expected ({mdp.n_states},): one choice "
                         "(row index) per state")
    if pol.size and not np.issubdtype(pol.dtype, np.integer):
        raise ModelError(f"policy must contain integer choice indices, got dtype {pol.dtype}")
    pol = pol.astype(np.int64)
    lo, hi = mdp.row_groups[:-1], mdp.row_groups[1:]
    bad = np.flatnonzero((pol < lo) | (pol >= hi))
    if bad.size:
        s = int(bad[0])
        raise ModelError(f"policy picks choice {int(pol[s])} in state {s}, whose choices are "
                         f"{int(lo[s])}..{int(hi[s]) - 1} ({bad.size} such states)")
    return pol


def bellman(trans: sp.csr_matrix, b: np.ndarray, groups: np.ndarray, x: np.ndarray,
            gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """One Bellman backup: ``(v (n,), q (n_choices,))`` with q = b + γ·T x, v = group-wise max."""
    q = b + gamma * (trans @ x)
    return np.maximum.reduceat(q, groups[:-1]), q


def greedy(q: np.ndarray, v: np.ndarray, groups: np.ndarray, choice_state: np.ndarray,
           previous: np.ndarray | None = None, tie: float = 0.0) -> np.ndarray:
    """(n,) int: a maximising choice per state; keeps ``previous`` where it is within ``tie``."""
    big = np.iinfo(np.int64).max
    best = np.where(q >= v[choice_state], np.arange(q.shape[0]), big)
    policy = np.minimum.reduceat(best, groups[:-1])
    if previous is not None:
        keep = q[previous] >= v - tie
        policy = np.where(keep, previous, policy)
    return policy


def policy_matrix(trans: sp.csr_matrix, policy: np.ndarray) -> sp.csr_matrix:
    """The rows of ``trans`` a policy picks: the induced chain's matrix (n, n_cols)."""
    return trans[policy]


def solve_linear(p: sp.csr_matrix, rhs: np.ndarray, gamma: float,
                 x0: np.ndarray | None = None, rtol: float = 1e-13) -> np.ndarray:
    """Solve (I − γ P) x = rhs for square ``p``: SuperLU when small, else restarted GMRES.

    For γ < 1 or an absorbing chain the system is a nonsingular M-matrix. GMRES stops at a
    residual ≤ rtol·‖rhs‖∞ and falls back to the direct solver if it does not get there.
    """
    n = p.shape[0]
    if n <= DIRECT_SOLVE_LIMIT:
        a = (sp.identity(n, format="csr") - gamma * p).tocsc()
        return np.asarray(spla.spsolve(a, rhs), dtype=np.float64)
    x = _gmres(lambda y: y - gamma * (p @ y), rhs, x0, rtol)
    if x is None:
        a = (sp.identity(n, format="csr") - gamma * p).tocsc()
        return np.asarray(spla.spsolve(a, rhs), dtype=np.float64)
    return x


def _gmres(matvec, rhs, x0, rtol, restart: int = 30, max_restarts: int = 100):
    """Restarted GMRES with block classical Gram–Schmidt (twice), vectorised over n.

    (scipy's gmres spends most of its time in per-vector Python loops.) Returns None when
    the residual ‖rhs − A x‖∞ does not fall below rtol·‖rhs‖∞. Uses einsum, not BLAS: on a
    shared machine multi-threaded BLAS level-1/2 calls are many times slower.
    """
    n = rhs.shape[0]
    x = np.zeros(n) if x0 is None else np.array(x0, dtype=np.float64)
    goal = rtol * max(float(np.abs(rhs).max(initial=0.0)), 1e-300)
    basis = np.empty((restart + 1, n))
    for _ in range(max_restarts):
        r = rhs - matvec(x)
        if np.abs(r).max(initial=0.0) <= goal:
            return x
        beta = _norm(r)
        basis[0] = r / beta
        h = np.zeros((restart + 1, restart))
        j_end = restart
        for j in range(restart):
            w = matvec(basis[j])
            for _ in range(2):                        # CGS2: re-orthogonalise once
                c = np.einsum("ij,j->i", basis[:j + 1], w)
                w -= np.einsum("i,ij->j", c, basis[:j + 1])
                h[:j + 1, j] += c
            h[j + 1, j] = _norm(w)
            if h[j + 1, j] <= 1e-300:
                j_end = j + 1
                break
            basis[j + 1] = w / h[j + 1, j]
            e1 = np.zeros(j + 2)
            e1[0] = beta
            y, *_ = np.linalg.lstsq(h[:j + 2, :j + 1], e1, rcond=None)
            if np.linalg.norm(h[:j + 2, :j + 1] @ y - e1) <= 0.1 * goal:
                j_end = j + 1
                break
        e1 = np.zeros(j_end + 1)
        e1[0] = beta
        y, *_ = np.linalg.lstsq(h[:j_end + 1, :j_end], e1, rcond=None)
        x = x + np.einsum("i,ij->j", y, basis[:j_end])
    r = rhs - matvec(x)
    return x if np.abs(r).max(initial=0.0) <= goal else None


def _norm(w: np.ndarray) -> float:
    return float(np.sqrt(np.einsum("i,i->", w, w)))


def _macqueen(v: np.ndarray, x: np.ndarray, gamma: float) -> tuple[np.ndarray, float]:
    """Midpoint of the MacQueen bounds around v = B(x), and their half-width."""
    d = v - x
    if d.size == 0:
        return v, 0.0
    lo, hi = float(d.min()), float(d.max())
    c = gamma / (1.0 - gamma)
    return v + c * 0.5 * (hi + lo), c * 0.5 * (hi - lo)


def _certify(mdp_t, b, groups, cs, x, gamma):
    v, q = bellman(mdp_t, b, groups, x, gamma)
    policy = greedy(q, v, groups, cs)
    values, bound = _macqueen(v, x, gamma)
    return values, policy, bound + _rounding_allowance(mdp_t, b, x, values, gamma, bound)


def _rounding_allowance(trans: sp.csr_matrix, b: np.ndarray, x: np.ndarray,
                        values: np.ndarray, gamma: float, bound: float) -> float:
    """What floating point adds to the MacQueen half-width (module docstring).

    Two sources. (1) The computed B(x) and d: each q = b + γ·Σ_j p_j x_j sums at most k + 2
    terms of size ≤ ‖b‖∞ + ‖x‖∞, so it is off by e ≤ (k + 2)·u·(‖b‖∞ + ‖x‖∞) (taken as
    2(k + 2)·eps, eps = 2u, to cover the subtraction x too); both ends of the interval move
    by (1 + c)·e. (2) The rows' exact sums are 1 only up to δ ≤ |fl(Σ p) − 1| + k·eps, so
    B(y + α1) = B(y) + γα holds only up to γδ|α|; the fixpoint moves by at most
    γδ‖v*‖∞ / (1 − γ(1 + δ)). Without (1) a float fixpoint (d exactly constant) reports 0
    while the true error is ~ulp(v*)/(1 − γ).
    """
    eps = np.finfo(float).eps
    k = int(np.diff(trans.indptr).max(initial=0))
    c = gamma / (1.0 - gamma)
    e = 2.0 * (k + 2) * eps * (np.abs(b).max(initial=0.0) + np.abs(x).max(initial=0.0))
    row_sums = np.asarray(trans.sum(axis=1)).ravel()
    delta = np.abs(row_sums - 1.0).max(initial=0.0) + k * eps
    v_norm = np.abs(values).max(initial=0.0) + bound + (1.0 + c) * e
    drift = gamma * delta * v_norm / max(1.0 - gamma * (1.0 + delta), 1e-300)
    return float((1.0 + c) * e + drift + eps * np.abs(values).max(initial=0.0))


def solve_discounted(mdp: FiniteMDP, reward: str | np.ndarray, gamma: float, *,
                     method: str = "vi", tol: float = 1e-8, max_iter: int = 1_000_000) -> SolveResult:
    """Optimal discounted values max_π E[Σ_t γ^t r(a_t)] per state (docs/design.md §12).

    Parameters
    ----------
    mdp : FiniteMDP
    reward : str or (n_choices,) array — a reward model name or a vector per choice.
    gamma : float in (0, 1)
    method : "vi" (value iteration, stops when the certified bound (module doc) is ≤ tol),
        "pi" (policy iteration with exact/GMRES linear solves), or "lp" (cvxpy, HiGHS;
        meant for up to about 10^4 states).
    tol : float — target certified error for "vi" (the others report what they reach).

    Returns
    -------
    SolveResult with values (n_states,), policy (n_states,), error_bound.
    """
    gamma = check_gamma(gamma)
    b = mdp.reward_vector(reward)
    if not (tol > 0 and np.isfinite(tol)):   # NaN fails every comparison: VI would never stop
        raise ModelError(f"tol must be a finite positive number, got {tol!r}")
    check_scale(b, gamma)
    start = time.perf_counter()
    solvers = {"vi": _value_iteration, "pi": _policy_iteration, "lp": _linear_program}
    if method not in solvers:
        raise ModelError(f"unknown method {method!r}; choose one of {', '.join(solvers)}")
    x, iters = solvers[method](mdp, b, gamma, tol, max_iter)
    v, policy, bound = _certify(mdp.transitions, b, mdp.row_groups, mdp.choice_state, x, gamma)
    if not (np.isfinite(v).all() and np.isfinite(bound)):
        raise ModelError(f"the {method} solution is not finite (error bound {bound!r}): the "
                         f"problem is too ill-conditioned for float64 at gamma={gamma!r}")
    return SolveResult(v, policy, bound, iters, method, time.perf_counter() - start,
                       converged=bool(bound <= tol))


def check_scale(reward: np.ndarray, gamma: float) -> None:
    """ModelError unless every reward is finite and max |r| / (1 − γ)² ≤ :data:`MAX_SCALE`
    (the values and their certified bounds then stay far from float overflow)."""
    r = np.asarray(reward, dtype=np.float64)
    if not np.isfinite(r).all():
        raise ModelError("a reward is not finite")
    top = float(np.abs(r).max(initial=0.0))
    if top / (1.0 - gamma) ** 2 > MAX_SCALE:
        raise ModelError(f"rewards up to {top:.3g} with gamma={gamma!r} give values and bounds "
                         f"near float overflow (max |r| / (1 - gamma)^2 > {MAX_SCALE:g}); "
                         f"rescale the rewards")


#: Value iteration gives up on ``tol`` after this many sweeps without a smaller half-width.
STALL_SWEEPS = 1000


def _value_iteration(mdp, b, gamma, tol, max_iter):
    t, g = mdp.transitions, mdp.row_groups
    x = np.zeros(mdp.n_states)
    best, since = np.inf, 0
    for k in range(1, max_iter + 1):
        v, _ = bellman(t, b, g, x, gamma)
        half = _macqueen(v, x, gamma)[1]
        if not np.isfinite(half):      # every comparison below would be False: 1M sweeps
            raise ModelError(f"value iteration diverged at iteration {k} (non-finite values)")
        if half <= tol:
            return x, k          # _certify recomputes B(x) and this bound
        best, since = (half, 0) if half < best else (best, since + 1)
        if since >= STALL_SWEEPS and half <= 1e3 * _rounding_allowance(t, b, x, v, gamma, 0.0):
            # A tol below the rounding floor: the half-width only jitters from here on, so
            # stop; error_bound then reports what was reached (> tol), as it says.
            return x, k
        x = v
    raise ModelError(f"value iteration did not reach tol={tol} within {max_iter} iterations")


def _policy_iteration(mdp, b, gamma, tol, max_iter, x0=None):
    t, g, cs = mdp.transitions, mdp.row_groups, mdp.choice_state
    x = np.zeros(mdp.n_states) if x0 is None else x0
    v, q = bellman(t, b, g, x, gamma)
    policy = greedy(q, v, g, cs)
    for k in range(1, max_iter + 1):
        x = solve_linear(policy_matrix(t, policy), b[policy], gamma, x0=x)
        v, q = bellman(t, b, g, x, gamma)
        # Switch only on a strict improvement beyond rounding, so that PI terminates.
        new = greedy(q, v, g, cs, previous=policy, tie=1e-12 * (1.0 + np.abs(v)))
        if np.array_equal(new, policy):
            return x, k
        policy = new
    raise ModelError(f"policy iteration did not converge within {max_iter} iterations")


@contextlib.contextmanager
def _stdout_to_stderr():
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def _linear_program(mdp, b, gamma, tol, max_iter):
    import cvxpy as cp

    n = mdp.n_states
    if n > 50_000:
        raise ModelError(f"the LP method is meant for up to ~10^4 states; this MDP has {n}")
    e = sp.csr_matrix((np.ones(mdp.n_choices), (np.arange(mdp.n_choices), mdp.choice_state)),
                      shape=(mdp.n_choices, n))
    a = (e - gamma * mdp.transitions).tocsr()
    v = cp.Variable(n)
    problem = cp.Problem(cp.Minimize(cp.sum(v)), [a @ v >= b])
    with _stdout_to_stderr():     # HiGHS prints a banner on fd 1 (would corrupt --json output)
        try:
            problem.solve(solver=cp.HIGHS, output_flag=False)
        except (ValueError, cp.error.SolverError) as e:    # e.g. "Cannot unpack invalid solution"
            raise ModelError(f"the LP solver failed ({str(e).splitlines()[0] if str(e) else e!r})"
                             ) from None
    if problem.status != cp.OPTIMAL or v.value is None:
        raise ModelError(f"the LP solver ended with status {problem.status}")
    return np.asarray(v.value, dtype=np.float64), 1
