"""The committed certificates cover the committed policies and agree with their records.

* every member of every policy in the reproduction's archive has a zonotope certificate in
  both arithmetics under ``experiments/results/certify/`` (issue 13: "``ltlcert certify``
  runs on every committed policy");
* the float32 certificate's own simulation (``ltlcert.verify``) finds exactly the successes of
  the committed evaluation record (``ltlcert.rl.evaluate``, another code path), start by
  start, and every start it certifies is one of them;
* ``table.md`` and ``table.json`` are what ``experiments/scripts/certify_committed.py``
  writes from the committed ``certify.json`` files (the README's table is a copy of it).
"""

from __future__ import annotations

import functools
import importlib.util
import json
from pathlib import Path

import pytest

RESULTS = Path(__file__).resolve().parents[2] / "experiments" / "results"
ARCHIVE, CERTIFY = RESULTS / "archive", RESULTS / "certify"
SETS = {"eval30": "eval", "eval1000": "tight"}     # certify.json's names → the record's


def _script():
    path = RESULTS.parents[0] / "scripts" / "certify_committed.py"
    spec = importlib.util.spec_from_file_location("certify_committed", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@functools.cache
def _records() -> dict[tuple[str, int], dict]:
    """(run, member) → the committed evaluation record of that seed."""
    out = {}
    for path in (ARCHIVE / "jobs" / "evaluate").glob("*/*/*/result.json"):
        rec = json.loads(path.read_text())
        out[rec["run"], rec["member"]] = rec
    return out


def _members() -> list[tuple[str, int]]:
    runs = sorted(p for p in (ARCHIVE / "runs").iterdir() if p.is_dir())
    return [(run.name, k) for run in runs
            for k in range(json.loads((run / "config.json").read_text()).get("n_seeds", 1))]


@pytest.mark.parametrize("run, member", _members())
def test_every_committed_policy_is_certified_and_matches_its_record(run, member):
    records = _records()
    assert (run, member) in records, f"{run} member {member} has no committed evaluation"
    rec = records[run, member]
    for arithmetic in ("float32", "float64"):
        path = CERTIFY / run / f"member{member}" / f"zonotopes-{arithmetic}" / "certify.json"
        assert path.exists(), f"no committed certificate {path.relative_to(RESULTS)}"
        cert = json.loads(path.read_text())
        assert cert["arithmetic"] == arithmetic and cert["member"] == member
        assert Path(cert["run"]).name == run
        if arithmetic != "float32":
            continue        # the records are the env's float32 evaluation
        for name, key in SETS.items():
            success = rec[key]["success"]
            starts = cert["starts"][name]
            assert starts["n"] == len(success)
            assert starts["success"] == sum(success), (run, member, name)
            assert all(success[i] for i in starts["certified_indices"]), (run, member, name)
            failing = [i for i, ok in enumerate(success) if not ok]
            assert sorted(starts["failing_indices"]) == failing, (run, member, name)


def test_certify_table_is_regenerated_from_the_committed_certificates(tmp_path):
    script = _script()
    script.write_table(script.collect(ARCHIVE, CERTIFY), tmp_path)
    for name in ("table.md", "table.json"):
        assert (tmp_path / name).read_bytes() == (CERTIFY / name).read_bytes(), name


def _float64_success(run: str, member: int, n: int, state_seed_offset: int) -> list[int]:
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.envs import initial_states
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent

    agent, meta = load_agent(ARCHIVE / "runs" / run)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    states = initial_states(task.workspace, n, cfg.evaluation.seed + state_seed_offset)
    res = evaluate(agent.member(member), task, states=states, horizon=cfg.evaluation.horizon,
                   arithmetic="float64")
    return res.success[0].astype(int).tolist()


@pytest.mark.parametrize("run, member", _members())
def test_float64_evaluation_is_the_certified_controller(run, member):
    """``ltlcert evaluate --arithmetic float64`` (``ltlcert.rl.evaluate``) simulates the
    controller that the float64 certificate is about: on the 30 states its failures are the
    certificate's own simulation's (``ltlcert.verify.controllers.simulate``), start by start."""
    cert = json.loads((CERTIFY / run / f"member{member}" / "zonotopes-float64" /
                       "certify.json").read_text())
    success = _float64_success(run, member, 30, 0)
    assert [i for i, ok in enumerate(success) if not ok] == sorted(
        cert["starts"]["eval30"]["failing_indices"])


def test_float64_evaluation_on_the_large_set_of_example1():
    """The same on the 1,000 states, for example 1's seed 0 (938 successes in float64, 940 in
    float32: the arithmetics really differ there)."""
    run = "example1-uniform-s0-e084aa10"
    cert = json.loads((CERTIFY / run / "member0" / "zonotopes-float64" / "certify.json"
                       ).read_text())
    success = _float64_success(run, 0, 1000, 1)
    assert sum(success) == cert["starts"]["eval1000"]["success"] == 938
    assert [i for i, ok in enumerate(success) if not ok] == sorted(
        cert["starts"]["eval1000"]["failing_indices"])


def test_cli_evaluate_takes_the_arithmetic(capsys):
    from ltlcert.cli import main

    run = ARCHIVE / "runs" / "example1-uniform-s0-e084aa10"
    assert main(["evaluate", str(run), "--arithmetic", "float64", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["arithmetic"] == "float64" and out["members"][0]["successes"] == 28
    with pytest.raises(SystemExit) as bad:
        main(["evaluate", str(run), "--arithmetic", "float16"])
    assert bad.value.code == 2
