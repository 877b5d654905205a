"""The committed report is current: the committed archive alone regenerates the committed
``tables.md`` and ``summary.json`` byte for byte, with the plan that ``run.json`` records.

``tests/reproduce/test_archive.py`` checks the mechanism on a small fixture; this test checks
the repository's own evidence, so that a run added to the archive without regenerating the
report, or a change to the report's code that changes the committed tables, fails CI.
"""

from __future__ import annotations

import json
import shlex
import shutil
from pathlib import Path

from ltlcert.cli import main

RESULTS = Path(__file__).resolve().parents[2] / "experiments" / "results"


def _committed_plan() -> list[str]:
    """The arguments of the committed report-only invocation, less its --work."""
    argv = shlex.split(json.loads((RESULTS / "run.json").read_text())["command"])
    assert argv[:2] == ["ltlcert", "reproduce"] and "--report-only" in argv, argv
    args = argv[2:]
    i = args.index("--work")
    return args[:i] + args[i + 2:]


def test_committed_archive_regenerates_the_committed_report(tmp_path, capsys):
    archive = tmp_path / "archive"
    shutil.copytree(RESULTS / "archive", archive)
    code = main(["reproduce", *_committed_plan(), "--no-figures", "--archive", str(archive),
                 "--out", str(tmp_path / "out"), "--work", str(tmp_path / "work")])
    assert code == 0, capsys.readouterr().out
    for name in ("tables.md", "summary.json"):
        assert (tmp_path / "out" / name).read_bytes() == (RESULTS / name).read_bytes(), (
            f"experiments/results/{name} is not what the committed archive regenerates: "
            f"run the committed report-only command (README, 'Results') and commit its output")
