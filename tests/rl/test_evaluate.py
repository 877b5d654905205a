"""Evaluation: Clopper–Pearson, the success criterion, closed-loop rollouts, CLI smoke test."""

import json

import numpy as np
import pytest
import torch
from scipy.optimize import brentq
from scipy.stats import binom

from ltlcert.cli import main
from ltlcert.config import build_task, load_config
from ltlcert.errors import ConfigError, TrainingError
from ltlcert.rl.ddpg import DDPG, DDPGConfig
from ltlcert.rl.evaluate import (EvalResult, clopper_pearson, evaluate, rollout,
                                 success_criterion)


@pytest.mark.parametrize("k,n", [(0, 30), (30, 30), (25, 30), (1, 7), (13, 30), (5, 10)])
def test_clopper_pearson_solves_the_binomial_tail_equations(k, n):
    lo, hi = clopper_pearson(k, n)
    # Independent witness: the defining equations P(X ≥ k | lo) = P(X ≤ k | hi) = 2.5%.
    if k > 0:
        assert lo == pytest.approx(brentq(lambda p: binom.sf(k - 1, n, p) - 0.025, 1e-12,
                                          1 - 1e-12), abs=1e-9)
    else:
        assert lo == 0.0
    if k < n:
        assert hi == pytest.approx(brentq(lambda p: binom.cdf(k, n, p) - 0.025, 1e-12,
                                          1 - 1e-12), abs=1e-9)
    else:
        assert hi == 1.0


def test_clopper_pearson_known_values():
    assert clopper_pearson(0, 30)[1] == pytest.approx(1 - 0.025 ** (1 / 30))   # closed form
    assert clopper_pearson(30, 30)[0] == pytest.approx(0.025 ** (1 / 30))
    lo, hi = clopper_pearson(5, 10)                  # textbook value: (0.1871, 0.8129)
    assert (round(lo, 4), round(hi, 4)) == (0.1871, 0.8129)
    with pytest.raises(ConfigError, match="0 ≤ k ≤ n"):
        clopper_pearson(3, 2)


def test_success_criterion_table():
    H, m = 10, 2
    hits = np.zeros((5, H, m), bool)
    trap = np.zeros((5, H), bool)
    hits[0, 7, 0] = hits[0, 9, 1] = True              # both sets in the last half: success
    hits[1, 2, 0] = hits[1, 8, 1] = True              # F_1 only in the first half: failure
    hits[2, 5:, :] = True                             # accepting sink from step 5: success
    hits[3, 5:, :] = True
    trap[3, 2] = True                                 # but a trap was entered: failure
    hits[4, 6, 0] = True                              # F_2 never: failure
    assert success_criterion(hits, trap).tolist() == [True, False, True, False, False]


@pytest.fixture(scope="module")
def example1():
    return build_task(load_config("experiments/example1.toml"))


def _still_agent(task, n_members=1):
    """A policy that outputs zero actions (v = 0: the car does not move)."""
    obs_dim = 4 + task.ldba.n_states + task.ldba.n_acc
    agent = DDPG(obs_dim, 2, DDPGConfig(hidden=(8,)), n_members=n_members)
    for w in agent.actor.tensors():
        w.zero_()
    return agent


def test_cosafety_criterion_equals_reaching_acceptance(example1):
    task = example1
    agent = _still_agent(task, 2)
    aps = task.ldba.aps
    q0 = task.ldba.initial
    q_after_a = int(task.ldba.next[q0, task.workspace.letters(np.array([[-3.0, -3.0]]), aps)[0]])
    assert q_after_a != q0
    states = np.array([[3.0, 3.0, 0.0], [-3.0, -3.0, 0.0], [0.0, 0.0, 0.0]])  # in b, a, none
    r = rollout(agent, task, states, 20, q0=q_after_a)
    ok = success_criterion(r["hits"], r["trap"])
    assert ok.tolist() == [[True, False, False]] * 2       # only "b after a" satisfies
    assert (r["accepting"].any(axis=2) == ok).all()
    assert np.allclose(r["states"][:, :, -1], r["states"][:, :, 0])   # it did not move
    res = evaluate(agent, task, n_initial=6, horizon=20)
    assert res.success.shape == (2, 6) and not res.success.any()
    s = res.summary()
    assert s["pooled"]["n"] == 12 and s["members"][0]["ci_high"] == pytest.approx(
        clopper_pearson(0, 6)[1])


def test_success_equals_reaching_acceptance_on_a_policy_that_succeeds_late(example1):
    # Full speed, straight ahead: from (-4.5, -4.5) heading π/4 the car crosses a at step
    # ~14 and enters b at step ~93, in the last half of the 150-step horizon; the other two
    # starts never reach b. So success (acceptance in the last half) and reached_accepting
    # (anywhere) agree on a mixed result, and the accepting step is past H/2.
    agent = _still_agent(example1, 2)
    agent.act = lambda obs: torch.tensor([1.0, 0.0]).expand(*obs.shape[:-1], 2)
    states = np.array([[-4.5, -4.5, np.pi / 4], [-4.5, -4.5, -3 * np.pi / 4],
                       [0.0, -2.5, np.pi / 2]])
    res = evaluate(agent, example1, states=states, horizon=150)
    assert res.success.tolist() == [[True, False, False]] * 2
    assert (res.success == res.reached_accepting).all()
    assert 75 < res.first_accept[0, 0] < 100 and (res.first_accept[:, 1:] == -1).all()


def test_traces_end_after_satisfaction_only_where_first_acceptance_satisfies(example1):
    # Co-safety (example 1): the path stops one step after its first accepting edge. A
    # recurrence task (the patrol, GF a ∧ GF b ∧ G ¬c) must keep accepting, so its path is
    # the whole horizon — cutting it at the first accepting edge drew nothing of the patrol.
    patrol = build_task(load_config("experiments/example5_patrol.toml"))
    assert example1.ldba.first_acceptance_satisfies
    assert not patrol.ldba.first_acceptance_satisfies
    states = np.array([[-4.5, -4.5, np.pi / 4], [-4.5, -4.5, -3 * np.pi / 4]])
    for task in (example1, patrol):
        agent = _still_agent(task)
        agent.act = lambda obs: torch.tensor([1.0, 0.0]).expand(*obs.shape[:-1], 2)
        res = evaluate(agent, task, states=states, horizon=150)
        for i, tr in enumerate(res.traces()[0]):
            k = int(res.first_accept[0, i])
            full = not task.ldba.first_acceptance_satisfies or k < 0
            assert len(tr["xy"]) == (151 if full else k + 2)
            assert tr["first_accept"] == k
        assert EvalResult.stack([res, res]).satisfied_at_first_acceptance is (task is example1)
    assert res.first_accept[0, 0] >= 0          # the patrol trace did accept: it is not cut


def test_rollout_rejects_nan_policies(example1):
    agent = _still_agent(example1)
    for w in agent.actor.tensors():
        w.fill_(float("nan"))
    with pytest.raises(TrainingError, match="non-finite actions"):
        rollout(agent, example1, np.zeros((1, 3)), 5)


def test_cli_smoke_train_evaluate_plot(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "experiments/example1.toml", "--steps", "2000", "--seed", "1",
                 "--out", str(run), "--set", "ddpg.hidden=[64, 64]",
                 "--set", "ddpg.learning_starts=500", "--no-progress"]) == 0
    rows = (run / "curves.csv").read_text().splitlines()
    assert rows[0] == "step,member,seed,episode,return,length,normalized_reward,success,q_init"
    lengths = [int(r.split(",")[5]) for r in rows[1:]]
    # Episodes end at 200 steps or on a completed acceptance round (episode.end_on_acceptance).
    assert len(rows) >= 1 + 2000 // 200 and max(lengths) <= 200 and sum(lengths) <= 2000
    capsys.readouterr()
    assert main(["evaluate", str(run), "--initial-states", "5", "--horizon", "50",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_initial"] == 5 and out["horizon"] == 50 and out["method"] == "uniform"
    assert 0 <= out["pooled"]["ci_low"] <= out["pooled"]["rate"] <= out["pooled"]["ci_high"]
    assert json.loads((run / "evaluation.json").read_text())["pooled"] == out["pooled"]
    assert main(["plot", str(run)]) == 0
    assert (run / "trajectories.png").stat().st_size > 1000
    assert (run / "curves.png").read_bytes()[:4] == b"\x89PNG"
    assert (run / "diagnostics.png").stat().st_size > 1000     # losses, Q, gradients, noise
    diag = (run / "diagnostics.csv").read_text().splitlines()
    # Every 1000 steps from the first update (learning_starts = 500): steps 1000 and 2000.
    assert [r.split(",")[0] for r in diag[1:]] == ["1000", "2000"]


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[task]\nformula = "F c"\n[workspace.regions]\na = [0, 1, 0, 1]\n')
    assert main(["train", str(bad), "--steps", "10", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ltlcert train: error:") and "c" in err
    assert not (tmp_path / "r").exists()                      # failed before training
    assert main(["evaluate", str(tmp_path)]) == 2
    assert "not a training run directory" in capsys.readouterr().err
