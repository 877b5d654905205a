"""The committed reports are current: each committed archive alone regenerates its report's
``tables.md`` and ``summary.json`` byte for byte, with the plan that ``run.json`` records —
the reproduction's (``experiments/results``) and every other report directory that has an
archive (e.g. the potential-reward runs of issue 14, ``experiments/results/rewards/potential``).

``tests/reproduce/test_archive.py`` checks the mechanism on a small fixture; this test checks
the repository's own evidence, so that a run added to the archive without regenerating the
report, or a change to the report's code that changes the committed tables, fails CI.
"""

from __future__ import annotations

import json
import shlex
import shutil
from pathlib import Path

import pytest

from ltlcert.cli import main

RESULTS = Path(__file__).resolve().parents[2] / "experiments" / "results"
REPORTS = sorted(p.parent for p in RESULTS.rglob("run.json")
                 if (p.parent / "archive").is_dir() and "archive" not in p.parent.parts[-1:])


def _committed_plan(report: Path) -> list[str]:
    """The arguments of the committed report-only invocation, less its --work and --out."""
    argv = shlex.split(json.loads((report / "run.json").read_text())["command"])
    assert argv[:2] == ["ltlcert", "reproduce"] and "--report-only" in argv, argv
    args = argv[2:]
    for flag in ("--work", "--out"):
        if flag in args:
            i = args.index(flag)
            args = args[:i] + args[i + 2:]
    return args


def test_every_report_with_an_archive_is_checked():
    assert RESULTS in REPORTS


@pytest.mark.parametrize("report", REPORTS, ids=lambda d: str(d.relative_to(RESULTS.parent)))
def test_committed_archive_regenerates_the_committed_report(report, tmp_path, capsys):
    archive = tmp_path / "archive"
    shutil.copytree(report / "archive", archive)
    code = main(["reproduce", *_committed_plan(report), "--no-figures", "--archive",
                 str(archive), "--out", str(tmp_path / "out"), "--work", str(tmp_path / "work")])
    assert code == 0, capsys.readouterr().out
    for name in ("tables.md", "summary.json"):
        assert (tmp_path / "out" / name).read_bytes() == (report / name).read_bytes(), (
            f"{report.relative_to(RESULTS.parent)}/{name} is not what its committed archive "
            f"regenerates: run its report-only command (README) and commit its output")
