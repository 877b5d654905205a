"""``ltlcert crossval`` on a batched run: one row per seed, each matching that seed alone."""

import json
from pathlib import Path

import numpy as np
import pytest

from ltlcert.certify.crossval import crossval
from ltlcert.cli import main
from ltlcert.config import build_task, config_from_dict
from ltlcert.envs.workspace import initial_states
from ltlcert.rl.evaluate import evaluate
from ltlcert.rl.train import load_agent

HORIZON = 25


@pytest.fixture(scope="module")
def batched_run(tmp_path_factory):
    """Example 1, seeds 4 and 5 as one batched run, a few hundred steps of tiny networks."""
    run = tmp_path_factory.mktemp("crossval") / "run"
    assert main(["train", "experiments/example1.toml", "--method", "uniform", "--steps", "300",
                 "--seed", "4", "--seeds", "2", "--out", str(run), "--no-progress",
                 "--set", "ddpg.hidden=[8,8]", "--set", "ddpg.learning_starts=100",
                 "--set", "ddpg.batch_size=16", "--set", "evaluation.n_initial=6"]) == 0
    return run


def test_crossval_rows_per_seed_of_a_batched_run(batched_run, capsys):
    capsys.readouterr()
    assert main(["crossval", str(batched_run), "--grid", "6x6x4", "--map-size", "3",
                 "--horizon", str(HORIZON), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    rows = res["sets"]["initial_states"]
    assert rows["n"] == 6 and [m["seed"] for m in rows["members"]] == [4, 5]
    assert len(res["sets"]["map"]["members"]) == 2 and (batched_run / "crossval.png").exists()

    agent, meta = load_agent(batched_run)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    states = initial_states(task.workspace, 6, cfg.evaluation.seed)
    for k, row in enumerate(rows["members"]):
        alone = evaluate(agent.member(k), task, states=states, horizon=HORIZON).success[0]
        assert row["ddpg_success"] == float(alone.mean())
        for key in ("agreement_ddpg_vs_controller", "agreement_ddpg_vs_pstar"):
            assert 0.0 <= row[key] <= 1.0 and np.isclose(row[key] * 6, round(row[key] * 6))
        ctrl_ok = rows["abstraction_controller_success"] * 6
        # Agreement with an all-or-nothing controller is the DDPG rate or its complement.
        if ctrl_ok in (0, 6):
            want = alone.mean() if ctrl_ok == 6 else 1 - alone.mean()
            assert row["agreement_ddpg_vs_controller"] == pytest.approx(want)


@pytest.mark.parametrize("a, b", [([1, 1, 1, 2], [4, 3, 2, 1]), ([0, 0, 1, 1, 2], [5, 1, 1, 0, 3]),
                                  ([3.0, 1.0, 2.0, 5.0], [1.0, 2.0, 3.0, 4.0])])
def test_spearman_matches_scipy_with_ties(a, b):
    from scipy.stats import spearmanr

    from ltlcert.certify.crossval import _spearman

    assert _spearman(np.array(a), np.array(b)) == pytest.approx(spearmanr(a, b).statistic)
    assert _spearman(np.array([1, 1, 1]), np.array([1, 2, 3])) is None


class _Stop(Exception):
    pass


def test_a_grid_size_is_laid_over_the_runs_workspace(batched_run, tmp_path, monkeypatch):
    """``--grid NXxNYxNT`` (a size) covers the run's own workspace bounds, not [-5, 5]²."""
    run = tmp_path / "run"
    run.mkdir()
    for f in ("checkpoint.pt", "config.json"):
        (run / f).write_bytes((batched_run / f).read_bytes())
    meta = json.loads((run / "config.json").read_text())
    meta["experiment"]["workspace"]["bounds"] = [-6.0, 6.0, -5.5, 5.0]
    (run / "config.json").write_text(json.dumps(meta))
    seen = {}

    def capture(cfg, grid, **kw):
        seen["grid"] = grid
        raise _Stop

    monkeypatch.setattr("ltlcert.certify.paper.config_instance", capture)
    with pytest.raises(_Stop):
        crossval(run, grid=(6, 5, 4))
    g = seen["grid"]
    assert (g.nx, g.ny, g.nt, tuple(g.bounds)) == (6, 5, 4, (-6.0, 6.0, -5.5, 5.0))
    with pytest.raises(_Stop):
        crossval(run)
    assert (seen["grid"].nx, seen["grid"].ny, seen["grid"].nt) == (40, 40, 24)


def test_standalone_crossval_json_records_metadata_and_config(batched_run, tmp_path):
    assert main(["crossval", str(batched_run), "--grid", "4x4x2", "--map-size", "2",
                 "--horizon", "5", "--out-dir", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "crossval.json").read_text())
    assert set(data["versions"]) >= {"python", "numpy", "torch", "ltlcert"}
    assert "git_commit" in data and "platform" in data
    assert data["experiment"] == json.loads((batched_run / "config.json").read_text()
                                            )["experiment"]


def test_out_dir_that_is_a_file_is_refused_before_any_work(batched_run, tmp_path, capsys):
    (tmp_path / "f").write_text("")
    assert main(["crossval", str(batched_run), "--grid", "4x4x2",
                 "--out-dir", str(tmp_path / "f")]) == 2
    err = capsys.readouterr().err
    assert "--out-dir" in err and "is a file, not a directory" in err and "Traceback" not in err


def test_a_potential_run_is_compared_with_the_potential_objective(tmp_path, monkeypatch):
    """The critic of a potential-reward run estimates the potential reward's episodic
    objective (shaped values, Γ per choice), not R_p's: the exact values crossval ranks the
    critic against are that objective's optimal values at the start states."""
    import ltlcert.certify.crossval as cv
    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.episodes import trained_objective
    from ltlcert.certify.exact import optimal_policy
    from ltlcert.certify.paper import config_instance

    run = tmp_path / "run"
    assert main(["train", "experiments/example1.toml", "--method", "uniform", "--steps", "200",
                 "--out", str(run), "--no-progress", "--set", "reward.kind=potential",
                 "--set", "ddpg.hidden=[8]", "--set", "ddpg.learning_starts=100",
                 "--set", "ddpg.batch_size=16", "--set", "evaluation.n_initial=4"]) == 0
    seen = []
    monkeypatch.setattr(cv, "_spearman", lambda a, b: seen.append(np.array(b)) or 0.0)
    res = crossval(run, grid=(6, 6, 4), map_size=2, horizon=10, hold=2)
    assert res["reward_kind"] == "potential"
    _, meta = load_agent(run)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    inst, ab = config_instance(cfg, Grid(6, 6, 4, bounds=tuple(cfg.workspace.bounds)), hold=2,
                               task=task)
    gamma = 0.99 ** 2
    obj = trained_objective(inst, task, cfg.episode, gamma)
    values = optimal_policy(obj.mdp, obj.reward, obj.discount).values[:-1]
    states = initial_states(task.workspace, 4, cfg.evaluation.seed)
    x0 = inst.prod.index(ab.grid.cell_of(states), task.ldba.initial, None)
    np.testing.assert_allclose(seen[0], values[x0], atol=1e-6)
    rp = trained_objective(inst, build_task(config_from_dict(
        {**meta["experiment"], "reward": {k: v for k, v in meta["experiment"]["reward"].items()
                                          if k not in ("kind", "shaping")}})), cfg.episode, gamma)
    assert not np.allclose(optimal_policy(rp.mdp, rp.reward, gamma).values[:-1][x0], seen[0])


def test_time_scale_pays_the_distance_of_every_held_step(tmp_path):
    """The committed patrol policy (R_p, r_d = −10): at the crossval jobs' time scale π*
    satisfies φ from most states; with R_p's distance cost at DDPG's time scale it enters c
    from every one (findings F8), while DDPG's own success does not depend on the scale."""
    run = Path("experiments/results/patrol/paper/archive/runs/"
               "example5_patrol-uniform-s0-2-08ca5fc8")
    job = crossval(run, grid=(10, 10, 6), map_size=2, horizon=40, out_dir=tmp_path / "a")
    ddpg = crossval(run, grid=(10, 10, 6), map_size=2, horizon=40, out_dir=tmp_path / "b",
                    time_scale=True)
    assert "r_n_per_abstract_step" not in job
    assert ddpg["r_n_per_abstract_step"] == pytest.approx(-0.1 * (1 - 0.99 ** 4) / 0.01)
    a, b = job["sets"]["initial_states"], ddpg["sets"]["initial_states"]
    assert a["abstraction_p_star_mean"] > 0.5 and b["abstraction_p_star_mean"] == 0.0
    assert [m["ddpg_success"] for m in a["members"]] == [m["ddpg_success"]
                                                          for m in b["members"]]


def test_a_guided_critic_is_compared_with_its_potential_added_back(tmp_path, monkeypatch):
    """A critic trained with [guidance] shaping learns Q − Ψ; crossval adds Ψ back, so its
    ranking is that of Q (proofs/theorem.md §6)."""
    from ltlcert.rl import guidance as guidance_mod
    from ltlcert.rl.guidance import build_guidance

    monkeypatch.setenv("LTLCERT_CACHE", str(tmp_path / "cache"))
    guidance_mod._MEMORY.clear()
    run = tmp_path / "run"
    assert main(["train", "experiments/example1.toml", "--method", "uniform", "--steps", "120",
                 "--out", str(run), "--no-progress", "--set", "ddpg.hidden=[8,8]",
                 "--set", "ddpg.learning_starts=50", "--set", "evaluation.n_initial=6",
                 "--set", "guidance.shaping=2", "--set", "guidance.grid=[8,8,6]"]) == 0
    seen = {}
    real = crossval.__globals__["_spearman"]

    def spy(a, b):
        seen.setdefault("critic", []).append(np.asarray(a))
        return real(a, b)

    monkeypatch.setitem(crossval.__globals__, "_spearman", spy)
    res = crossval(run, grid=(6, 6, 4), map_size=2, horizon=10, out_dir=tmp_path / "cv")
    assert res["critic_plus_guidance"] is True
    agent, meta = load_agent(run)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    states = initial_states(task.workspace, 6, cfg.evaluation.seed)
    obs = np.concatenate([states[:, :2], np.cos(states[:, 2:]), np.sin(states[:, 2:]),
                          np.eye(task.ldba.n_states)[np.zeros(6, int)], np.ones((6, 1))],
                         1).astype(np.float32)
    import torch

    q = agent.value(torch.from_numpy(obs)[None]).numpy()[0]
    psi = 2 * build_guidance(cfg, 0.99).potential(states, np.zeros(6, int), np.ones(6, int))
    np.testing.assert_allclose(seen["critic"][0], q + psi, rtol=1e-6)
