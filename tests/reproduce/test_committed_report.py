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
import shutil
from pathlib import Path

import pytest

from ltlcert.cli import main

RESULTS = Path(__file__).resolve().parents[2] / "experiments" / "results"
ALL_REPORTS = sorted(p.parent for p in RESULTS.rglob("run.json")
                     if (p.parent / "archive").is_dir() and "archive" not in p.parent.parts[-1:])
#: Reports kept as they were made under rules that changed since (their FROZEN file says
#: which, and since which commit): today's plan names other jobs, so they cannot regenerate.
FROZEN = [r for r in ALL_REPORTS if (r / "FROZEN").is_file()]
REPORTS = [r for r in ALL_REPORTS if r not in FROZEN]


@pytest.mark.parametrize("report", FROZEN, ids=lambda d: str(d.relative_to(RESULTS.parent)))
def test_a_frozen_report_says_why_and_keeps_its_verified_archive(report):
    import re

    from ltlcert.reproduce.manifest import verify_archive

    why = (report / "FROZEN").read_text()
    assert re.search(r"commit [0-9a-f]{7,}", why) and "since" in why.lower()
    assert verify_archive(report / "archive") > 0


def test_every_report_with_an_archive_is_checked():
    assert RESULTS in REPORTS and len(FROZEN) <= 5
    for report in ALL_REPORTS:
        assert (report / "plan.toml").is_file(), f"{report} has an archive but no plan.toml"


@pytest.mark.parametrize("report", REPORTS, ids=lambda d: str(d.relative_to(RESULTS.parent)))
def test_committed_archive_regenerates_the_committed_report(report, tmp_path, capsys):
    archive = tmp_path / "archive"
    shutil.copytree(report / "archive", archive)
    code = main(["reproduce", "--report-only", "--plan", str(report / "plan.toml"),
                 "--no-figures", "--archive", str(archive), "--out", str(tmp_path / "out"),
                 "--work", str(tmp_path / "work")])
    assert code == 0, capsys.readouterr()
    for name in ("tables.md", "summary.json"):
        assert (tmp_path / "out" / name).read_bytes() == (report / name).read_bytes(), (
            f"{report.relative_to(RESULTS.parent)}/{name} is not what its committed archive "
            f"regenerates: run `ltlcert reproduce --report-only --out DIR` and commit its output")
        json.loads((tmp_path / "out" / "summary.json").read_text(),
                   parse_constant=lambda c: pytest.fail(f"summary.json holds {c}"))


def test_plain_report_only_in_a_fresh_clone_regenerates_the_committed_report(
        tmp_path, monkeypatch, capsys):
    """`ltlcert reproduce --report-only` with no other argument, in a directory laid out like
    a fresh clone (the committed plan and archive, no runs/), writes the committed tables.md
    and summary.json byte for byte."""
    clone = tmp_path / "experiments" / "results"
    clone.mkdir(parents=True)
    shutil.copy(RESULTS / "plan.toml", clone / "plan.toml")
    shutil.copytree(RESULTS / "archive", clone / "archive")
    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", "--report-only"]) == 0, capsys.readouterr()
    for name in ("tables.md", "summary.json"):
        assert (clone / name).read_bytes() == (RESULTS / name).read_bytes(), name


def test_report_only_with_unfinished_jobs_fails_naming_them(tmp_path, monkeypatch, capsys):
    """A plan whose jobs are not all in the archive: exit 1 naming them, or 0 with
    --allow-partial."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "plan.toml").write_text("seeds = 1\nsteps = 1000\nconfigs = [\"example1\"]\n"
                                   "no-audit = true\nno-crossval = true\n")
    argv = ["reproduce", "--report-only", "--no-figures", "--out", str(out),
            "--work", str(tmp_path / "work")]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "train/example1/fixed/s0" in err and "--allow-partial" in err
    assert main([*argv, "--allow-partial"]) == 0


def test_every_committed_report_was_made_from_a_clean_tree():
    # A report's provenance names a commit only if the tree was clean (issue 29, item 14).
    # The first reproduction's seeds 3-5 predate the field (null: unknown, and said so in
    # its README); no report says it was made from a dirty tree.
    for run in sorted(RESULTS.rglob("run.json")):
        if "archive" in run.parts:
            continue
        meta = json.loads(run.read_text())
        assert meta.get("git_dirty") is not True, run.relative_to(RESULTS)
        if run.parent in ALL_REPORTS:
            assert meta.get("git_dirty") is False and meta.get("git_commit"), run.relative_to(RESULTS)
