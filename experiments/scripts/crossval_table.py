"""Print the README's cross-validation table (seed 0 of every run) from a reproduction's work
directory.

    python experiments/scripts/crossval_table.py [WORK_DIR] [SUMMARY_JSON]

WORK_DIR (default ``runs/reproduce``) holds ``crossval/<run>/crossval.json`` for every trained
run. SUMMARY_JSON (default ``experiments/results/summary.json``) names the runs. The script
prints one row per (config, method): the seed-0 member's DDPG success on the 30 evaluation
states and on the map, the success of the abstraction's π* driving the car, and the Spearman
correlation between the critic and the exact shaped value.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ltlcert.reproduce.report import format_table

NAMES = {"example1": "example 1", "example2": "example 2",
         "example3_case1": "example 3 case 1", "example3_case2": "example 3 case 2"}
METHODS = {"fixed": "standard", "uniform": "ours"}
HEADER = ["run (seed 0)", "DDPG success, 30 states / 144-point map", "π* on the car",
          "critic vs exact shaped value (Spearman, 30 / map)"]


def pct(x: float) -> str:
    return f"{100 * x:.0f}%" if x in (0.0, 1.0) else f"{100 * x:.1f}%"


def rho(member: dict) -> str:
    r = member["critic_vs_exact_spearman"]
    return "–" if r is None else f"{r:.2f}"


def row(stem: str, method: str, result: dict) -> list[str]:
    sets = result["sets"]
    a, b = (next(m for m in sets[s]["members"] if m["seed"] == 0)
            for s in ("initial_states", "map"))
    ctrl = [pct(sets[s]["abstraction_controller_success"]) for s in ("initial_states", "map")]
    return [f"{NAMES.get(stem, stem)} {METHODS[method]}",
            f"{pct(a['ddpg_success'])} / {pct(b['ddpg_success'])}", " / ".join(ctrl),
            f"{rho(a)} / {rho(b)}"]


def rows(work: Path, summary: dict) -> list[list[str]]:
    out = []
    for stem in sorted(summary):
        for method in METHODS:
            runs = {r["run"] for r in summary[stem][method].get("crossval", []) if r["seed"] == 0}
            for run in sorted(runs):
                path = work / "crossval" / run / "crossval.json"
                out.append(row(stem, method, json.loads(path.read_text())))
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    work = Path(argv[0] if argv else "runs/reproduce")
    summary_path = Path(argv[1] if len(argv) > 1 else "experiments/results/summary.json")
    summary = json.loads(summary_path.read_text())
    print(format_table(HEADER, rows(work, summary)), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
