"""The γ bound of Theorem C (proofs/theorem.md §5) for the potential reward on a finite product.

Theorem C: with s = √(1 − γ) and γ_B = 1 − s, every optimal deterministic stationary policy of
the potential reward (whatever the shaping potential) attains Pmax at every product state as
soon as

    Δ(s) = (ε_σ + (D̂ + T̂) s) / (1 − s) + s (N̄ + β / (1 − s))  <  δ_min.

The constants, all computed here on the product:

* u = Pmax per product state (``ltlcert.mdp.checking.pmax``, certified error ε_u);
* δ(c) = u(x) − Σ P(c, x') u(x') ≥ 0, the satisfaction probability a choice gives up;
  δ_min = the least positive δ (a *losing* choice: δ > tol), +inf if there is none;
* β = 1 if some progress choice sits at a state with u < 1, else 0; N̄ = the largest expected
  number of such choices a policy can take (finite: they lie in no end component), computed by
  :func:`max_expected_count` on the MDP with its maximal end components collapsed;
* σ = the Pmax policy of ``pmax``; ε_σ = max (u − P_σ) (0 up to rounding); 𝒞 = σ's accepting
  bottom SCCs; T = the largest expected number of non-progress steps before the next
  progress step inside 𝒞; D(x) = E_σ[τ_𝒞 | τ_𝒞 < ∞] the conditional expected time to reach 𝒞;
  X̂ = 0 if X = 0 else max(X, 1) (so that Bernoulli's inequality applies).

Δ increases with s, so the condition holds on an interval s < s*, i.e. for every γ > γ̂ =
1 − s*², found by bisection. γ̂ = 0 when there is no losing choice (δ_min = ∞).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ltlcert.certify.exact import accepting_states, satisfaction
from ltlcert.errors import ModelError
from ltlcert.mdp.model import FiniteMDP
from ltlcert.mdp.product import ProductMDP
from ltlcert.mdp.qualitative import maximal_end_components
from ltlcert.mdp.solve import solve_linear

__all__ = ["PotentialBound", "potential_bound", "delta_of", "max_expected_count"]

#: Choices that give up more than this much satisfaction probability are *losing*.
LOSS_TOL = 1e-9


@dataclass(frozen=True)
class PotentialBound:
    """Theorem C's constants and the γ bound (None where unavailable, with ``reason``)."""

    gamma_star: float | None
    delta_min: float
    beta: int
    n_bar: float | None
    eps_sigma: float
    T: float
    D: float
    losing_choices: int
    reason: str = ""

    def delta(self, gamma: float) -> float:
        """Δ(s) at s = √(1 − γ) (+inf where N̄ is unknown)."""
        return _delta(np.sqrt(1.0 - gamma), self)

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _hat(x: float) -> float:
    return 0.0 if x <= 0 else max(float(x), 1.0)


def _delta(s, b: "PotentialBound"):
    if b.n_bar is None:
        return np.inf
    return ((b.eps_sigma + (_hat(b.D) + _hat(b.T)) * s) / (1.0 - s)
            + s * (b.n_bar + b.beta / (1.0 - s)))


def delta_of(prod: ProductMDP, u: np.ndarray) -> np.ndarray:
    """δ(c) = u(state of c) − Σ P(c, x') u(x'), (n_choices,) (clipped at 0)."""
    return np.maximum(u[prod.choice_state] - prod.transitions @ u, 0.0)


def potential_bound(prod: ProductMDP, progress: np.ndarray) -> PotentialBound:
    """Theorem C's γ bound on ``prod`` (module docstring); ``progress`` (n_choices,) bool."""
    from ltlcert.mdp.checking import pmax

    res = pmax(prod.mdp, prod.ldba, product_mdp=prod)
    u = np.asarray(res.product_values, dtype=np.float64)
    err = float(res.error_bound)
    tol = max(LOSS_TOL, 4.0 * err)
    delta = delta_of(prod, u)
    losing = delta > tol
    delta_min = float(delta[losing].min() - 2.0 * err) if losing.any() else np.inf
    counted = progress & (u[prod.choice_state] < 1.0 - tol)
    beta = int(counted.any())
    sigma = np.asarray(res.policy, dtype=np.int64)
    p_sigma = satisfaction(prod, sigma, progress)
    eps_sigma = float(np.maximum(u - p_sigma, 0.0).max(initial=0.0)) + err
    T, D = _times(prod, sigma, progress, p_sigma)
    n_bar = float(max_expected_count(prod, counted).max(initial=0.0)) if beta else 0.0
    b = PotentialBound(None, delta_min, beta, n_bar, eps_sigma, T, D, int(losing.sum()))
    return PotentialBound(**{**b.to_dict(), "gamma_star": _gamma_star(b)})


def max_expected_count(mdp: FiniteMDP, counted: np.ndarray, max_iter: int = 1000) -> np.ndarray:
    """max_π E_π[number of steps taking a ``counted`` choice], per state (n,).

    Finite when no counted choice lies in an end component (else ModelError). The maximal
    end components are collapsed (inside one, every state is reached surely at no count) and
    each node may stop (count 0 from then on); the quotient has no end component, so every
    policy is absorbing and policy iteration with exact linear solves gives the unique
    fixpoint v = max(0, max_c [1{c counted} + Σ P(c, ·) v]).
    """
    counted = np.asarray(counted, dtype=bool)
    mecs = maximal_end_components(mdp)
    if (mecs.choices & counted).any():
        raise ModelError("a counted choice lies in an end component: its count is unbounded")
    comp = mecs.state_component
    lone = comp < 0
    qid = np.where(lone, 0, comp)
    qid[lone] = mecs.count + np.arange(int(lone.sum()))
    n = mecs.count + int(lone.sum())
    rows = np.flatnonzero(~mecs.choices)                         # choices that leave a MEC
    node = qid[mdp.choice_state[rows]]
    sub = mdp.transitions[rows].tocoo()
    p = sp.csr_matrix((sub.data, (sub.row, qid[sub.col])), shape=(rows.size, n))
    w = counted[rows].astype(np.float64)
    v = np.zeros(n)
    choice = np.full(n, -1)                                       # −1: stop
    for _ in range(max_iter):
        q = w + p @ v
        best = np.full(n, 0.0)
        np.maximum.at(best, node, q)
        arg = np.full(n, -1)
        better = q > v[node] + 1e-12 * max(1.0, float(np.abs(v).max(initial=0.0)))
        cand = np.flatnonzero(better)
        # per node, the first choice attaining its best improving q
        top = cand[q[cand] >= best[node[cand]] - 1e-15]
        arg[node[top[::-1]]] = top[::-1]
        improve = arg >= 0
        if not improve.any():
            break
        choice = np.where(improve, arg, choice)
        act = np.flatnonzero(choice >= 0)
        a = p[choice[act]][:, act].tocsr()
        v = np.zeros(n)
        v[act] = solve_linear(a, w[choice[act]], 1.0)
    else:
        raise ModelError(f"max_expected_count: no convergence in {max_iter} iterations")
    return v[qid]


def _gamma_star(b: PotentialBound) -> float | None:
    """γ̂ = 1 − s*², s* = sup{s ∈ (0, 1): Δ(s) < δ_min} (Δ increases with s)."""
    if b.n_bar is None:
        return None
    if not np.isfinite(b.delta_min):
        return 0.0
    if b.delta_min <= 0 or _delta(0.0, b) >= b.delta_min:
        return None
    lo, hi = 0.0, 1.0 - 1e-15
    if _delta(hi, b) < b.delta_min:
        return 0.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _delta(mid, b) < b.delta_min else (lo, mid)
    return float(1.0 - lo * lo)


def _times(prod: ProductMDP, sigma: np.ndarray, progress: np.ndarray,
           p_sigma: np.ndarray) -> tuple[float, float]:
    """(T, D) of σ's chain: T = max over 𝒞 of the expected non-progress steps before the next
    progress step; D = max over p_σ > 0 of E[time to 𝒞 | 𝒞 reached]."""
    chain = prod.transitions[sigma].tocsr()
    in_c = accepting_states(prod, sigma, progress)
    T = D = 0.0
    if in_c.any():
        idx = np.flatnonzero(in_c)
        keep = ~progress[sigma[idx]]
        # t = 1 + [not progress] P t on 𝒞 (𝒞 is closed and every state reaches progress).
        sub = sp.diags(keep.astype(float)) @ chain[idx][:, idx]
        t = solve_linear(sub.tocsr(), np.ones(idx.size), 1.0)
        T = max(float(t.max()) - 1.0, 0.0)
    todo = (p_sigma > 0) & ~in_c
    if todo.any():
        idx = np.flatnonzero(todo)
        rows = chain[idx]
        # g = E[τ 1{τ < ∞}]: g = Σ P (p + g), g = 0 on 𝒞 and where p = 0.
        g = solve_linear(rows[:, idx].tocsr(), rows @ p_sigma, 1.0)
        D = float((g / p_sigma[idx]).max())
    return T, D
