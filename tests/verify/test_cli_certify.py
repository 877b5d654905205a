"""``ltlcert certify`` on a tiny trained run: JSON and heat map written, errors named."""

import json

import pytest

from ltlcert.cli import main


def test_certify_writes_json_and_heat_map(tiny_run, tmp_path, capsys):
    capsys.readouterr()
    code = main(["certify", str(tiny_run), "--engine", "abstraction", "--grid", "8x8x6",
                 "--hold", "5", "--budget", "0", "--horizon", "30", "--n-tight", "20",
                 "--json", "--out-dir", str(tmp_path)])
    assert code == 0
    res = json.loads(capsys.readouterr().out)
    assert set(res["starts"]) == {"eval6", "eval20"}
    row = res["starts"]["eval20"]
    assert len(row["certified_indices"]) == row["certified"]
    assert len(row["failing_indices"]) == row["n"] - row["success"]
    assert res["settings"]["grid"] == [8, 8, 6] and res["settings"]["hold"] == 5
    assert len(res["coverage"]["per_heading"]) == 6
    assert res["metadata"]["versions"]["torch"]
    assert (tmp_path / "certify.json").exists() and (tmp_path / "certify.png").exists()


def test_certify_zonotopes_is_the_default_for_co_safety(tiny_run, tmp_path, capsys):
    capsys.readouterr()
    code = main(["certify", str(tiny_run), "--grid", "8x8x6", "--budget", "5",
                 "--horizon", "30", "--n-tight", "20", "--json", "--out-dir", str(tmp_path)])
    assert code == 0
    res = json.loads(capsys.readouterr().out)
    assert res["engine"] == "zonotopes" and res["settings"]["sets"] == "zonotopes"
    assert res["arithmetic"] == "float32" and res["settings"]["start_width"] == [1e-5] * 3
    assert res["settings"]["order"] == 20 and res["settings"]["max_boxes"] == 32
    for row in res["starts"].values():      # the tiny policy fails: nothing is certified
        assert row["certified"] <= row["success"]
    assert set(res["starts"]) == {"eval6", "eval20"}
    assert (tmp_path / "certify.json").exists() and (tmp_path / "certify.png").exists()


@pytest.mark.parametrize("arithmetic", ["float32", "float64"])
def test_certify_box_tubes_and_arithmetic(tiny_run, tmp_path, capsys, arithmetic):
    capsys.readouterr()
    code = main(["certify", str(tiny_run), "--engine", "tubes", "--arithmetic", arithmetic,
                 "--grid", "8x8x6", "--budget", "5", "--horizon", "30", "--n-tight", "20",
                 "--json", "--out-dir", str(tmp_path)])
    assert code == 0
    res = json.loads(capsys.readouterr().out)
    assert res["engine"] == "tubes" and res["settings"]["sets"] == "boxes"
    assert res["arithmetic"] == arithmetic and res["settings"]["start_width"] == [0.04] * 3
    assert {"owners_tried", "owners_not_tried", "tubes_followed", "max_width"} <= set(
        res["settings"])
    for row in res["starts"].values():
        assert row["certified"] <= row["success"]


def test_bad_order_is_named(tiny_run, tmp_path, capsys):
    assert main(["certify", str(tiny_run), "--order", "0", "--out-dir", str(tmp_path)]) == 2
    assert "--order" in capsys.readouterr().err


def test_bad_tube_width_is_named(tiny_run, tmp_path, capsys):
    assert main(["certify", str(tiny_run), "--max-width", "0", "--out-dir",
                 str(tmp_path)]) == 2
    assert "--max-width" in capsys.readouterr().err


def test_bad_grid_is_named(tiny_run, tmp_path, capsys):
    assert main(["certify", str(tiny_run), "--grid", "8x8", "--out-dir", str(tmp_path)]) == 2
    assert "NXxNYxNT" in capsys.readouterr().err


def test_missing_run_is_named(tmp_path, capsys):
    assert main(["certify", str(tmp_path / "nope"), "--out-dir", str(tmp_path)]) == 2
    assert "nope" in capsys.readouterr().err


def test_policy_simulation_is_the_evaluation(tiny_run):
    """The check simulates exactly what ``ltlcert evaluate`` runs (no ε-edges here)."""
    import numpy as np

    from ltlcert.config import build_task, config_from_dict
    from ltlcert.envs import initial_states
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent
    from ltlcert.verify.controllers import PolicyController, simulate

    agent, meta = load_agent(tiny_run)
    task = build_task(config_from_dict(meta["experiment"]))
    states = initial_states(task.workspace, 40, 9)
    pc = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc)
    ev = evaluate(agent, task, states=states, horizon=60).success[0]
    assert np.array_equal(simulate(pc, task, states, 60), ev)


def test_certify_never_writes_into_a_policy_directory(tiny_run, tmp_path, monkeypatch, capsys):
    from ltlcert.rl.policy import export_policy
    from ltlcert.rl.train import load_agent

    policy = export_policy(*load_agent(tiny_run), tmp_path / "policy" / "example1-run")
    before = sorted(p.name for p in policy.iterdir())
    monkeypatch.chdir(tmp_path)
    assert main(["certify", str(policy), "--engine", "abstraction", "--grid", "8x8x6",
                 "--hold", "5", "--budget", "0", "--horizon", "30", "--n-tight", "20"]) == 0
    assert sorted(p.name for p in policy.iterdir()) == before
    assert (tmp_path / "runs" / "certify" / "example1-run" / "certify.json").is_file()
