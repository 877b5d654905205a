"""The trained (episodic) objective on the finite product: the same events as ProductEnv, and
the sink model's optimum equal to value iteration with the termination written as a
continuation mask (an independent formulation)."""

import numpy as np
import pytest

from ltlcert.abstraction.grid import Grid
from ltlcert.certify.episodes import (episodic_objective, regression_choices, round_choices,
                                     trained_objective)
from ltlcert.certify.exact import optimal_policy
from ltlcert.certify.paper import config_instance
from ltlcert.certify.reward import shaped_reward, state_potential
from ltlcert.config import build_task, load_config
from ltlcert.envs.product_env import ProductEnv
from ltlcert.errors import ModelError


@pytest.fixture(scope="module", params=["example1", "example3_case1", "gf_a_gf_b"])
def instance(request):
    # gf_a_gf_b: two acceptance sets, so a round (every set visited) differs from one
    # accepting edge and V is part of the product state.
    over = {"task.formula": "GF a & GF b"} if request.param == "gf_a_gf_b" else {}
    cfg = load_config(f"experiments/{'example1' if over else request.param}.toml", over)
    task = build_task(cfg)
    grid = Grid(8, 8, 4, bounds=tuple(cfg.workspace.bounds))
    inst, ab = config_instance(cfg, grid, hold=3, task=task)
    return request.param, cfg, task, inst, ab


def test_round_and_regression_choices_are_the_envs_events(instance):
    """Step a ProductEnv from each choice's (cell centre, q, V): its info["round"] and
    info["regress"] must be the masks (labels come from cell centres on both sides)."""
    name, cfg, task, inst, ab = instance
    prod = inst.prod
    letters = ~prod.is_epsilon
    idx = np.flatnonzero(letters)
    cs = prod.choice_state[idx]
    env = ProductEnv(task, len(idx), auto_reset=False)
    env.reset(states=ab.centres[prod.state_s[cs]], q=prod.state_q[cs])
    env.v = (prod.state_v[cs] if prod.tracks_v else np.full(len(idx), prod.full_v)).copy()
    _, _, _, _, info = env.step(np.zeros((len(idx), 2)))
    assert (info["label"] == prod.choice_letter[idx]).all()
    np.testing.assert_array_equal(round_choices(prod)[idx], info["round"])
    np.testing.assert_array_equal(regression_choices(prod, inst.annotated)[idx],
                                  info["regress"])
    # Example 1 has no regression edge; example 3 case 1 has q2 -c-> q0 (docs/deviations.md).
    assert regression_choices(prod, inst.annotated).any() == (name == "example3_case1")
    assert round_choices(prod).any()
    if name == "gf_a_gf_b":
        assert prod.tracks_v and (round_choices(prod) != (prod.choice_acc != 0)).any()


@pytest.mark.parametrize("end, regress", [(True, "ignore"), (True, "trap"),
                                          (False, "penalize"), (False, "ignore")])
def test_sink_model_equals_a_continuation_mask(instance, end, regress):
    _, cfg, task, inst, _ = instance
    sr = shaped_reward(inst.prod, inst.marks, inst.distance, r_g=task.r_g, r_n=task.r_n,
                       r_d=task.r_d)
    obj = episodic_objective(inst.prod, inst.annotated, sr.reward, end_on_acceptance=end,
                             on_regress=regress, r_d=task.r_d)
    gamma = 0.9
    v = optimal_policy(obj.mdp, obj.reward, gamma).values
    assert abs(v[obj.sink]) < 1e-9          # the sink pays nothing (up to solve rounding)
    # Independent: v = max_c R'(c) + γ (1 − terminal(c)) Σ P v, by value iteration.
    prod = inst.prod
    r = np.where(obj.regress & (regress != "ignore"), task.r_d, sr.reward)
    cont = gamma * (1.0 - obj.terminal)
    x = np.zeros(prod.n_states)
    for _ in range(600):
        q = r + cont * (prod.transitions @ x)
        x = np.maximum.reduceat(q, prod.row_groups[:-1])
    np.testing.assert_allclose(v[:-1], x, atol=1e-6 * max(1.0, np.abs(x).max()))
    if not end and regress == "ignore":       # nothing changes: the infinite-run optimum
        np.testing.assert_allclose(v[:-1], optimal_policy(prod, sr.reward, gamma).values,
                                   atol=1e-9 * max(1.0, np.abs(x).max()))
    if end:   # ending on acceptance forgoes the sink's r_g forever: never worth more
        assert (v[:-1] <= optimal_policy(prod, sr.reward, gamma).values + 1e-9).all()


def test_bad_arguments_are_model_errors(instance):
    _, _, task, inst, _ = instance
    with pytest.raises(ModelError, match="on_regress must be one of"):
        episodic_objective(inst.prod, inst.annotated, np.zeros(inst.prod.n_choices),
                           end_on_acceptance=True, on_regress="never", r_d=-1.0)
    with pytest.raises(ModelError, match="one entry per choice"):
        episodic_objective(inst.prod, inst.annotated, np.zeros(3), end_on_acceptance=True,
                           on_regress="ignore", r_d=-1.0)


def _potential_objective(instance, shaping):
    name, cfg, task, inst, _ = instance
    over = {"task.formula": "GF a & GF b"} if name == "gf_a_gf_b" else {}
    pcfg = load_config(f"experiments/{'example1' if over else name}.toml",
                       {**over, "reward.kind": "potential", "reward.shaping": shaping,
                        "episode.on_regress": "ignore"})
    ptask = build_task(pcfg)
    return ptask, trained_objective(inst, ptask, pcfg.episode, 0.9)


def test_potential_trained_objective_ends_rounds_and_telescopes(instance):
    """The potential reward's episodic objective: a round pays r_g − Φ(x) and ends; the
    sink model with per-choice Γ equals value iteration with a continuation mask; and its
    optimal values are the unshaped ones less Φ (Ng et al. 1999: shaping that telescopes to
    Φ = 0 at every episode end), with the same action gaps."""
    _, cfg, _, inst, _ = instance
    prod = inst.prod
    ptask, obj = _potential_objective(instance, 1.0)
    _, bare = _potential_objective(instance, 0.0)
    rounds = round_choices(prod)
    assert (obj.terminal == rounds).all() and obj.discount is not None
    phi = state_potential(prod, inst.marks.trap, inst.annotated.sweep, inst.distance,
                          r_g=ptask.r_g, shaping=1.0, diameter=ptask.workspace.diameter)
    ends = rounds & ~inst.marks.trap[prod.state_q[prod.choice_state]]
    np.testing.assert_allclose(obj.reward[:-1][ends], ptask.r_g - phi[prod.choice_state][ends])
    opt = optimal_policy(obj.mdp, obj.reward, obj.discount)
    x = np.zeros(prod.n_states)
    cont = obj.discount[:-1] * (1.0 - obj.terminal)
    for _ in range(400):
        x = np.maximum.reduceat(obj.reward[:-1] + cont * (prod.transitions @ x),
                                prod.row_groups[:-1])
    np.testing.assert_allclose(opt.values[:-1], x, atol=1e-6 * ptask.r_g)
    unshaped = optimal_policy(bare.mdp, bare.reward, bare.discount)
    np.testing.assert_allclose(opt.values[:-1], unshaped.values[:-1] - phi, atol=1e-7)
    np.testing.assert_allclose(opt.q[:-1] + phi[prod.choice_state], unshaped.q[:-1],
                               atol=1e-7)
    assert (unshaped.values[:-1] >= -1e-9).all() and (unshaped.values <= ptask.r_g + 1e-9).all()
