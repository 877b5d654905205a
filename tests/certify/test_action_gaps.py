"""Action spreads (ltlcert.certify.action_gaps): a closed form on a line world, Ng et al.'s
invariance under potential shaping, and a per-state reference of the vectorised spread."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlcert.certify.action_gaps import action_spreads, choice_spread
from ltlcert.certify.audit import instance_from_mdp
from ltlcert.certify.episodes import episodic_objective, round_choices
from ltlcert.certify.examples import _f_a_fb, chain_mdp
from ltlcert.certify.exact import optimal_policy
from ltlcert.certify.reward import potential_reward

N, A, B, R_G = 12, 2, 9, 10.0        # a line of N cells, a at cell A, b at cell B


def _line():
    """Cells 0..N−1, actions left / right (clamped at the ends), F(a ∧ F b)."""
    succ = [[{max(i - 1, 0): 1.0}, {min(i + 1, N - 1): 1.0}] for i in range(N)]
    mdp = chain_mdp(succ, {"a": [A], "b": [B]})
    pos = np.stack([np.arange(N, dtype=float), np.zeros(N)], axis=1)
    return instance_from_mdp("line", mdp, _f_a_fb(), pos, r_n=0.0)


def _objective(inst, gamma, shaping):
    prod = inst.prod
    pr = potential_reward(prod, inst.marks, inst.distance, inst.annotated.sweep, r_g=R_G,
                          gamma=gamma, shaping=shaping, ends=round_choices(prod))
    obj = episodic_objective(prod, inst.annotated, pr.reward, end_on_acceptance=True,
                             on_regress="ignore", r_d=0.0, discount=pr.discount)
    return pr, obj, optimal_policy(obj.mdp, obj.reward, obj.discount, tie_tol=1e-12)


def _steps_to_round(prod) -> np.ndarray:
    """Breadth-first: abstract steps before a round-completing choice is available."""
    k = np.full(prod.n_states, np.inf)
    rounds = round_choices(prod)
    k[np.unique(prod.choice_state[rounds])] = 0
    succ = prod.transitions.tocsr()
    for _ in range(prod.n_states):
        nxt = np.minimum.reduceat(np.asarray([k[succ[c].indices].min()
                                              for c in range(prod.n_choices)]),
                                  prod.row_groups[:-1]) + 1
        new = np.minimum(k, nxt)
        if (new == k).all():
            break
        k = new
    return k


@pytest.mark.parametrize("gamma", [0.8, 0.95])
def test_unshaped_spreads_on_a_line_have_the_closed_form(gamma):
    # With κ = 0 only the completing step pays (r_g): V = r_g γ^k, k steps before it, and a
    # move's Q is γ V(next). Spread = r_g γ (γ^{k_min} − γ^{k_max}) over the two moves.
    inst = _line()
    prod = inst.prod
    _, obj, opt = _objective(inst, gamma, 0.0)
    k = _steps_to_round(prod)
    reach = np.isfinite(k)
    np.testing.assert_allclose(opt.values[:-1][reach], R_G * gamma ** k[reach], rtol=1e-9)
    succ = prod.transitions.tocsr()
    ks = np.array([k[succ[c].indices[0]] for c in range(prod.n_choices)])
    want = np.where(round_choices(prod), R_G, R_G * gamma * gamma ** ks)
    spread = choice_spread(prod.row_groups, want)
    rows = action_spreads(prod, opt, reach & (prod.state_q == 0), levels=np.array([2, 1, 0]))
    got = choice_spread(prod.row_groups, opt.q[:-1])
    np.testing.assert_allclose(got[reach], spread[reach], atol=1e-9)
    (row,) = rows["per_q"]
    assert row["q"] == 0 and row["level"] == 2 and row["states"] == N
    assert row["median"] == pytest.approx(np.median(spread[reach & (prod.state_q == 0)]))
    # the first stage's spreads are those of the second, one stage of travel further away
    assert row["median"] < np.median(got[reach & (prod.state_q == 1)])


@settings(max_examples=20, deadline=None)
@given(st.floats(0.5, 0.99), st.floats(0.0, 3.0))
def test_shaping_leaves_every_spread_unchanged(gamma, shaping):
    """Ng et al. 1999: Q*_shaped = Q* − Φ(x), so the spreads equal the unshaped ones."""
    inst = _line()
    pr, _, shaped = _objective(inst, gamma, shaping)
    _, _, bare = _objective(inst, gamma, 0.0)
    n = inst.prod.n_states
    np.testing.assert_allclose(shaped.values[:n], bare.values[:n] - pr.phi, atol=1e-8)
    np.testing.assert_allclose(choice_spread(inst.prod.row_groups, shaped.q[:-1]),
                               choice_spread(inst.prod.row_groups, bare.q[:-1]), atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(1, 4), min_size=1, max_size=12), st.data())
def test_choice_spread_matches_a_per_state_loop(sizes, data):
    groups = np.concatenate([[0], np.cumsum(sizes)])
    q = np.array(data.draw(st.lists(st.floats(-1e6, 1e6), min_size=int(groups[-1]),
                                    max_size=int(groups[-1]))))
    want = [q[a:b].max() - q[a:b].min() for a, b in zip(groups[:-1], groups[1:])]
    np.testing.assert_array_equal(choice_spread(groups, q), want)
