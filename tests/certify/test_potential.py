"""The potential reward (issue 14, proofs/theorem.md §5): its solver against independent ones,
shaping invariance, Theorem C's bound, the hand-made instances and the random search."""

import json

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st

from ltlcert.automata.reward_kinds import (accepting_discount, level_table, potential,
                                           potential_step)
from ltlcert.certify.audit import _pmax_values, audit_instance
from ltlcert.certify.examples import EXAMPLES
from ltlcert.certify.exact import optimal_policy, satisfaction
from ltlcert.certify.potential_bound import max_expected_count, potential_bound
from ltlcert.certify.reward import potential_reward, shaped_reward
from ltlcert.certify.search import _instance, potential_failures, search_potential
from ltlcert.errors import ConfigError, ModelError
from ltlcert.mdp.generate import random_mdp
from ltlcert.mdp.model import FiniteMDP
from ltlcert.mdp.solve import solve_discounted

GAMMAS = (0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99, 0.995, 0.999)


# -- the shared reward code -------------------------------------------------------------------
def test_level_table_takes_the_nearest_pending_set():
    sweep = np.array([[0, 1, 2, -1], [2, 0, -1, -1]])       # m = 2, four states
    lv, top = level_table(sweep)
    assert top == 2
    assert lv[0b01].tolist() == [0, 1, 2, 3]                  # only F_1 pending
    assert lv[0b10].tolist() == [2, 0, 3, 3]                  # only F_2 pending
    assert lv[0b11].tolist() == [0, 0, 2, 3]                  # min over both


def test_potential_step_by_hand():
    g = 0.96
    gb = accepting_discount(g)
    assert gb == pytest.approx(0.8)
    phi = potential(np.array([1, 0, 2]), np.array([2.0, 0.0, 9.0]), r_g=10, shaping=1.0,
                    top=1, diameter=4.0)
    # one level done less half a level for d = D/2; all done; none done, d beyond D clipped
    assert phi.tolist() == pytest.approx([10 * (1 - 0.5) / 2, 10.0, 10 * (0 - 1) / 2])
    assert potential(np.array([1]), np.array([2.0]), r_g=10, shaping=0.5, top=1,
                     diameter=4.0).tolist() == pytest.approx([0.5 * 2.5])
    with pytest.raises(ConfigError, match="diameter > 0"):
        potential(np.array([1]), np.array([2.0]), r_g=10, shaping=1.0, top=1, diameter=0.0)
    r, d = potential_step(np.array([False, True, True, False]), np.array([1.0, 2, 2, 3]),
                          np.array([4.0, 5, 5, 6]), np.array([False, False, True, True]),
                          np.array([False, False, True, False]), r_g=10.0, gamma=g)
    assert d.tolist() == pytest.approx([g, gb, gb, g])
    # plain step; progress step; terminating round (pays r_g, Φ' = 0); trap (Φ' = 0)
    assert r.tolist() == pytest.approx([g * 4 - 1, 10 * (1 - gb) + gb * 5 - 2, 10 - 2, -3])
    with pytest.raises(ConfigError, match="gamma in"):
        accepting_discount(1.0)


# -- the per-choice discount solver against independent ones -----------------------------------
def _random_discounted(seed, n=12):
    mdp = random_mdp(n, choices=(1, 3), successors=3, seed=seed)
    rng = np.random.default_rng(seed)
    disc = rng.choice([0.9, 0.97], size=mdp.n_choices)
    reward = rng.normal(size=mdp.n_choices)
    return mdp, disc, reward


def _with_death(mdp, disc, reward):
    """Γ(c) P(c) as γ_max P'(c) with a 0-reward absorbing sink taking the rest: an ordinary
    discounted MDP with the same values (the textbook reduction, built independently)."""
    g = float(disc.max())
    p = sp.diags(disc / g) @ mdp.transitions
    n = mdp.n_states
    rest = np.maximum(1.0 - np.asarray(p.sum(axis=1)).ravel(), 0.0)
    trans = sp.vstack([sp.hstack([p, sp.csr_matrix(rest[:, None])]),
                       sp.csr_matrix(([1.0], ([0], [n])), shape=(1, n + 1))]).tocsr()
    trans.eliminate_zeros()
    groups = np.append(mdp.row_groups, mdp.row_groups[-1] + 1)
    m2 = FiniteMDP(trans, groups, rewards={"r": np.append(reward, 0.0)})
    return m2, g


@pytest.mark.parametrize("seed", range(4))
def test_per_choice_discount_matches_vi_lp_and_storm(seed):
    mdp, disc, reward = _random_discounted(seed)
    ours = optimal_policy(mdp, reward, disc)
    m2, g = _with_death(mdp, disc, reward)
    for method in ("vi", "lp"):
        other = solve_discounted(m2, "r", g, method=method, tol=1e-10)
        np.testing.assert_allclose(ours.values, other.values[:-1], atol=1e-6)
    stormpy = pytest.importorskip("stormpy")  # noqa: F841
    from ltlcert.mdp.storm import storm_check

    storm = storm_check(m2, f'R{{"r"}}max=? [ Cdiscount={g} ]', precision=1e-12)
    np.testing.assert_allclose(ours.values, storm[:-1], atol=1e-6)


def test_per_choice_discount_is_checked():
    mdp, disc, reward = _random_discounted(0)
    with pytest.raises(ModelError, match="per-choice discount"):
        optimal_policy(mdp, reward, np.append(disc, 0.5))
    with pytest.raises(ModelError, match="per-choice discount"):
        optimal_policy(mdp, reward, np.where(np.arange(disc.size) == 0, 1.0, disc))


# -- shaping invariance (Ng, Harada, Russell 1999) ----------------------------------------------
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), scale=st.floats(0.0, 50.0))
def test_shaping_changes_no_optimal_choice(seed, scale):
    """With F = Γ P Φ − Φ: Q' = Q − Φ(x) for every choice, so the optimal values differ by Φ
    and the same choices are optimal (compared by their Q gaps, not by tie-breaking)."""
    mdp, disc, reward = _random_discounted(seed, n=8)
    rng = np.random.default_rng(seed + 1)
    phi = scale * rng.normal(size=mdp.n_states)
    shaped = reward + disc * (mdp.transitions @ phi) - phi[mdp.choice_state]
    a = optimal_policy(mdp, reward, disc)
    b = optimal_policy(mdp, shaped, disc, tie_tol=1e-9 * (1 + scale))
    np.testing.assert_allclose(b.values, a.values - phi, atol=1e-7 * (1 + scale))
    np.testing.assert_allclose(b.q, a.q - phi[mdp.choice_state], atol=1e-7 * (1 + scale))
    clear = a.gap > 1e-6
    assert (a.policy[clear] == b.policy[clear]).all()


@pytest.mark.parametrize("name", ["lure", "detour", "gamble"])
def test_r_g_only_scales_the_potential_reward(name):
    """R_acc and Φ are both proportional to r_g, so a larger r_g multiplies every reward and
    value by the same factor and changes no optimal choice: the r_g × 4 trainings of the
    README ("Reward scale") train the same objective at another scale."""
    inst, _ = EXAMPLES[name]()
    args = (inst.prod, inst.marks, inst.distance, inst.annotated.sweep)
    one, four = (potential_reward(*args, r_g=r, gamma=0.99) for r in (10.0, 40.0))
    np.testing.assert_allclose(four.reward, 4.0 * one.reward, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(four.discount, one.discount)
    a = optimal_policy(inst.prod, one.reward, one.discount, tie_tol=one.tie_tol)
    b = optimal_policy(inst.prod, four.reward, four.discount, tie_tol=four.tie_tol)
    np.testing.assert_allclose(b.values, 4.0 * a.values, atol=1e-8)
    clear = a.gap > 1e-6
    assert (a.policy[clear] == b.policy[clear]).all()


def test_shaping_does_not_change_the_audit():
    inst, _ = EXAMPLES["lure"]()
    runs = [audit_instance(inst, GAMMAS, [10.0], reward_kind="potential", shaping=k)
            for k in (0.0, 0.5, 5.0)]
    fails = [[r["fail_all"] for r in res["sweep"]] for res in runs]
    assert fails[0] == fails[1] == fails[2]


# -- the hand-made instances: zero failures above the bound; R_p fails ---------------------------
@pytest.mark.parametrize("name", ["lure", "detour", "gamble"])
def test_no_failure_above_the_bound(name):
    inst, _ = EXAMPLES[name]()
    pot = audit_instance(inst, GAMMAS, [10.0, 100.0], reward_kind="potential")
    bound = pot["theorem_C"]["gamma_star"]
    assert bound is not None and bound < 1
    above = [r for r in pot["sweep"] if r["gamma"] > bound]
    assert above and all(r["fail_all"] == 0 and r["not_max_all"] == 0 for r in above)
    # here the optimum never fails at all, while R_p does on every instance at some γ
    assert all(r["fail_all"] == 0 for r in pot["sweep"])
    paper = audit_instance(inst, GAMMAS, [10.0, 100.0])
    assert any(r["fail_all"] > 0 for r in paper["sweep"])


def test_bounds_of_the_hand_made_instances():
    """Lure and gamble have no choice that loses satisfaction probability (δ_min = ∞): every
    γ works. Detour's dead end loses δ = 1 and σ needs D = 7 steps to its accepting sink
    (T = 0), so Δ(s) = D s / (1 − s) and γ̂ = 1 − s*², s* = 1/(D + 1)."""
    b = {n: potential_bound(EXAMPLES[n]()[0].prod,
                            _progress(EXAMPLES[n]()[0])) for n in ("lure", "detour", "gamble")}
    assert b["lure"].gamma_star == 0.0 and b["gamble"].gamma_star == 0.0
    d = b["detour"]
    assert d.delta_min == pytest.approx(1.0) and d.beta == 0 and d.T == 0.0
    # Δ(s) = (D s)/(1 − s) (ε_σ ≈ 0, T = 0, β = 0): Δ < 1 ⇔ s < 1/(D + 1)
    s = 1.0 / (d.D + 1.0)
    assert d.gamma_star == pytest.approx(1 - s * s, abs=1e-9)
    assert d.delta(d.gamma_star + 1e-6) < 1.0 < d.delta(d.gamma_star - 1e-3)


def _progress(inst):
    return shaped_reward(inst.prod, inst.marks, inst.distance, r_g=1.0, r_n=inst.r_n).progress


# -- N̄ ------------------------------------------------------------------------------------------
def test_max_expected_count_closed_form():
    """s0: 'loop' (counted) returns w.p. p, else to the sink s1; 'quit' goes to s1 at once.
    The best expected count is 1/(1 − p) (keep looping); a state in an EC is refused."""
    p = 0.8
    trans = sp.csr_matrix(np.array([[p, 1 - p], [0, 1.0], [0, 1.0]]))
    mdp = FiniteMDP(trans, np.array([0, 2, 3]))
    v = max_expected_count(mdp, np.array([True, False, False]))
    assert v == pytest.approx([1 / (1 - p), 0.0])
    with pytest.raises(ModelError, match="end component"):
        max_expected_count(mdp, np.array([False, False, True]))


@pytest.mark.parametrize("seed", range(6))
def test_max_expected_count_matches_value_iteration(seed):
    mdp = random_mdp(10, choices=(1, 3), successors=2, absorbing=0.3, seed=seed)
    from ltlcert.mdp.qualitative import maximal_end_components

    counted = ~maximal_end_components(mdp).choices
    v = max_expected_count(mdp, counted)
    x = np.zeros(mdp.n_states)     # positive model: VI from 0 increases to the optimum
    for _ in range(20_000):
        q = counted + mdp.transitions @ x
        x = np.maximum.reduceat(q, mdp.row_groups[:-1])
    np.testing.assert_allclose(v, x, rtol=1e-6, atol=1e-9)


# -- Theorem C: a case that fails below its bound and not above it -----------------------------
CASE = {"formula": "FG a | GF b", "r_n": -0.1, "r_d": 0.0,
        "succ": [[{"1": 0.33493207703870864, "0": 0.6650679229612912}],
                 [{"1": 1.0}, {"3": 1.0}, {"4": 0.24558596293702473, "1": 0.7544140370629753}],
                 [{"4": 1.0}, {"0": 1.0}],
                 [{"3": 0.12602811213936718, "2": 0.8739718878606327}, {"3": 1.0}],
                 [{"3": 0.8816975300810596, "1": 0.11830246991894044},
                  {"2": 0.9558315607696127, "3": 0.044168439230387276},
                  {"4": 0.8475058479623327, "0": 0.15249415203766734}],
                 [{"3": 0.04821771522463944, "1": 0.9517822847753604}, {"4": 1.0},
                  {"0": 0.5154069701492916, "2": 0.48459302985070835}]],
        "labels": {"a": [1, 2, 4], "b": [2, 3, 5]},
        "positions": [[0.1, 0.2], [0.5, 0.9], [0.3, 0.3], [0.8, 0.1], [0.6, 0.6], [0.2, 0.8]]}


def test_the_potential_optimum_can_fail_below_the_bound():
    """Found by the search: a progress choice repeated with probability 0.85 that leaks into
    failure (β = 1, N̄ > 0) beats the honest route up to γ = 0.99999; the optimum is maximal
    from 1 − 1e-6 on, and Theorem C's bound lies above both."""
    inst = _instance(CASE)
    prod = inst.prod
    b = potential_bound(prod, _progress(inst))
    assert b.beta == 1 and b.n_bar > 1 and b.gamma_star is not None
    u = _pmax_values(prod)
    short = {}
    for g in (0.99, 0.999, 0.99999, 1 - 1e-6, 1 - 1e-7):
        pr = potential_reward(prod, inst.marks, inst.distance, inst.annotated.sweep, r_g=1.0,
                              gamma=g)
        pol = optimal_policy(prod, pr.reward, pr.discount, tie_tol=pr.tie_tol).policy
        short[g] = int((u - satisfaction(prod, pol, pr.progress) > 1e-6).sum())
    assert short[0.99] > 0 and short[0.99999] > 0
    assert short[1 - 1e-6] == short[1 - 1e-7] == 0
    assert b.gamma_star > 0.99999


def test_theorem_c_on_random_cases():
    """Every case alone: P_π* = Pmax at a γ above its own bound (potential_failures raises
    otherwise); most cases have an available bound."""
    rng = np.random.default_rng(7)
    from ltlcert.certify.search import random_case

    checked = 0
    for _ in range(60):
        r = potential_failures(random_case(rng), (0.999,))
        checked += r["above_bound"] > 0
    assert checked >= 20


def test_random_search_finds_no_counterexample():
    """10,000 random cases of the paper search's distribution (counts in proofs/findings.md
    F7): none fails above its bound (potential_failures raises), few fail at γ ∈ {0.99, 0.999}
    (the same counts as ``python -m ltlcert.certify.search --reward-kind potential``)."""
    st_ = search_potential(10_000, seed=0)
    assert st_["tries"] == 10_000 and st_["satisfiable"] > 5_000
    # a failing case (P_π* = 0 < Pmax) is not maximal; every such case was re-audited alone
    assert st_["failing"] <= st_["not_maximal"] == st_["below_bound"] + st_["unchecked"]
    assert st_["failing"] < 0.01 * st_["satisfiable"]
    print(json.dumps(st_))


def test_audit_rejects_an_unknown_kind():
    inst, _ = EXAMPLES["lure"]()
    with pytest.raises(ModelError, match="reward_kind"):
        audit_instance(inst, [0.9], [1.0], reward_kind="shaped")


def test_audit_command_reward_kind(tmp_path, capsys):
    from ltlcert.cli import main

    assert main(["audit", "--example", "lure", "--reward-kind", "potential", "--gammas",
                 "0.5,0.99", "--rg", "10", "--out-dir", str(tmp_path), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["reward_kind"] == "potential" and res["theorem_C"]["gamma_star"] == 0.0
    assert [r["fail_all"] for r in res["sweep"]] == [0, 0]
    assert (tmp_path / "audit_lure_potential.json").exists()
    assert main(["audit", "experiments/example1.toml", "--grid", "4x4x2", "--samples", "1",
                 "--gammas", "0.9", "--rg", "10", "--reward-kind", "potential",
                 "--out-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "reward: potential" in out and out.splitlines()[-3].split()[-2:] == ["not",
                                                                                 "maximal"]
    assert out.splitlines()[-1].split() == ["10", "0.9", "0", "0", "0", "0"]   # nowhere
    data = json.loads((tmp_path / "audit_example1_potential.json").read_text())
    assert data["experiment"]["reward"].get("kind") is None   # the config's own kind: paper
    with pytest.raises(SystemExit):          # argparse names the choices
        main(["audit", "--example", "lure", "--reward-kind", "shaped"])
    assert "invalid choice: 'shaped'" in capsys.readouterr().err
