"""The README and the docs are current: the README is short, its CLI tour and Python example
run, its results table is the committed summary.json, docs/cli.md is today's --help, and no
tracked file speaks of "sessions" or names a directory of the machine that wrote it."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
from pathlib import Path

import pytest

from ltlcert.cli import main, reference

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _block(lang: str) -> str:
    blocks = re.findall(rf"^```{lang}\n(.*?)^```", README, re.M | re.S)
    assert len(blocks) == 1, f"README has {len(blocks)} ```{lang} blocks, expected 1"
    return blocks[0]


def _tracked_text_files():
    names = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, names):
        path = ROOT / name
        if path.suffix in (".png", ".npz", ".pt") or not path.is_file():
            continue
        try:
            yield name, path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue


def test_readme_is_short():
    assert len(README.splitlines()) <= 200


def test_readme_cli_tour_runs(tmp_path, monkeypatch, capsys):
    (tmp_path / "experiments").symlink_to(ROOT / "experiments")
    monkeypatch.chdir(tmp_path)
    lines = [line for line in _block("sh").splitlines() if line.strip()]
    assert 5 <= len(lines) <= 10
    for line in lines:
        argv = shlex.split(line)
        assert argv[0] == "ltlcert", line
        assert main(argv[1:]) == 0, (line, capsys.readouterr())
    out = capsys.readouterr().out
    assert "wrote ex1.drn" in out and '"schema": "ltlcert.evaluation/1"' in out


def test_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = _block("python")
    assert len(code.strip().splitlines()) <= 12
    exec(compile(code, "README.md", "exec"), {})
    assert "3 states" in capsys.readouterr().out


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def test_readme_results_table_is_the_committed_summary():
    summary = json.loads((ROOT / "experiments/results/summary.json").read_text())
    rows = re.findall(r"^\| (example\w+) \| (.*) \|$", README, re.M)
    assert sorted(r[0] for r in rows) == sorted(k for k in summary if k != "schema")
    for config, cells in rows:
        paper_std, std, paper_ours, ours, seeds = [c.strip() for c in cells.split("|")]
        fixed, uniform = summary[config]["fixed"], summary[config]["uniform"]
        assert paper_std == _pct(fixed["paper_success"]) + "%"
        assert paper_ours == _pct(uniform["paper_success"]) + "%"
        assert std == f"{_pct(fixed['success_mean'])} ± {_pct(fixed['success_std'])}%"
        assert ours == f"{_pct(uniform['success_mean'])} ± {_pct(uniform['success_std'])}%"
        assert int(seeds) == fixed["seeds"] == uniform["seeds"]
    assert "1,000,000 steps" in README and all(
        e["steps"] == 1_000_000 for by in summary.values() if isinstance(by, dict)
        for e in by.values())


def test_cli_reference_is_current():
    assert (ROOT / "docs" / "cli.md").read_text(encoding="utf-8") == reference(), (
        "docs/cli.md is stale: python -m ltlcert.cli --reference > docs/cli.md")


SESSION = re.compile(r"\bsessions?\b", re.I)
ABSOLUTE = re.compile(r"(?<![\w.])/(home|root|work|tmp|Users|mnt|srv|var/folders)/\w")


@pytest.mark.parametrize("pattern, what", [(SESSION, "the word 'session'"),
                                           (ABSOLUTE, "an absolute path")])
def test_no_tracked_file_has(pattern, what):
    found = [f"{name}:{text.count(chr(10), 0, m.start()) + 1}"
             for name, text in _tracked_text_files() if name != "tests/test_readme.py"
             for m in pattern.finditer(text)]
    assert not found, f"{what} in {len(found)} place(s): {found[:20]}"
