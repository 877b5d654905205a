"""Discounted optimum: VI = PI = LP on hand-checked models and random ones, and = Storm."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st

from ltlcert.errors import ModelError
from ltlcert.mdp import FiniteMDP, evaluate_policy, random_mdp, solve_discounted
from ltlcert.mdp.storm import storm_check

METHODS = ["vi", "pi", "lp"]
TOL = 1e-9     # tolerance of the closed-form table (absolute)


def mdp_of(rows, groups, reward):
    return FiniteMDP(sp.csr_matrix(np.array(rows, dtype=float)), groups,
                     rewards={"r": np.array(reward, dtype=float)})


g = 0.9
TABLE = [
    # (name, model, gamma, closed-form optimal values)
    ("self-loop", mdp_of([[1]], [0, 1], [2.0]), g, [2 / (1 - g)]),
    ("one step then zero", mdp_of([[0, 1], [0, 1]], [0, 1, 2], [1, 0]), g, [1, 0]),
    ("wait for the big loop", mdp_of([[1, 0], [0, 1], [0, 1]], [0, 2, 3], [1, 0, 2]), g,
     [max(1 / (1 - g), g * 2 / (1 - g)), 2 / (1 - g)]),
    ("coin with absorption", mdp_of([[.5, .5], [0, 1]], [0, 1, 2], [1, 0]), g,
     [1 / (1 - 0.5 * g), 0]),
    ("storm example", mdp_of([[0, .5, .5], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [0, 2, 3, 4],
                             [1, 0, 2, .5]), g, [12.25, 20, 5]),
    ("gamma near one", mdp_of([[0, 1], [1, 0]], [0, 1, 2], [1, 0]), 0.999,
     [1 / (1 - 0.999 ** 2), 0.999 / (1 - 0.999 ** 2)]),
]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name, mdp, gamma, expected", TABLE, ids=[t[0] for t in TABLE])
def test_closed_form_table(name, mdp, gamma, expected, method):
    res = solve_discounted(mdp, "r", gamma, method=method, tol=1e-10)
    np.testing.assert_allclose(res.values, expected, rtol=0, atol=TOL * max(1, max(expected)))
    assert res.error_bound <= 1e-10 * max(1, max(expected)) + 1e-12
    assert res.method == method and res.values.shape == (mdp.n_states,)
    # The policy is optimal: evaluating it gives the optimal values.
    ev = evaluate_policy(mdp, res.policy, reward="r", gamma=gamma)
    np.testing.assert_allclose(ev.values, expected, rtol=0, atol=TOL * max(1, max(expected)))


@settings(max_examples=15)
@given(st.integers(1, 60), st.integers(0, 10**6), st.sampled_from([0.5, 0.9, 0.99]))
def test_methods_agree_on_random_models(n, seed, gamma):
    mdp = random_mdp(n, choices=(1, 4), successors=3, absorbing=0.1, seed=seed)
    results = [solve_discounted(mdp, "r", gamma, method=m, tol=1e-9) for m in METHODS]
    scale = 1 / (1 - gamma)
    for r in results[1:]:
        np.testing.assert_allclose(r.values, results[0].values, rtol=0, atol=1e-8 * scale)
    for r in results:   # the certificate holds against the exact (PI) answer
        assert np.abs(r.values - results[1].values).max() <= r.error_bound + 1e-9 * scale


@pytest.mark.parametrize("n, gamma, methods", [(200, 0.9, METHODS), (3000, 0.95, ["vi", "pi"]),
                                               (10_000, 0.99, ["vi", "pi"])])
def test_agrees_with_storm(n, gamma, methods):
    mdp = random_mdp(n, choices=(1, 4), successors=3, absorbing=0.05, seed=n)
    storm = storm_check(mdp, f'R{{"r"}}max=? [ Cdiscount={gamma} ]', precision=1e-10)
    for m in methods:
        ours = solve_discounted(mdp, "r", gamma, method=m, tol=1e-9).values
        np.testing.assert_allclose(ours, storm, rtol=1e-6, atol=0)


def test_vi_bound_is_certified_and_respects_tol():
    mdp = random_mdp(300, choices=(2, 3), seed=3)
    exact = solve_discounted(mdp, "r", 0.95, method="pi").values
    for tol in (1e-3, 1e-6):
        res = solve_discounted(mdp, "r", 0.95, method="vi", tol=tol)
        assert res.error_bound <= tol
        assert np.abs(res.values - exact).max() <= res.error_bound + 1e-12


def _exact_chain_values(mdp, policy, reward, gamma):
    """v = (I − γP)⁻¹ r in rational arithmetic for the float model itself (small n)."""
    from fractions import Fraction as F

    p = mdp.transitions[policy].toarray()
    n = len(policy)
    a = [[(1 if i == j else 0) - F(gamma) * F(p[i, j]) for j in range(n)] + [F(reward[i])]
         for i in range(n)]
    for c in range(n):                                 # Gauss-Jordan, exact
        piv = next(r for r in range(c, n) if a[r][c] != 0)
        a[c], a[piv] = a[piv], a[c]
        a[c] = [x / a[c][c] for x in a[c]]
        for r in range(n):
            if r != c and a[r][c] != 0:
                a[r] = [x - a[r][c] * y for x, y in zip(a[r], a[c])]
    return [row[n] for row in a]


@pytest.mark.parametrize("gamma", [0.999, 0.9999, 0.99999])
@pytest.mark.parametrize("method", METHODS)
def test_error_bound_covers_floating_point(gamma, method):
    # Near γ = 1 value iteration reaches a float fixpoint (d = B(x) − x exactly constant),
    # where the MacQueen half-width alone is 0 while the true error is ~ulp(v*)/(1 − γ).
    from fractions import Fraction as F

    mdp = FiniteMDP(sp.csr_matrix(np.array([[0.3, 0.7], [0.9, 0.1], [0.5, 0.5]])),
                    np.array([0, 2, 3]), {}, {}, initial=np.array([0]))
    reward = np.array([1000.0, 999.0, -0.1])
    res = solve_discounted(mdp, reward, gamma, method=method, max_iter=10**7)
    exact = _exact_chain_values(mdp, res.policy, reward[res.policy], gamma)
    err = max(abs(F(float(v)) - e) for v, e in zip(res.values, exact))
    assert err <= F(res.error_bound)
    assert res.error_bound <= 1e-9 * float(max(abs(e) for e in exact)) / (1 - gamma)


@pytest.mark.parametrize("gamma", [0.0, 1.0, -0.5, 1.5])
def test_gamma_outside_unit_interval(gamma):
    mdp = random_mdp(3, seed=0)
    with pytest.raises(ModelError, match=r"gamma must lie in \(0, 1\)"):
        solve_discounted(mdp, "r", gamma)
    with pytest.raises(ModelError, match=r"gamma must lie in \(0, 1\)"):
        evaluate_policy(mdp, mdp.row_groups[:-1], reward="r", gamma=gamma)


def test_bad_arguments():
    mdp = random_mdp(3, choices=2, seed=0)
    with pytest.raises(ModelError, match="unknown method 'xx'"):
        solve_discounted(mdp, "r", 0.9, method="xx")
    with pytest.raises(ModelError, match="unknown reward model 'nope'"):
        solve_discounted(mdp, "nope", 0.9)
    with pytest.raises(ModelError, match=r"policy has shape \(2,\), expected \(3,\)"):
        evaluate_policy(mdp, [0, 2], reward="r", gamma=0.9)
    with pytest.raises(ModelError, match="policy picks choice 0 in state 1, whose choices are 2..3"):
        evaluate_policy(mdp, [0, 0, 4], reward="r", gamma=0.9)
    with pytest.raises(ModelError, match="integer"):
        evaluate_policy(mdp, [0.0, 2.0, 4.0], reward="r", gamma=0.9)
    with pytest.raises(ModelError, match="needs gamma"):
        evaluate_policy(mdp, [0, 2, 4], reward="r")
    with pytest.raises(ModelError, match="needs formula"):
        evaluate_policy(mdp, [0, 2, 4])


def test_evaluate_policy_matches_storm_on_the_induced_chain():
    mdp = random_mdp(500, choices=(1, 4), seed=11)
    policy = mdp.row_groups[1:] - 1         # last choice of every state
    chain = mdp.restrict(np.isin(np.arange(mdp.n_choices), policy))
    storm = storm_check(chain, 'R{"r"}max=? [ Cdiscount=0.9 ]', precision=1e-12)
    res = evaluate_policy(mdp, policy, reward="r", gamma=0.9)
    np.testing.assert_allclose(res.values, storm, rtol=1e-9)
    assert res.error_bound < 1e-9


@pytest.mark.parametrize("tol", [0.0, -1.0, float("nan"), float("inf")])
def test_tol_must_be_finite_and_positive(tol):
    # NaN used to pass the old ``tol <= 0`` check and run value iteration to max_iter.
    with pytest.raises(ModelError, match="tol must be a finite positive number"):
        solve_discounted(random_mdp(3, choices=2, seed=0), "r", 0.9, tol=tol)


def test_vi_stops_at_the_rounding_floor_instead_of_sweeping_forever():
    # tol far below what float arithmetic can certify at γ = 0.99999: value iteration used to
    # run all max_iter sweeps and fail; it now stops once the half-width only jitters, and
    # error_bound says honestly what was reached.
    mdp = random_mdp(200, choices=(1, 3), successors=3, seed=1)
    res = solve_discounted(mdp, "r", 0.99999, method="vi", tol=1e-12, max_iter=200_000)
    assert res.iterations < 5_000 and res.error_bound > 1e-12
    exact = solve_discounted(mdp, "r", 0.99999, method="pi")
    assert np.abs(res.values - exact.values).max() <= res.error_bound + exact.error_bound
