"""Compare the per-state evaluation records of two archives, seed by seed.

    python experiments/scripts/compare_records.py OLD_ARCHIVE NEW_ARCHIVE

Each ARCHIVE holds ``jobs/evaluate/<config>/<method>/s<seed>/result.json`` (the committed
evidence of a reproduction, ``ltlcert.reproduce.archive``). For every evaluation job present
in both, prints the success rate on the 30 states and on the 1,000 of each side and how many
states differ in any outcome (success, first accepting step, trapped, final automaton state),
so that a retrain can be set against the records of the run it replaces: equal records mean
the retrain reproduced it; differing ones say by how much. A record of an old archive can be
read back from git, e.g. ``git worktree add ../old COMMIT`` and
``../old/experiments/results/ablation_penalize/archive`` (its path before the results were grouped by question).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ltlcert.reproduce.recheck import differing_states
from ltlcert.reproduce.report import format_table

HEADER = ["job", "old: 30 / 1,000", "new: 30 / 1,000", "states differing (30 / 1,000)"]


def _records(archive: Path) -> dict[str, dict]:
    root = archive / "jobs" / "evaluate"
    return {str(p.parent.relative_to(root)): json.loads(p.read_text())
            for p in sorted(root.glob("*/*/*/result.json"))}


def _differing(a: dict, b: dict) -> int:
    if len(b["success"]) != len(a["success"]):
        raise SystemExit("the two records evaluate different numbers of states")
    return differing_states(b, a)


def _rate(rec: dict) -> str:
    s = rec["success"]
    return f"{100 * sum(s) / len(s):.1f}%"


def compare(old: Path, new: Path) -> list[list[str]]:
    a, b = _records(old), _records(new)
    rows = []
    for job in sorted(set(a) & set(b)):
        ra, rb = a[job], b[job]
        rows.append([job, f"{_rate(ra['eval'])} / {_rate(ra['tight'])}",
                     f"{_rate(rb['eval'])} / {_rate(rb['tight'])}",
                     f"{_differing(ra['eval'], rb['eval'])} / "
                     f"{_differing(ra['tight'], rb['tight'])}"])
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    args = ap.parse_args(argv)
    rows = compare(args.old, args.new)
    if not rows:
        print("no evaluation job is in both archives", file=sys.stderr)
        return 1
    print(format_table(HEADER, rows), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
