"""``ltlcert crossval`` on a batched run: one row per seed, each matching that seed alone."""

import json

import numpy as np

from ltlcert.cli import main
from ltlcert.config import build_task, config_from_dict
from ltlcert.envs.workspace import initial_states
from ltlcert.rl.evaluate import evaluate
from ltlcert.rl.train import load_agent

HORIZON = 25


def test_crossval_rows_per_seed_of_a_batched_run(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "experiments/example1.toml", "--method", "uniform", "--steps", "300",
                 "--seed", "4", "--seeds", "2", "--out", str(run), "--no-progress",
                 "--set", "ddpg.hidden=[8,8]", "--set", "ddpg.learning_starts=100",
                 "--set", "ddpg.batch_size=16", "--set", "evaluation.n_initial=6"]) == 0
    capsys.readouterr()
    assert main(["crossval", str(run), "--grid", "6x6x4", "--map-size", "3",
                 "--horizon", str(HORIZON), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    rows = res["sets"]["initial_states"]
    assert rows["n"] == 6 and [m["seed"] for m in rows["members"]] == [4, 5]
    assert len(res["sets"]["map"]["members"]) == 2 and (run / "crossval.png").exists()

    agent, meta = load_agent(run)
    task = build_task(config_from_dict(meta["experiment"]))
    states = initial_states(task.workspace, 6, config_from_dict(meta["experiment"]).evaluation.seed)
    for k, row in enumerate(rows["members"]):
        alone = evaluate(agent.member(k), task, states=states, horizon=HORIZON).success[0]
        assert row["ddpg_success"] == float(alone.mean())
        for key in ("agreement_ddpg_vs_controller", "agreement_ddpg_vs_pstar"):
            assert 0.0 <= row[key] <= 1.0 and np.isclose(row[key] * 6, round(row[key] * 6))
