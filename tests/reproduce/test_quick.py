"""``ltlcert reproduce --quick`` end to end on a tiny budget, through the CLI."""

import csv
import json
import os
import stat
from pathlib import Path

from matplotlib.figure import Figure

from ltlcert.cli import main

ARGS = ["reproduce", "--quick", "--configs", "example2", "--steps", "250", "--n-eval", "4",
        "--n-large", "5", "--horizon", "25", "--grid", "6x6x4", "--jobs", "1",
        "--set", "hidden=[8,8]", "--set", "learning_starts=100", "--set", "batch_size=16",
        "--no-audit", "--no-crossval"]


def test_quick_run_end_to_end(tmp_path, capsys, monkeypatch):
    out, work = tmp_path / "out", tmp_path / "work"
    saved, real_savefig = [], Figure.savefig

    def spy(self, fname, *a, **kw):   # every PNG goes through a temporary file (atomic)
        saved.append(Path(fname).name)
        return real_savefig(self, fname, *a, **kw)

    monkeypatch.setattr(Figure, "savefig", spy)
    umask = os.umask(0o022)
    try:
        assert main(ARGS + ["--out", str(out), "--work", str(work)]) == 0
    finally:
        os.umask(umask)
    cap = capsys.readouterr()
    text = cap.out
    assert len(saved) == 3 and all(n.startswith(".") and ".tmp" in n for n in saved)
    assert [p.name for p in out.glob(".*")] == [".ltlcert.lock"]     # no temp file left
    for p in [*(q for q in out.iterdir() if q.is_file() and q.name != ".ltlcert.lock"),
              *(work / "jobs").rglob("*.json"), *(out / "archive").rglob("*.*")]:
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p      # not mkstemp's 0600
    assert (f"wrote into {out}: summary.json, tables.md, run.json, figure1_trajectories.png, "
            f"figure2_learning_curves.png, figure3_success.png") in text
    # the label above the table (stdout) and the warning when the run starts (stderr)
    assert text.count("QUICK RUN — reduced budget, not the paper's numbers") == 1
    assert "warning: QUICK RUN — reduced budget, not the paper's numbers" in cap.err
    assert "example2        uniform" in text and "0 failed" in text
    s = json.loads((out / "summary.json").read_text())
    assert s["schema"] == "ltlcert.summary/1"
    assert json.loads((out / "run.json").read_text())["schema"] == "ltlcert.reproduce_run/1"
    e = s["example2"]["fixed"]
    assert e["quick"] is True and e["label"].startswith("QUICK RUN")
    assert e["seeds"] == 1 and e["steps"] == 250 and e["episode_steps"] == 600
    assert s["example2"]["uniform"]["episode_steps"] == 200
    assert 0.0 <= e["success_mean"] <= 1.0 and e["satisfiable_fraction"] == 1.0
    assert "**QUICK RUN" in (out / "tables.md").read_text()
    for name in ("figure1_trajectories", "figure2_learning_curves", "figure3_success"):
        assert (out / f"{name}.png").stat().st_size > 1000
    runs = {p.name.split("-")[1]: json.loads((p / "config.json").read_text())
            for p in (work / "runs").iterdir()}
    assert runs["fixed"]["episode_steps"] == 600 and runs["uniform"]["episode_steps"] == 200

    # --report-only with more seeds: runs nothing, reports the one finished seed and fails
    # naming the unfinished jobs, unless --allow-partial; with --no-figures it claims no
    # figure.
    rep_out = tmp_path / "rep"
    argv = ARGS + ["--seeds", "2", "--report-only", "--no-figures", "--out", str(rep_out),
                   "--work", str(work)]
    assert main(argv) == 1
    assert "train/example2/fixed/s1" in capsys.readouterr().err
    assert main(argv + ["--allow-partial"]) == 0
    cap = capsys.readouterr()
    text = cap.out
    assert "0 ran" in text and "not finished, left out of the tables" in cap.err
    assert f"wrote into {rep_out}: summary.json, tables.md, run.json (work dir" in text
    assert not list(rep_out.glob("*.png"))
    r = json.loads((rep_out / "summary.json").read_text())["example2"]["fixed"]
    assert r["seeds"] == 1 and r["success_mean"] == e["success_mean"]
    assert r["label"].startswith("QUICK RUN")
    assert not (work / "runs" / "example2-fixed-s1").exists()
    assert len(list((work / "runs").iterdir())) == 2

    # Started again: nothing left to do, same summary.
    assert main(ARGS + ["--out", str(out), "--work", str(work)]) == 0
    assert "0 ran, 5 already done" in capsys.readouterr().out
    assert _stable(json.loads((out / "summary.json").read_text())) == _stable(s)


def _stable(summary):
    """Without the git commit (other work may be committed between the two runs)."""
    return {c: {m: {k: v for k, v in e.items() if k != "git_commit"} for m, e in by.items()}
            for c, by in summary.items() if c != "schema"}


def test_dry_run_lists_the_graph(tmp_path, capsys):
    assert main(ARGS + ["--work", str(tmp_path), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "todo  train/example2/fixed/s0" in lines
    assert "todo  evaluate/example2/fixed/s0  (after train/example2/fixed/s0)" in lines


def test_bad_arguments_exit_2(capsys):
    assert main(["reproduce", "--configs", "nosuch", "--dry-run"]) == 2
    assert "no experiments/nosuch.toml" in capsys.readouterr().err


def test_summary_records_the_command(tmp_path):
    from ltlcert.cli import build_parser
    from ltlcert.commands.reproduce import command_line

    args = build_parser().parse_args(ARGS[:2] + ["--seeds", "2", "--set", "hidden=[8,8]",
                                                 "--configs", "example1"])
    assert command_line(args) == ("ltlcert reproduce --quick --seeds 2 --configs example1 "
                                  "--set 'hidden=[8,8]'")


def test_batched_seeds_end_to_end(tmp_path, capsys):
    """Two seeds as one batched run: one train job, one evaluation per member, each the
    member's own numbers (the same as evaluating that member of the loaded agent)."""
    import numpy as np

    from ltlcert.config import build_task, load_config
    from ltlcert.envs.workspace import initial_states
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent

    out, work = tmp_path / "out", tmp_path / "work"
    args = ARGS + ["--seeds", "2", "--batch-seeds", "2", "--out", str(out), "--work", str(work)]
    assert main(args) == 0
    assert "0 failed" in capsys.readouterr().out
    (run,) = [p for p in (work / "runs").iterdir() if "-uniform-" in p.name]
    assert "-s0-1-" in run.name
    meta = json.loads((run / "config.json").read_text())
    assert meta["n_seeds"] == 2
    s = json.loads((out / "summary.json").read_text())["example2"]["uniform"]
    assert s["seeds"] == 2 and s["seed_ids"] == [0, 1]
    agent, _ = load_agent(run)
    task = build_task(load_config("experiments/example2.toml"))
    states = initial_states(task.workspace, 4, 0)
    ref = evaluate(agent, task, states=states, horizon=25).success.astype(int)
    for member in (0, 1):
        res = json.loads((work / "jobs" / "evaluate" / "example2" / "uniform" / f"s{member}"
                          / "result.json").read_text())
        assert res["eval"]["success"] == ref[member].tolist()
        assert len(res["eval"]["final_q"]) == 4
        progress = res["learning"]["progress"]
        assert progress["step"] and (np.diff(progress["step"]) > 0).all()
        assert all(0 <= k <= n for k, n in zip(progress["successes"], progress["n"]))
        bins = res["learning"]["reward_q0"]
        with open(run / "curves.csv", newline="") as fh:
            from_q0 = [r for r in csv.DictReader(fh) if int(r["member"]) == member
                       and int(r["q_init"]) == task.ldba.initial]
        assert len(bins["bin_end"]) == len(bins["episodes"]) == 50
        assert sum(bins["episodes"]) == len(from_q0)
