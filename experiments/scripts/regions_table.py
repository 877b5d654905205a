"""The table of the committed region certificates: for each certify.json under
experiments/results/certify/regions/, the certified share of the satisfiable (x, y, θ) volume
per automaton state, the number of sets, the sampled states and violations of its check, and
the search's seconds within the command's budget, and how the certified float64 controller's
simulation of the evaluation states (certify.json's "starts") compares with the committed
float32 evaluation record of the same member: states where the two disagree on success. `python experiments/scripts/regions_table.py` rewrites
experiments/results/certify/regions/table.md; tests/verify/test_committed_regions.py checks
that the committed table is what the certificates say."""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
REGIONS = ROOT / "experiments" / "results" / "certify" / "regions"


def rows(regions: Path = REGIONS) -> list[dict]:
    out = []
    for cert in sorted(regions.glob("*/certify.json")):
        d = json.loads(cert.read_text())
        reg = d["regions"]
        # a state whose satisfiable volume is 0 has no share (None): it is not counted
        shares = {f"q{v['q']}": v["certified_of_satisfiable"] for v in reg["volumes"]
                  if v["certified_of_satisfiable"] is not None}
        out.append({"certificate": cert.parent.name, "config": d["experiment"] if isinstance(d["experiment"], str) else d["experiment"]["name"],
                    "arithmetic": d["arithmetic"], "q0": shares.get("q0", 0.0),
                    "best": max(shares.items(), key=lambda kv: kv[1]),
                    "sets": len(reg["sets"]), "samples": reg["check"]["samples"],
                    "violations": reg["check"]["violations"],
                    "disagree": _disagreements(d),
                    "wall_s": d["settings"].get("seconds"),
                    "budget": d["settings"].get("budget")})
    return out


def _record(d: dict) -> dict | None:
    """The committed float32 evaluation record of the certificate's run and member."""
    run = ROOT / d["run"]
    for rec_path in sorted(run.parent.parent.glob("jobs/evaluate/*/*/*/result.json")):
        rec = json.loads(rec_path.read_text())
        if rec.get("run") == run.name and rec.get("member") == d["member"]:
            return rec
    return None


def _disagreements(d: dict) -> str:
    rec = _record(d)
    if rec is None:
        return "no record"
    out = []
    for key, name in (("eval30", "eval"), ("eval1000", "tight")):
        start = d["starts"][key]
        failing64 = set(start["failing_indices"])
        ok32 = rec[name]["success"]
        n = sum((i not in failing64) != bool(ok) for i, ok in enumerate(ok32))
        out.append(f"{n} of {start['n']}")
    return ", ".join(out)


def markdown(table: list[dict]) -> str:
    lines = ["| certificate | config | arithmetic | certified of satisfiable, from q₀ | "
             "best automaton state | sets | sampled states | violations | search s (budget) | "
             "float64 vs float32 record: states that disagree (30, 1,000) |",
             "|---|---|---|---:|---|---:|---:|---:|---:|---|"]
    for r in table:
        q, share = r["best"]
        wall = "–" if r["wall_s"] is None else f"{r['wall_s']:.0f} ({r['budget']:.0f})"
        lines.append(f"| {r['certificate']} | {r['config']} | {r['arithmetic']} | "
                     f"{100 * r['q0']:.2f}% | {q}: {100 * share:.2f}% | {r['sets']} | "
                     f"{r['samples']:,} | {r['violations']} | {wall} | {r['disagree']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    text = markdown(rows())
    (REGIONS / "table.md").write_text(text)
    sys.stdout.write(text)
