"""Print the README's results table from ``experiments/results/summary.json``.

    python experiments/scripts/readme_table.py [SUMMARY_JSON]

One row per (config, method): the paper's rate, ours on the 30 evaluation states (mean ± std
over seeds, per seed, pooled 95% Clopper–Pearson interval), on the 1,000-state set, the
satisfiable fraction (abstraction) and success among the satisfiable states, and the gap
ours − standard (Newcombe interval, pooled; and Welch's t interval over the per-seed rates).
"""

from __future__ import annotations

import json
import sys

from ltlcert.reproduce.report import format_table

NAMES = {"fixed": "standard (fixed q₀)", "uniform": "ours (uniform q_init)"}


def pct(x: float) -> str:
    return f"{100 * x:.1f}"


HEADER = ["config", "method", "paper", "30 states: mean ± std (per seed) [pooled 95% CI]",
          "1,000 states [95% CI]", "satisfiable (30 / 1,000)", "success / satisfiable (30)",
          "seeds"]


def rows(summary: dict) -> list[list[str]]:
    out = []
    for stem, by in summary.items():
        if stem == "schema":          # the layout's version (docs/schemas.md), no config
            continue
        for method in ("fixed", "uniform"):
            e = by[method]
            if not e.get("seeds"):
                out.append([stem, NAMES[method], "–", "not run", "", "", "", "0"])
                continue
            lo, hi = e["success_ci_pooled"]
            l2, h2 = e["success_1000_ci_pooled"]
            per = ", ".join(pct(x) for x in e["success_per_seed"])
            paper = "–" if e["paper_success"] is None else f"{pct(e['paper_success'])}%"
            mark = " ✓" if e.get("meets_paper") else " ✗" if "meets_paper" in e else ""
            out.append([
                stem, NAMES[method], paper,
                f"**{pct(e['success_mean'])} ± {pct(e['success_std'])}%**{mark} ({per}) "
                f"[{pct(lo)}, {pct(hi)}]",
                f"{pct(e['success_1000_mean'])}% [{pct(l2)}, {pct(h2)}]",
                f"{pct(e['satisfiable_fraction'])}% / {pct(e['satisfiable_fraction_1000'])}%",
                f"{pct(e['success_over_satisfiable_mean'])}%", str(e["seeds"])])
        u = by["uniform"]
        if "gap_vs_fixed" in u:
            g, g2 = u["gap_vs_fixed"], u["gap_vs_fixed_1000"]
            seed = (u.get("gap_vs_fixed_seeds") or {}).get("ci")
            seed_s = "" if seed is None else f"; seed level [{pct(seed[0])}, {pct(seed[1])}]"
            out.append([stem, "gap ours − standard", "",
                        f"{pct(g['difference'])} pp [{pct(g['ci'][0])}, {pct(g['ci'][1])}]"
                        + seed_s,
                        f"{pct(g2['difference'])} pp [{pct(g2['ci'][0])}, {pct(g2['ci'][1])}]",
                        "", "", ""])
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    path = argv[0] if argv else "experiments/results/summary.json"
    with open(path) as fh:
        print(format_table(HEADER, rows(json.load(fh))), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
