"""``ltlcert compare BASELINE CANDIDATE``: two reproductions' success rates, seed level.

Example: ``ltlcert compare experiments/results experiments/results/rewards/potential
--labels R_p potential --out experiments/results/rewards/potential``
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "compare", help="compare two reproductions (summary.json) seed by seed",
        description="For every (config, method) of two ltlcert reproduce reports: per-seed "
                    "success on the 30 states, Welch's interval and a two-sided Mann–Whitney "
                    "test of candidate − baseline, the pooled large-set rates, and a verdict "
                    "(higher / lower / no seed-level difference) read from the interval.")
    p.add_argument("baseline", metavar="BASELINE", help="summary.json or its directory")
    p.add_argument("candidate", metavar="CANDIDATE", help="summary.json or its directory")
    p.add_argument("--labels", nargs=2, metavar=("BASE", "CAND"), default=None,
                   help="names of the two sides in the table (their directories' names)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="also write comparison.md and comparison.json there")
    p.add_argument("--json", action="store_true", help="print the JSON instead of the table")
    p.set_defaults(func=run)


def run(args) -> int:
    from ltlcert.outputs import atomic_write_json, atomic_write_text, output_dir, with_schema
    from ltlcert.reproduce.compare import (compare_summaries, comparison_markdown,
                                           load_summary)

    labels = args.labels or [_name(args.baseline), _name(args.candidate)]
    rows, alone = compare_summaries(load_summary(args.baseline), load_summary(args.candidate))
    data = with_schema("comparison", {"baseline": {"label": labels[0], "path": args.baseline},
                                      "candidate": {"label": labels[1],
                                                    "path": args.candidate},
                                      "rows": rows, "not_compared": alone})
    table = comparison_markdown(rows, labels, alone)
    if args.out:
        out = output_dir(args.out, "--out")
        atomic_write_text(out / "comparison.md", f"# {labels[1]} against {labels[0]}\n\n"
                          + table + "\n")
        atomic_write_json(out / "comparison.json", data, indent=1)
    print(json.dumps(data, indent=1) if args.json else table)
    return 0


def _name(path: str) -> str:
    p = Path(path)
    return (p.parent if p.name == "summary.json" else p).name or str(p)
