"""What the CAPS smoothness term costs and buys on example 1 (issue 27, item 3): for every
region certificate under experiments/results/certify/smoothness/ (one per member of
guided/qbc's and guided/smooth's example 1 runs: the same trainings without and with the
term), the seed's success on the 30 and the 1,000 evaluation states (the committed float32
records, via the report's summary.json), the local gain of its actions along the 30
trajectories, and the certified share of the satisfiable (x, y, θ) volume per automaton state;
then per variant the mean ± std over seeds and a two-sided Mann–Whitney test of each column
between the variants. `python experiments/scripts/smoothness_table.py` rewrites
experiments/results/certify/smoothness/table.md; tests/verify/test_committed_regions.py checks
that the committed table is what the certificates say."""

from __future__ import annotations

import json
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SMOOTHNESS = ROOT / "experiments" / "results" / "certify" / "smoothness"
#: directory-name prefix -> (results directory of the runs, what the variant is)
VARIANTS = {"guided-qbc": ("experiments/results/guided/qbc", "without the term"),
            "guided-smooth": ("experiments/results/guided/smooth", "λ_S = 0.1, σ = 0.05")}
COLUMNS = ("success", "success_1000", "gain_p99")


def rows(root: Path = SMOOTHNESS) -> list[dict]:
    out = []
    for cert in sorted(root.glob("*/certify.json")):
        d = json.loads(cert.read_text())
        variant = next(v for v in VARIANTS if cert.parent.name.startswith(v + "-"))
        run = ROOT / d["run"]
        seed = json.loads((run / "config.json").read_text())["seed"] + d["member"]
        summary = json.loads((ROOT / VARIANTS[variant][0] / "summary.json").read_text())
        s = summary[d["experiment"]["name"] if isinstance(d["experiment"], dict)
                    else d["experiment"]]["uniform"]
        i = s["seed_ids"].index(seed)
        row = {"certificate": cert.parent.name, "variant": variant, "seed": seed,
               "success": s["success_per_seed"][i],
               "success_1000": s["success_1000_per_seed"][i],
               "gain_p99": d["local_gain"]["p99"], "gain_max": d["local_gain"]["max"],
               "sets": len(d["regions"]["sets"]),
               "samples": d["regions"]["check"]["samples"],
               "violations": d["regions"]["check"]["violations"],
               "wall_s": d["settings"]["seconds"], "budget": d["settings"]["budget"]}
        for v in d["regions"]["volumes"]:       # None: a state with no satisfiable volume
            if v["certified_of_satisfiable"] is not None:
                row[f"q{v['q']}"] = v["certified_of_satisfiable"]
        out.append(row)
    return out


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.2f}%"


def _mean_std(values: list) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "–"
    sd = statistics.stdev(values) if len(values) > 1 else 0.0
    return f"{statistics.fmean(values):.3g} ± {sd:.2g}"


def _mann_whitney(a: list, b: list) -> str:
    from scipy.stats import mannwhitneyu

    a, b = [v for v in a if v is not None], [v for v in b if v is not None]
    if len(a) < 2 or len(b) < 2 or len(set(a) | set(b)) < 2:
        return "–"
    return f"{mannwhitneyu(a, b, alternative='two-sided').pvalue:.2g}"


def _states(table: list[dict]) -> list[str]:
    return sorted({k for r in table for k in r if k[0] == "q" and k[1:].isdigit()},
                  key=lambda k: int(k[1:]))


def markdown(table: list[dict]) -> str:
    states = _states(table)
    lines = ["| certificate | variant | seed | success (30) | success (1,000) | "
             f"gain p99 / max | certified of satisfiable: {', '.join(states)} | sets | "
             "sampled states, violations | search s (budget) |",
             "|---|---|---:|---:|---:|---|---|---:|---|---|"]
    for r in table:
        lines.append(
            f"| {r['certificate']} | {VARIANTS[r['variant']][1]} | {r['seed']} | "
            f"{100 * r['success']:.1f}% | {100 * r['success_1000']:.1f}% | "
            f"{r['gain_p99']:.1f} / {r['gain_max']:.1f} | "
            f"{', '.join(_pct(r.get(q)) for q in states)} | {r['sets']} | "
            f"{r['samples']:,}, {r['violations']} | {r['wall_s']:.0f} ({r['budget']:.0f}) |")
    lines += ["", "Per variant, mean ± std over seeds (success and shares as fractions), and "
              "the two-sided Mann–Whitney p between the variants:", "",
              "| column | " + " | ".join(VARIANTS[v][1] for v in VARIANTS) + " | p |",
              "|---|" + "---|" * len(VARIANTS) + "---|"]
    by = {v: [r for r in table if r["variant"] == v] for v in VARIANTS}
    for col in (*COLUMNS, *states):
        cols = [[r.get(col) for r in by[v]] for v in VARIANTS]
        lines.append(f"| {col} (n = {', '.join(str(len(c)) for c in cols)}) | "
                     + " | ".join(_mean_std(c) for c in cols) + f" | {_mann_whitney(*cols)} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    text = markdown(rows())
    (SMOOTHNESS / "table.md").write_text(text)
    sys.stdout.write(text)
