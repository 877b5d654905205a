"""Print the README's cross-validation table (seed 0 of every run) from a committed archive.

    python experiments/scripts/crossval_table.py [ARCHIVE]

ARCHIVE (default ``experiments/results/archive``) holds the finished crossval jobs,
``jobs/crossval/<config>/<method>/<seed group>/result.json``. The script prints one row per
(config, method): the seed-0 member's DDPG success on the 30 evaluation states and on the
map, the success of the abstraction's π* driving the car, and the Spearman correlation
between the critic and the exact shaped value; then, over every committed crossval job, the
least Pmax, P_π* and π*-controller success on the 30 states.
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


def results(archive: Path) -> dict[tuple[str, str], list[dict]]:
    """{(config, method): [crossval result of each seed group, in seed order]}."""
    out: dict[tuple[str, str], list[dict]] = {}
    for path in sorted((archive / "jobs" / "crossval").glob("*/*/s*/result.json"),
                       key=lambda p: (p.parts[-4], p.parts[-3],
                                      int(p.parts[-2][1:].split("-")[0]))):
        out.setdefault((path.parts[-4], path.parts[-3]), []).append(
            json.loads(path.read_text())["result"])
    return out


def rows(found: dict[tuple[str, str], list[dict]]) -> list[list[str]]:
    return [row(stem, method, groups[0]) for (stem, method), groups in sorted(found.items())
            if method in METHODS and any(m["seed"] == 0 for m in
                                         groups[0]["sets"]["initial_states"]["members"])]


def least(found: dict[tuple[str, str], list[dict]]) -> str:
    sets = [g["sets"]["initial_states"] for groups in found.values() for g in groups]
    seeds = sum(len(s["members"]) for s in sets)
    return (f"{len(sets)} crossval jobs ({seeds} seeds), 30 states: least Pmax "
            f"{min(s['abstraction_pmax_mean'] for s in sets):.6f}, least P_π* "
            f"{min(s['abstraction_p_star_mean'] for s in sets):.6f}, least π* success on the "
            f"car {pct(min(s['abstraction_controller_success'] for s in sets))}\n")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    found = results(Path(argv[0] if argv else "experiments/results/archive"))
    print(format_table(HEADER, rows(found)), end="")
    print(least(found), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
