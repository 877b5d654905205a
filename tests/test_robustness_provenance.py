"""Issue 29, items 6 and 13: ``evaluate --out`` into a directory it cannot write is one line
and exit 2; the commit is recorded from the repository's files, whatever the load."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

import ltlcert.outputs as outputs
from ltlcert.cli import main

REPO = Path(__file__).resolve().parents[1]
SHA = "0123456789abcdef0123456789abcdef01234567"


def test_git_commit_needs_no_git_process(monkeypatch):
    expected = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                              cwd=REPO).stdout.strip()

    def timed_out(*args, **kwargs):      # a loaded machine: the 5 s timeout used to expire
        raise subprocess.TimeoutExpired(args[0], 5)

    monkeypatch.setattr(subprocess, "run", timed_out)
    assert outputs.git_commit() == expected          # None before the fix


@pytest.mark.parametrize("layout", ["detached", "loose", "packed", "worktree"])
def test_head_is_read_from_every_ref_layout(tmp_path, monkeypatch, layout):
    git = tmp_path / ".git"
    git.mkdir()
    if layout == "detached":
        (git / "HEAD").write_text(SHA + "\n")
    elif layout == "loose":
        (git / "HEAD").write_text("ref: refs/heads/main\n")
        (git / "refs/heads").mkdir(parents=True)
        (git / "refs/heads/main").write_text(SHA + "\n")
    elif layout == "packed":
        (git / "HEAD").write_text("ref: refs/heads/main\n")
        (git / "packed-refs").write_text(f"# pack-refs with: peeled\n{'f' * 40} refs/tags/x\n"
                                         f"{SHA} refs/heads/main\n")
    else:
        wt = git / "worktrees/w"
        wt.mkdir(parents=True)
        (wt / "HEAD").write_text("ref: refs/heads/w\n")
        (wt / "commondir").write_text("../..\n")
        (git / "refs/heads").mkdir(parents=True)
        (git / "refs/heads/w").write_text(SHA + "\n")
        git = wt
    monkeypatch.setattr(outputs, "_git_dir", lambda: git)
    assert outputs._head_from_files() == SHA


def test_evaluate_out_into_a_directory_it_cannot_write_is_one_line(tmp_path, capsys,
                                                                    committed_policy,
                                                                    monkeypatch):
    def read_only(path, text):           # what a read-only directory does (root writes anyway)
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(outputs, "atomic_write_text", read_only)
    code = main(["evaluate", str(committed_policy), "--initial-states", "2", "--horizon", "5",
                 "--out", str(tmp_path / "e.json")])       # an OSError traceback before
    err = capsys.readouterr().err
    # the error is one line, the last; the status line of the simulation precedes it
    assert code == 2 and "Traceback" not in err and err.splitlines()[0].startswith("simulating")
    assert err.splitlines()[-1].startswith("ltlcert evaluate: error: ")
    assert "e.json: cannot write the evaluation (Permission denied)" in err.splitlines()[-1]
    assert main(["--quiet", "evaluate", str(committed_policy), "--initial-states", "2",
                 "--horizon", "5", "--out", str(tmp_path / "e.json")]) == 2
    assert len(capsys.readouterr().err.splitlines()) == 1      # --quiet: the error alone
    assert main(["evaluate", str(committed_policy), "--out", str(tmp_path / "no/e.json")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.fixture
def committed_policy():
    runs = sorted((REPO / "experiments/results/archive/runs").iterdir())
    return runs[0]
