"""``--json`` on every command that reports, on tiny inputs: stdout is one JSON object of the
command's kind, valid against its JSON Schema (docs/schemas/), and nothing else; progress
and status lines go to stderr (issue 28 item 8). translate, audit, abstract and mdp are in
tests/test_schemas.py."""

import contextlib
import io
import json

import pytest

from ltlcert.cli import main

TINY = ["--configs", "example1", "--seeds", "1", "--steps", "200", "--n-eval", "3",
        "--n-large", "4", "--horizon", "20", "--grid", "4x4x4", "--set", "hidden=[8,8]",
        "--set", "learning_starts=100", "--set", "batch_size=16", "--no-audit",
        "--no-crossval", "--jobs", "1"]


def _json(capsys, argv, kind, schema_check, code=0):
    assert main(argv) == code
    cap = capsys.readouterr()
    data = json.loads(cap.out)                 # the whole of stdout is one JSON object
    assert schema_check(data) == kind
    return data, cap.err


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    """A tiny reproduction (example 1, one seed per method): its directory, the JSON it
    printed and its stderr (capsys is per test: the streams are redirected here)."""
    root = tmp_path_factory.mktemp("json")
    argv = ["reproduce", *TINY, "--out", str(root / "out"), "--work", str(root / "work"),
            "--json"]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        assert main(argv) == 0
    return root, json.loads(out.getvalue()), err.getvalue()


def test_reproduce(reproduction, schema_check, tmp_path, capsys):
    root, data, err = reproduction
    assert schema_check(data) == "reproduce_result"
    assert not data["dry_run"] and data["exit_status"] == 0 and not data["partial"]
    assert {j["state"] for j in data["jobs"]} == {"ran"}
    assert data["summary"]["example1"]["uniform"]["seeds"] == 1
    assert any(p.endswith("summary.json") for p in data["written"])
    assert "done   train/example1/fixed/s0" in err        # progress: stderr only
    dry, _ = _json(capsys, ["reproduce", *TINY, "--work", str(root / "work"), "--out",
                            str(root / "out"), "--dry-run", "--json"],
                   "reproduce_result", schema_check)
    assert dry["dry_run"] and {j["state"] for j in dry["jobs"]} == {"done"}
    partial, err = _json(capsys, ["reproduce", *TINY, "--seeds", "2", "--report-only",
                                  "--no-figures", "--work", str(root / "work"), "--out",
                                  str(tmp_path / "rep"), "--json"],
                         "reproduce_result", schema_check, code=1)
    assert partial["partial"] and partial["exit_status"] == 1
    assert {j["id"] for j in partial["jobs"] if j["state"] == "blocked"} >= {
        "train/example1/fixed/s1"}
    assert "error: the report is partial" in err


def _run_dir(reproduction, method="uniform"):
    root, _, _ = reproduction
    return str(next((root / "work" / "runs").glob(f"example1-{method}-*")))


def test_demo(reproduction, schema_check, tmp_path, capsys):
    root, _, _ = reproduction
    data, err = _json(capsys, ["demo", "--archive", str(root / "out" / "archive"), "--out",
                               str(tmp_path), "--jobs", "1", "--json"], "demo", schema_check)
    assert {(s["method"], s["seed"]) for s in data["seeds"]} == {("fixed", 0), ("uniform", 0)}
    assert [r["seeds"] for r in data["table"]] == [1, 1]
    assert data["figure"].endswith("figure1_trajectories.png")
    assert "simulating the 2 committed seed(s)" in err


def test_evaluate_and_plot(reproduction, schema_check, tmp_path, capsys):
    run = _run_dir(reproduction)
    data, _ = _json(capsys, ["evaluate", run, "--initial-states", "2", "--horizon", "5",
                             "--no-write", "--json"], "evaluation", schema_check)
    assert data["pooled"]["n"] == 2
    data, _ = _json(capsys, ["plot", run, "--out", str(tmp_path), "--json"], "plot",
                    schema_check)
    assert set(data["figures"]) >= {"trajectories", "curves"} and data["runs"] == [run]


def test_train(schema_check, tmp_path, capsys):
    data, err = _json(capsys, ["train", "experiments/example1.toml", "--steps", "40",
                               "--out", str(tmp_path / "run"), "--set", "ddpg.hidden=[8,8]",
                               "--set", "ddpg.learning_starts=20", "--set",
                               "ddpg.batch_size=8", "--json"], "train_result", schema_check)
    assert data["steps"] == 40 and data["run_dir"] == str(tmp_path / "run")
    assert data["experiment"] == "example1" and data["seed_ids"] == [data["seed"]]
    assert "training example1" in err


def test_crossval_certify_and_check_certificate(reproduction, schema_check, tmp_path, capsys):
    run = _run_dir(reproduction)
    _json(capsys, ["crossval", run, "--grid", "4x4x4", "--map-size", "2", "--horizon", "5",
                   "--out-dir", str(tmp_path / "cv"), "--json"], "crossval", schema_check)
    data, err = _json(capsys, ["certify", run, "--engine", "abstraction", "--grid", "4x4x4",
                               "--hold", "5", "--budget", "0", "--horizon", "10",
                               "--n-tight", "4", "--out-dir", str(tmp_path / "a"), "--json"],
                      "certificate", schema_check)
    assert "simulating" in err and "searching with the abstraction engine" in err
    _json(capsys, ["certify", run, "--engine", "regions", "--grid", "4x4x2", "--horizon", "5",
                   "--n-tight", "4", "--budget", "4", "--samples", "20", "--out-dir",
                   str(tmp_path / "r"), "--json"], "certificate", schema_check)
    assert main(["check-certificate", str(tmp_path / "r" / "certify.json"), "--samples", "20",
                 "--json"]) in (0, 1)     # 1: a tiny policy may have no certified set
    assert schema_check(json.loads(capsys.readouterr().out)) == "certificate_check"


def test_compare(reproduction, schema_check, capsys):
    out = str(reproduction[0] / "out")
    data, _ = _json(capsys, ["compare", out, out, "--json"], "comparison", schema_check)
    assert {r["difference"] for r in data["rows"]} == {0.0}
