"""Numerical checks of the lemmas of proofs/theorem.md on random small instances."""

import itertools

import numpy as np
import pytest

from ltlcert.automata.translate import translate
from ltlcert.certify.audit import instance_from_mdp
from ltlcert.certify.bounds import keep_set, lure_count, reach_profile, theorem_bound
from ltlcert.certify.exact import (optimal_policy, policy_values, positive_pmax,
                                   positive_satisfaction, satisfaction)
from ltlcert.certify.reward import shaped_reward
from ltlcert.mdp.generate import random_mdp

FORMULAS = ["GF(a & X b)", "F(a & F b)", "GF a & GF b", "FG a", "!a U b", "G(a -> F b)",
            "F(a & F b) | F(b & (!a U (a & b)))"]


def _instance(seed, formula, n=4, choices=(1, 2), successors=2, r_d=-1.0):
    mdp = random_mdp(n, choices=choices, successors=successors, label_prob=0.4, seed=seed)
    rng = np.random.default_rng(seed)
    return instance_from_mdp(f"rand{seed}", mdp, translate(formula), rng.random((n, 2)),
                             r_n=-0.5, r_d=r_d)


def _reward(inst, r_g):
    return shaped_reward(inst.prod, inst.marks, inst.distance, r_g=r_g, r_n=inst.r_n,
                         r_d=inst.r_d, trap_semantics=inst.trap_semantics)


@pytest.mark.parametrize("formula", ["GF a & GF b", "FG a", "GF(a & X b)", "!a U b"])
def test_progress_bscc_matches_h3(formula):
    """Lemma 1: accepting BSCCs = those with a progress choice (vs H3's evaluate_policy)."""
    from ltlcert.mdp.checking import evaluate_policy

    inst = _instance(7, formula, n=30, choices=(1, 3), successors=3)
    sr = _reward(inst, 1.0)
    rng = np.random.default_rng(0)
    prod = inst.prod
    for _ in range(3):
        pol = prod.row_groups[:-1] + rng.integers(0, np.diff(prod.row_groups))
        ours = satisfaction(prod, pol, sr.progress)
        h3 = evaluate_policy(prod, pol).product_values
        assert np.abs(ours - h3).max() < 1e-8
        assert ((ours > 0) == positive_satisfaction(prod, pol, sr.progress)).all()
    from ltlcert.mdp.checking import pmax

    h3_pmax = pmax(prod.mdp, prod.ldba, product_mdp=prod).product_values
    assert ((h3_pmax > 1e-12) == positive_pmax(prod, sr.progress)).all()


def _policies(prod, limit=300):
    """All deterministic stationary policies, or ``limit`` random ones if there are more."""
    counts = np.diff(prod.row_groups)
    if np.prod(counts.astype(float)) > limit:
        rng = np.random.default_rng(1)
        return [prod.row_groups[:-1] + rng.integers(0, counts) for _ in range(limit)]
    return [prod.row_groups[:-1] + np.array(c) for c in
            itertools.product(*[range(k) for k in counts])]


@pytest.mark.parametrize("seed,formula", [(s, f) for s in range(4) for f in FORMULAS[:4]])
def test_upper_bound_by_enumeration(seed, formula):
    """Lemma 4: P_π(x) = 0 ⇒ v_π(x) ≤ r_g (C'(x) + [cyclic]/(1 − γ^ℓ)), every policy."""
    inst = _instance(seed, formula, n=3)
    pols = _policies(inst.prod)
    r_g, gamma = 5.0, 0.95
    sr = _reward(inst, r_g)
    lure = lure_count(inst.prod, sr.is_rg, sr.progress)
    cyc = np.where(lure.reaches_cycle, 1 / (1 - gamma ** lure.ell), 0.0)
    bound = r_g * (np.maximum(lure.C, 0) + cyc)
    for pol in pols:
        v = policy_values(inst.prod, pol, sr.reward, gamma)
        zero = satisfaction(inst.prod, pol, sr.progress) == 0
        assert (v[zero] <= bound[zero] + 1e-9).all()


@pytest.mark.parametrize("seed,formula", [(s, f) for s in range(4) for f in FORMULAS])
def test_lower_bound(seed, formula):
    """Lemma 5: v*(x) ≥ [p_k (r_g + M) γ^k − M]/(1 − γ) for every k."""
    inst = _instance(seed, formula, n=5)
    r_g, gamma = 3.0, 0.9
    sr = _reward(inst, r_g)
    v = optimal_policy(inst.prod, sr.reward, gamma).values
    target, _ = keep_set(inst.prod, sr.is_rg)
    for k, p in reach_profile(inst.prod, target, 12):
        low = (p * (r_g + sr.M) * gamma ** k - sr.M) / (1 - gamma)
        assert (v >= low - 1e-7).all(), k


def test_bound_is_sound_on_random_instances():
    """Theorem A: wherever (★) holds the exact optimum satisfies φ with positive probability."""
    checked = 0
    for seed in range(6):
        for formula in FORMULAS:
            inst = _instance(seed, formula, n=6, choices=(1, 3), successors=2)
            sat = positive_pmax(inst.prod, _reward(inst, 1.0).progress)
            for r_g in (2.0, 50.0):
                sr = _reward(inst, r_g)
                b = theorem_bound(inst.prod, sr.is_rg, sr.progress, sr.M, r_g, k_max=60)
                for gamma in (0.9, 0.99):
                    covered = sat & (b.gamma < gamma)
                    if not covered.any():
                        continue
                    opt = optimal_policy(inst.prod, sr.reward, gamma)
                    ok = positive_satisfaction(inst.prod, opt.policy, sr.progress)
                    assert ok[covered].all(), (seed, formula, r_g, gamma)
                    checked += int(covered.sum())
    assert checked > 100


def test_shaped_reward_refuses_a_product_without_v_for_two_sets():
    from ltlcert.errors import ModelError
    from ltlcert.mdp.product import product

    inst = _instance(3, "GF a & GF b")
    flat = product(random_mdp(4, choices=(1, 2), successors=2, label_prob=0.4, seed=3),
                   inst.prod.ldba, track_v=False)
    with pytest.raises(ModelError, match="R_p needs V: the LDBA has 2 acceptance sets"):
        shaped_reward(flat, inst.marks, inst.distance, r_g=10.0, r_n=-0.5)
