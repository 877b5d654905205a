"""Which stages of the task each committed run learnt: training success by start state.

    python experiments/scripts/stage_success.py OUT.md REPORT_DIR [REPORT_DIR ...]

For every policy directory of every report's archive (``REPORT_DIR/archive/runs/<run>``) that
has ``stages.csv`` (``ltlcert.rl.curves.stage_success_bins``), writes one row per seed: the
share of its training episodes that succeeded, by the automaton state q_init they started in,
over the last 30% of the training steps (the last three of the ten bins). With ``uniform``
q_init every state starts episodes; with ``fixed`` only q₀ does ("–" elsewhere). Training
episodes are ``episode.max_steps`` long and end on acceptance, so this is success within one
episode, not the evaluation's 600-step criterion.

Configs with more than one acceptance set (the patrol) are left out: their committed runs
were trained before training curves counted completed rounds, and counted any accepting edge
— which the patrol's G ¬c set is at every step outside c.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

LAST_BINS = 3


def rows_of(run: Path, report: str) -> list[dict]:
    from ltlcert.rl.curves import read_csv_rows

    from ltlcert.config import build_task, config_from_dict

    cfg = json.loads((run / "config.json").read_text())
    exp = cfg["experiment"]
    if build_task(config_from_dict(exp)).ldba.n_acc > 1:
        return []
    out = []
    table = read_csv_rows(run / "stages.csv")
    ends = sorted({int(r["bin_end"]) for r in table})
    keep = set(ends[-LAST_BINS:])
    for member in sorted({int(r["member"]) for r in table}):
        mine = [r for r in table if int(r["member"]) == member and int(r["bin_end"]) in keep]
        n_q = 1 + max(int(r["q_init"]) for r in mine)
        n, k = np.zeros(n_q, np.int64), np.zeros(n_q, np.int64)
        for r in mine:
            n[int(r["q_init"])] += int(r["episodes"])
            k[int(r["q_init"])] += int(r["successes"])
        out.append({"report": report, "config": exp["name"], "method": cfg["method"],
                    "reward": exp["reward"].get("kind", "paper"),
                    "r_g": exp["reward"]["r_g"], "seed": int(r["seed"]),
                    "rates": [None if m == 0 else float(s / m) for s, m in zip(k, n)]})
    return out


def main(argv: list[str]) -> int:
    from ltlcert.outputs import atomic_write_text, git_commit

    if len(argv) < 2:
        print(__doc__)
        return 2
    out, reports = Path(argv[0]), [Path(p) for p in argv[1:]]
    rows = []
    for rep in reports:
        for run in sorted((rep / "archive" / "runs").iterdir()):
            if (run / "stages.csv").exists():
                rows += rows_of(run, rep.name if rep.name != "results" else "(reproduction)")
    width = max(len(r["rates"]) for r in rows)
    head = " | ".join(f"q{q}" for q in range(width))
    lines = ["# Training success by start state, last 30% of training",
             "",
             f"`experiments/scripts/stage_success.py` at commit `{(git_commit() or '?')[:12]}`"
             ", from the archives' `stages.csv`: the share of the training episodes that "
             "completed the task, by the automaton state they started in (q₀ = the task's "
             "start; states in breadth-first order from q₀), over the last 300,000 of the "
             "1,000,000 steps. – : no episode started there. The patrol is left out (its "
             "committed curves count any accepting edge; script docstring).",
             "",
             f"| report | config | method | reward | r_g | seed | {head} |",
             "|---|---|---|---|---|---|" + "---|" * width]
    for r in rows:
        cells = ["–" if x is None else f"{100 * x:.0f}%" for x in r["rates"]]
        cells += [""] * (width - len(cells))
        lines.append(f"| {r['report']} | {r['config']} | {r['method']} | {r['reward']} | "
                     f"{r['r_g']:g} | {r['seed']} | " + " | ".join(cells) + " |")
    atomic_write_text(out, "\n".join(lines) + "\n")
    print(f"wrote {out} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
