"""LTL model checking of finite MDPs through the LDBA product (docs/design.md §12, §13).

``pmax`` gives, per MDP state, the maximal probability that a path satisfies the formula, and
an optimal finite-memory policy (memoryless on product states (s, q, V)). ``evaluate_policy``
gives the satisfaction probability or the discounted value of a fixed policy by Markov-chain
analysis (bottom SCCs = end components of the induced chain, and linear solves).
"""

from __future__ import annotations

import time
import numpy as np

from ltlcert.automata.ldba import LDBA
from ltlcert.errors import ModelError
from ltlcert.mdp.model import FiniteMDP
from ltlcert.mdp.product import ProductMDP, product
from ltlcert.mdp.qualitative import accepting_end_components, attractor_policy, backward_reachable
from ltlcert.mdp.reach import max_reachability
from ltlcert.mdp.solve import SolveResult, check_gamma, check_policy, check_scale, solve_linear

__all__ = ["PmaxResult", "pmax", "evaluate_policy", "as_ldba", "accepting_sinks"]


class PmaxResult:
    """Result of :func:`pmax` / :func:`evaluate_policy` with a formula.

    values : (n_states,) — per MDP state (per product state if a product was given);
    policy : (n_product_states,) int — product choice per product state (optimal for pmax);
    product : the ProductMDP the values refer to; product_values (n_product_states,);
    error_bound : certified bound on ‖values − exact‖∞ (rounding included); iterations;
    time_s; solver: "product", "product without V" or "layers". After the layered solver (co-safety automata) ``product``, ``product_values`` and
    ``policy`` are built on first access (the solve itself needs no product), as is the
    V-product after the solve without V.
    """

    def __init__(self, values, policy, product_mdp, product_values, error_bound, iterations,
                 time_s, lazy=None, solver: str = "product") -> None:
        self.values, self.error_bound, self.solver = values, float(error_bound), solver
        self.iterations, self.time_s = int(iterations), float(time_s)
        self._policy, self._product, self._product_values = policy, product_mdp, product_values
        self._lazy = lazy

    def _build(self) -> None:
        if self._product is None:
            self._product, self._product_values, self._policy = self._lazy()

    @property
    def product(self) -> ProductMDP:
        self._build()
        return self._product

    @property
    def product_values(self) -> np.ndarray:
        self._build()
        return self._product_values

    @property
    def policy(self) -> np.ndarray:
        self._build()
        return self._policy


def as_ldba(spec) -> LDBA:
    """An LDBA from an LDBA, a Formula or formula text (translated by ``ltlcert.automata``)."""
    if isinstance(spec, LDBA):
        return spec
    from ltlcert.automata.translate import translate

    return translate(spec)


def accepting_sinks(ldba: LDBA) -> np.ndarray | None:
    """(n,) bool states that loop on every letter through every F_i, when all acceptance
    marks are on such loops (a co-safety automaton, e.g. for F(a & F b)); else None."""
    n = ldba.n_states
    sink = (ldba.next == np.arange(n)[:, None]).all(axis=1) & ldba.acc.all(axis=(0, 2))
    return None if ldba.acc.any(axis=0)[~sink].any() else sink


def _accepting_targets(prod: FiniteMDP, marks: np.ndarray, reset: np.ndarray, n_sets: int,
                       sink_q: np.ndarray | None = None, state_q: np.ndarray | None = None,
                       need_policy: bool = True):
    """Accepting-EC states and a policy inside them that takes a V-reset choice infinitely
    often (a reset happens iff every F_i was visited since the last one).

    With a co-safety automaton (``sink_q``) the accepting ECs are exactly the product states
    over accepting sinks, where every choice is accepting: no MEC decomposition is needed.
    """
    if sink_q is not None:
        return sink_q[state_q], prod.row_groups[:-1].copy()
    acc, mecs = accepting_end_components(prod, marks, n_sets)
    if not need_policy:
        return acc, prod.row_groups[:-1].copy()
    allowed = mecs.choices & acc[prod.choice_state]
    goal = reset & allowed
    has_goal = np.bincount(prod.choice_state[goal], minlength=prod.n_states) > 0
    _, toward = backward_reachable(prod, has_goal, allowed)
    return acc, attractor_policy(prod, np.where(has_goal, -1, toward), allowed, goal)


def _solve_product(prod: ProductMDP, choices: np.ndarray | None = None,
                   need_policy: bool = True):
    """Max satisfaction probability per product state using only the allowed choices.

    The policy inside accepting ECs needs V in the state when m > 1 (``need_policy=False``
    skips it: the values do not depend on V).
    """
    sub = prod if choices is None else prod.restrict(choices)
    keep = np.arange(prod.n_choices) if choices is None else np.flatnonzero(choices)
    acc, in_acc_policy = _accepting_targets(sub, prod.choice_acc[keep], prod.choice_reset[keep],
                                            prod.n_acc, accepting_sinks(prod.ldba), prod.state_q,
                                            need_policy)
    r = max_reachability(sub, acc)
    policy = keep[np.where(acc, in_acc_policy, r.policy)]
    return r.values, policy, r.error_bound, r.iterations


def pmax(mdp: FiniteMDP, spec, *, product_mdp: ProductMDP | None = None) -> PmaxResult:
    """Pmax(s ⊨ φ) for every MDP state s, with an optimal policy on the product.

    Parameters
    ----------
    mdp : FiniteMDP — its labels must include every atomic proposition of φ.
    spec : LDBA, Formula or str — the formula φ (translated with ``translate``).
    product_mdp : optional pre-built ``product(mdp, ldba, states=all)`` to reuse (by default
        ``prune=False``: every (s, q, v) of the product is kept).

    Returns
    -------
    PmaxResult; ``values[s]`` is the value of product state (s, q_0, full). ``solver`` says
    how it was computed: "layers" (co-safety automaton, see :func:`_pmax_layers`), "product
    without V" (m > 1: values on the smaller product) or "product"; in the first two cases
    the product and the policy are built when first read.

    Raises
    ------
    ModelError — a label of φ unknown to the MDP (the message lists the known ones).
    """
    start = time.perf_counter()
    ldba = as_ldba(spec)
    layers = _layer_order(ldba)
    if product_mdp is None and layers is not None:
        return _pmax_layers(mdp, ldba, layers, start)
    if product_mdp is None and ldba.n_acc > 1:
        return _pmax_without_v(mdp, ldba, start)
    # Every (s, q, v) is kept (no reachability pruning): values of the states reachable
    # from (s, q_0, full) do not depend on the others, and the BFS is saved.
    prod = product_mdp if product_mdp is not None else product(
        mdp, ldba, states=np.arange(mdp.n_states), prune=False)
    values, policy, bound, iters = _solve_product(prod)
    return PmaxResult(values[prod.roots], policy, prod, values, bound, iters,
                      time.perf_counter() - start)


def _pmax_without_v(mdp: FiniteMDP, ldba: LDBA, start: float) -> PmaxResult:
    """Values on the product without V (2**m − 1 times smaller): accepting ECs of the
    generalized Büchi marks decide them. The V-product and its policy are built on access."""
    states = np.arange(mdp.n_states)
    flat = product(mdp, ldba, states=states, track_v=False, prune=False)
    values, _, bound, iters = _solve_product(flat, need_policy=False)

    def build():
        prod = product(mdp, ldba, states=states, prune=False)
        product_values, policy, _, _ = _solve_product(prod)
        return prod, product_values, policy

    return PmaxResult(values[flat.roots], None, None, None, bound, iters,
                      time.perf_counter() - start, lazy=build, solver="product without V")


def _layer_order(ldba: LDBA) -> list[int] | None:
    """Automaton states, successors first, when the automaton is co-safety (acceptance only
    on accepting sinks), has no ε-edges and its letter graph is acyclic apart from self-loops
    (e.g. F(a & F(b & F(c & F d)))); None otherwise."""
    sink = accepting_sinks(ldba)
    if sink is None or ldba.has_epsilon:
        return None
    succ = [set(ldba.next[q].tolist()) - {q} for q in range(ldba.n_states)]
    order: list[int] = []
    while len(order) < ldba.n_states:
        ready = [q for q in range(ldba.n_states) if q not in order and succ[q] <= set(order)]
        if not ready:
            return None
        order += ready
    return order


def _pmax_layers(mdp: FiniteMDP, ldba: LDBA, order: list[int], start: float) -> PmaxResult:
    """Pmax by automaton layers, without building the product (docs/design.md §12; a speed-up).

    In layer q the automaton reads L(s): states with δ(q, L(s)) = q stay in the layer, the
    others leave to the layer q' = δ(q, L(s)) with value max_a Σ P(a, s') X[q', s'], where
    X[q'] is already solved. Each layer is a first-hit problem on the MDP itself
    (:func:`max_first_hit`); the layers' error bounds add up (the solve is nonexpansive in
    the exit values).
    """
    from ltlcert.mdp.reach import max_first_hit
    from ltlcert.mdp.solve import bellman, greedy

    letters = mdp.label_letters(ldba.aps)
    sink = accepting_sinks(ldba)
    g, cs = mdp.row_groups, mdp.choice_state
    x = np.zeros((ldba.n_states, mdp.n_states))
    choice = np.tile(g[:-1], (ldba.n_states, 1))
    zero = np.zeros(mdp.n_choices)
    bound, iters = 0.0, 0
    for q in order:
        if sink[q]:
            x[q] = 1.0
            continue
        nq = ldba.next[q, letters]
        inner = nq == q
        exit_values = np.zeros(mdp.n_states)
        for q2 in np.unique(nq[~inner]).tolist():
            sel = nq == q2
            lo, hi = x[q2].min(), x[q2].max()
            if lo == hi:      # e.g. the accepting sink: every choice is optimal, no matvec
                exit_values[sel] = lo
                continue      # choice[q, sel] stays the first choice
            v, qv = bellman(mdp.transitions, zero, g, x[q2], 1.0)
            exit_values[sel] = v[sel]
            choice[q, sel] = greedy(qv, v, g, cs)[sel]
        r = max_first_hit(mdp, ~inner, np.clip(exit_values, 0.0, 1.0))
        x[q] = r.values
        choice[q, inner] = r.policy[inner]
        bound += r.error_bound
        iters += r.iterations

    def build():
        prod = product(mdp, ldba, states=np.arange(mdp.n_states), prune=False)
        s, q = prod.state_s, prod.state_q
        return prod, x[q, s], prod.row_groups[:-1] + (choice[q, s] - g[s])

    return PmaxResult(x[ldba.initial], None, None, None, bound, iters,
                      time.perf_counter() - start, lazy=build, solver="layers")


def evaluate_policy(mdp: FiniteMDP, policy, *, formula=None, reward=None,
                    gamma: float | None = None):
    """Value of a fixed policy: satisfaction probability of ``formula`` or discounted reward.

    Parameters
    ----------
    mdp : FiniteMDP or ProductMDP
    policy : (n_states,) int — a choice (row index) per state of ``mdp``. On a plain MDP with
        a formula the policy is memoryless and the automaton's ε-moves are resolved optimally
        (the probability that the chain's path satisfies φ); on a ProductMDP it is a
        product-state policy (ε included) and ``formula`` defaults to the product's LDBA.
    formula : LDBA, Formula or str, optional
    reward : str or (n_choices,) array, optional — with ``gamma`` in (0, 1).

    Returns
    -------
    PmaxResult (formula) or SolveResult (reward), values per state of ``mdp``.
    """
    start = time.perf_counter()
    policy = check_policy(mdp, policy)
    if formula is not None and reward is not None:
        raise ModelError("evaluate_policy takes formula= or reward=, not both")
    if formula is None and reward is None and not isinstance(mdp, ProductMDP):
        raise ModelError("evaluate_policy needs formula= (an LDBA or LTL text) or reward=")
    if reward is not None:
        if gamma is None:
            raise ModelError("evaluate_policy with reward= needs gamma= in (0, 1)")
        g = check_gamma(gamma)
        r = mdp.reward_vector(reward)[policy]
        check_scale(r, g)
        p = mdp.transitions[policy]
        v = solve_linear(p, r, g)
        residual = float(np.abs(r + g * (p @ v) - v).max(initial=0.0))
        return SolveResult(v, policy, residual / (1.0 - g), 1, "evaluate",
                           time.perf_counter() - start)
    if isinstance(mdp, ProductMDP) and (formula is None or as_ldba(formula) is mdp.ldba):
        chosen = np.zeros(mdp.n_choices, dtype=bool)
        chosen[policy] = True
        values, pol, bound, iters = _solve_product(mdp, chosen)
        return PmaxResult(values, pol, mdp, values, bound, iters, time.perf_counter() - start)
    prod = product(mdp, as_ldba(formula), states=np.arange(mdp.n_states), prune=False)
    # Keep each product state's copy of the policy's MDP choice, and every ε-choice.
    allowed = prod.is_epsilon | (prod.choice_mdp == policy[prod.state_s[prod.choice_state]])
    values, pol, bound, iters = _solve_product(prod, allowed)
    return PmaxResult(values[prod.roots], pol, prod, values, bound, iters,
                      time.perf_counter() - start)
