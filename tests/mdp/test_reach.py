"""Pmax reachability: the certified error bound is sound (also on slow, nearly-EC models)."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import assume, given, settings, strategies as st

from ltlcert.mdp import FiniteMDP, random_mdp
from ltlcert.mdp import reach
from ltlcert.mdp.qualitative import _choices_leaving, maximal_end_components
from ltlcert.mdp.storm import storm_check


def slow_coin(eps):
    """State 0 stays w.p. 1 − eps, else target 1 or sink 2 alike: Pmax(F 1) = 0.5 at 0."""
    t = sp.csr_matrix(np.array([[1 - eps, eps / 2, eps / 2], [0, 1, 0], [0, 0, 1.0]]))
    return FiniteMDP(t, np.arange(4), {"a": np.array([False, True, False])})


def slowed(mdp, eps):
    """Every choice stays put w.p. 1 − eps: expected times to leave grow like 1/eps."""
    stay = sp.csr_matrix((np.ones(mdp.n_choices), (np.arange(mdp.n_choices), mdp.choice_state)),
                         shape=mdp.transitions.shape)
    return FiniteMDP((eps * mdp.transitions + (1 - eps) * stay).tocsr(), mdp.row_groups,
                     mdp.labels)


def quotient(mdp, target):
    """The quotient ``max_reachability`` certifies on, and its exact-solve values."""
    values = target.astype(float)
    r = reach.max_reachability(mdp, target)
    u = ~(target | r.prob0 | r.prob1)
    inside = u[mdp.choice_state] & ~_choices_leaving(mdp, u)
    qt = reach._Quotient(mdp, u, values, maximal_end_components(mdp, inside))
    x, _, _ = reach._policy_iteration_absorbing(qt, 10_000)
    return qt, x


@pytest.mark.parametrize("eps", [1e-4, 1e-6, 1e-8])
@pytest.mark.parametrize("offset", [5e-7, -5e-7, 1e-5, -3e-9])
def test_wrong_values_are_not_certified(eps, offset):
    # The reviewer's reproducer: the old check B(x + δ) ≤ x + δ + 1e-14 certified δ = 1e-13
    # for x = 0.5 ± 5e-7 (at eps = 1e-8: the slack times the expected time 1e8 covers it).
    qt, _ = quotient(slow_coin(eps), np.array([False, True, False]))
    assert qt.n == 1
    assert reach._certify_bound(qt, np.array([0.5 + offset])) >= abs(offset)


@pytest.mark.parametrize("eps", [1e-2, 1e-4, 1e-6, 1e-8])
def test_correct_values_certify_a_small_bound(eps):
    r = reach.max_reachability(slow_coin(eps), np.array([False, True, False]))
    assert abs(r.values[0] - 0.5) <= r.error_bound
    # ~ expected time to leave (1/eps) × rounding: no better bound is provable in floats.
    assert r.error_bound <= max(1e-13, 1e-13 / eps)


def test_chain_whose_first_state_never_leaves_u_in_one_step():
    # 0 → 1 surely, 1 → target/sink: B(x + δ) = x + δ exactly at state 0, so a uniform δ is
    # never strict; the exit-time weights make it so.
    t = sp.csr_matrix(np.array([[0, 1.0, 0, 0], [0, 0, 0.3, 0.7], [0, 0, 1.0, 0],
                                [0, 0, 0, 1.0]]))
    mdp = FiniteMDP(t, np.arange(5), {})
    r = reach.max_reachability(mdp, np.array([False, False, True, False]))
    np.testing.assert_allclose(r.values, [0.3, 0.3, 1, 0], rtol=0, atol=1e-15)
    assert r.error_bound <= 1e-12


def labelled(n, seed, eps):
    mdp = random_mdp(n, choices=(1, 3), successors=3, aps=("a",), label_prob=0.15,
                     absorbing=0.2, seed=seed)
    return mdp if eps is None else slowed(mdp, eps)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 60), st.integers(0, 10**6), st.sampled_from([None, 1e-2, 1e-3]))
def test_bound_covers_storms_values(n, seed, eps):
    mdp = labelled(n, seed, eps)
    r = reach.max_reachability(mdp, mdp.labels["a"])
    # (Storm's sound solver stalls on slower models at this precision.)
    expected = storm_check(mdp, 'Pmax=? [ F "a" ]', precision=1e-10)
    assert np.abs(r.values - expected).max() <= r.error_bound + 1e-10
    # Slowing by eps multiplies the expected times (and so the bound) by 1/eps.
    assert r.error_bound <= (1e-9 if eps is None else 1e-10 / eps)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 60), st.integers(0, 10**6), st.sampled_from([None, 1e-3, 1e-6]),
       st.floats(-13, -3), st.integers(0, 2**32 - 1))
def test_perturbed_values_are_never_under_certified(n, seed, eps, log_size, noise_seed):
    mdp = labelled(n, seed, eps)
    qt, x = quotient(mdp, mdp.labels["a"])
    assume(qt.n > 0)             # counted by hypothesis, unlike a silent return
    exact_bound = reach._certify_bound(qt, x)
    noise = np.random.default_rng(noise_seed).uniform(-1, 1, qt.n) * 10.0 ** log_size
    wrong = np.clip(x + noise, 0.0, 1.0)
    # The true error of `wrong` is at least its distance to x minus x's own error.
    assert reach._certify_bound(qt, wrong) >= np.abs(wrong - x).max() - exact_bound
