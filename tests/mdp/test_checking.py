"""Pmax of LTL formulas and policy evaluation, against Storm (LTL model checking) and by hand."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st

from ltlcert.automata.translate import translate
from ltlcert.errors import ModelError
from ltlcert.mdp import FiniteMDP, evaluate_policy, pmax, random_mdp
from ltlcert.mdp.storm import storm_check, storm_formula, to_stormpy

from mdp_automata import FORMULAS, hand_ldba

STORM = {f: storm_formula(f) for f in FORMULAS}
ATOL = 1e-6


def labelled(n, seed, absorbing=0.3):
    return random_mdp(n, choices=(1, 3), successors=2, aps=("a", "b", "c", "d"),
                      label_prob=[0.1, 0.1, 0.2, 0.1], absorbing=absorbing, seed=seed)


def storm_pmax(model, formula):
    return storm_check(model, f"Pmax=? [ {STORM[formula]} ]", precision=1e-10)


@pytest.mark.parametrize("formula", FORMULAS)
def test_pmax_matches_storm_on_10k_states(formula):
    mdp = labelled(10_000, seed=17)
    expected = storm_pmax(to_stormpy(mdp, all_initial=True), formula)
    res = pmax(mdp, hand_ldba(formula))
    assert np.abs(res.values - expected).max() <= ATOL
    assert res.error_bound <= ATOL
    assert 0.05 < np.mean((expected > 1e-9) & (expected < 1 - 1e-9)) or formula == "a U (b U c)"


@pytest.mark.parametrize("formula", FORMULAS)
def test_pmax_with_translated_automaton_matches_storm(formula):
    mdp = labelled(1500, seed=3)
    res = pmax(mdp, formula)                       # text → translate → product
    assert np.abs(res.values - storm_pmax(mdp, formula)).max() <= ATOL


@settings(max_examples=20)
@given(st.sampled_from(FORMULAS), st.integers(1, 80), st.integers(0, 10**6),
       st.sampled_from([0.0, 0.3, 0.6]))
def test_pmax_matches_storm_on_random_models(formula, n, seed, absorbing):
    mdp = labelled(n, seed, absorbing)
    assert np.abs(pmax(mdp, hand_ldba(formula)).values - storm_pmax(mdp, formula)).max() <= ATOL


@settings(max_examples=20)
@given(st.sampled_from(FORMULAS), st.integers(1, 80), st.integers(0, 10**6))
def test_optimal_policy_achieves_pmax(formula, n, seed):
    mdp = labelled(n, seed)
    res = pmax(mdp, hand_ldba(formula))
    ev = evaluate_policy(res.product, res.policy)
    np.testing.assert_allclose(ev.values, res.product_values, rtol=0, atol=1e-9)


def test_closed_form_gamble():
    # State 0: a safe choice to 2 (never a) or a coin 0.3 → 1 (a, absorbing) / 0.7 → 2.
    t = sp.csr_matrix(np.array([[0, 0, 1.0], [0, .3, .7], [0, 1.0, 0], [0, 0, 1.0]]))
    mdp = FiniteMDP(t, [0, 2, 3, 4], {"a": np.array([False, True, False]),
                                      "b": np.array([False, False, True])})
    assert pmax(mdp, "F a").values.tolist() == pytest.approx([0.3, 1, 0], abs=1e-12)
    assert pmax(mdp, "G !a").values.tolist() == pytest.approx([1, 0, 1], abs=1e-12)
    assert pmax(mdp, "FG b").values.tolist() == pytest.approx([1, 0, 1], abs=1e-12)
    assert pmax(mdp, "GF a & GF b").values.tolist() == pytest.approx([0, 0, 0], abs=1e-12)
    assert pmax(mdp, "X a").values.tolist() == pytest.approx([0.3, 1, 0], abs=1e-12)


@settings(max_examples=15)
@given(st.sampled_from(FORMULAS), st.integers(1, 60), st.integers(0, 10**6))
def test_memoryless_policy_matches_storm_on_induced_chain(formula, n, seed):
    mdp = labelled(n, seed)
    policy = mdp.row_groups[:-1] + (np.arange(n) % np.diff(mdp.row_groups))
    chain = mdp.restrict(np.isin(np.arange(mdp.n_choices), policy))
    res = evaluate_policy(mdp, policy, formula=hand_ldba(formula))
    assert np.abs(res.values - storm_pmax(chain, formula)).max() <= ATOL


def test_unknown_label_names_it_and_lists_known_ones():
    mdp = labelled(5, 0)
    with pytest.raises(ModelError, match=r"label 'goal'.*known labels: a, b, c, d"):
        pmax(mdp, "F goal")
    with pytest.raises(ModelError, match=r"label 'zz'"):
        evaluate_policy(mdp, mdp.row_groups[:-1], formula="G zz")


def test_translated_and_hand_automata_agree():
    mdp = labelled(400, seed=9)
    for f in FORMULAS:
        np.testing.assert_allclose(pmax(mdp, translate(f)).values, pmax(mdp, hand_ldba(f)).values,
                                   atol=1e-9)


@settings(max_examples=20)
@given(st.sampled_from(["F a", "a U (b U c)", "F(a & F(b & F(c & F d)))"]),
       st.integers(1, 80), st.integers(0, 10**6))
def test_layered_and_product_solvers_agree(formula, n, seed):
    from ltlcert.mdp import product
    from ltlcert.mdp.checking import _layer_order

    mdp = labelled(n, seed)
    ldba = hand_ldba(formula) if formula in FORMULAS else translate(formula)
    assert _layer_order(ldba) is not None            # co-safety: the layered solver runs
    layered = pmax(mdp, ldba)
    full = pmax(mdp, ldba, product_mdp=product(mdp, ldba, states=np.arange(n), prune=False))
    np.testing.assert_allclose(layered.values, full.values, atol=1e-9)
    np.testing.assert_allclose(layered.product_values, full.product_values, atol=1e-9)
    assert layered.error_bound <= 1e-9


@settings(max_examples=15)
@given(st.integers(1, 80), st.integers(0, 10**6))
def test_values_without_v_equal_values_with_v(n, seed):
    from ltlcert.mdp import product

    mdp = labelled(n, seed)
    ldba = hand_ldba("GF a & GF b")
    fast = pmax(mdp, ldba)                               # no V in the state
    full = pmax(mdp, ldba, product_mdp=product(mdp, ldba, states=np.arange(n), prune=False))
    np.testing.assert_allclose(fast.values, full.values, atol=1e-9)
    np.testing.assert_allclose(fast.product_values, full.product_values, atol=1e-9)
