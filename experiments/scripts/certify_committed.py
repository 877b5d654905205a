"""Certify every committed policy of the reproduction and tabulate certified vs empirical.

    python experiments/scripts/certify_committed.py [--archive DIR] [--out DIR]
           [--budget SECONDS] [--engine zonotopes|tubes|abstraction|auto]
           [--arithmetic float32,float64] [--only SUBSTRING ...]

For each policy directory under ``ARCHIVE/runs``, each of its members (seeds) and each
arithmetic, runs ``ltlcert certify POLICY --member K --engine E --arithmetic A --budget B
--out-dir OUT/<run>/member<K>/<E>-<A>`` (skipped where that ``certify.json`` exists, so the
script resumes). Then it writes ``OUT/table.md`` and ``OUT/table.json`` from every
``certify.json`` under ``OUT/*/member*/``: per policy, engine and arithmetic, the successes in
simulation and the certified starts on the 30 and the 1,000 evaluation states, the certified
share of the free workspace's volume, the start width, the tubes followed (over every
refinement round), the seconds taken, and the local gain of its actions
(``ltlcert.verify.steepness``). Used for the README's "Certified controllers" table (issue 13
item 3).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def certify_all(archive: Path, out: Path, budget: float, engine: str,
                arithmetics: list[str], only: list[str] | None) -> None:
    from ltlcert.cli import main

    for run in sorted(p for p in (archive / "runs").iterdir() if p.is_dir()):
        if only and not any(part in run.name for part in only):
            continue
        cfg = json.loads((run / "config.json").read_text())
        for k in range(cfg.get("n_seeds", 1)):
            for arithmetic in arithmetics:
                dest = out / run.name / f"member{k}" / f"{engine}-{arithmetic}"
                if (dest / "certify.json").exists():
                    continue
                code = main(["certify", str(run), "--member", str(k), "--budget", str(budget),
                             "--engine", engine, "--arithmetic", arithmetic,
                             "--out-dir", str(dest)])
                if code != 0:
                    raise SystemExit(f"certify failed on {run} member {k} (exit {code})")


def collect(archive: Path, out: Path) -> list[dict]:
    """A row per ``OUT/<run>/member<K>/<engine>-<arithmetic>/certify.json`` of an archived
    run."""
    rows = []
    for path in sorted(out.glob("*/member*/*/certify.json")):
        run = path.parents[2].name
        if not (archive / "runs" / run).is_dir():
            continue
        cfg = json.loads((archive / "runs" / run / "config.json").read_text())
        k = int(path.parents[1].name.removeprefix("member"))
        rows.append(_row(run, cfg["seed"] + k, json.loads(path.read_text())))
    return rows


def _row(run: str, seed: int, res: dict) -> dict:
    starts = {}
    for name, s in res["starts"].items():
        starts[name] = {"n": s["n"], "success": s["success"], "certified": s["certified"]}
    return {"run": run, "seed": seed, "engine": res["settings"].get("engine", "abstraction"),
            "arithmetic": res.get("arithmetic", "float32"),
            "start_width": res["settings"].get("start_width", [None])[0],
            "starts": starts, "certified_volume": res["coverage"]["certified"],
            "seconds": res["settings"]["seconds"], "local_gain": res.get("local_gain"),
            "tubes_followed": res["settings"].get("tubes_followed")}


def write_table(rows: list[dict], out: Path) -> None:
    from ltlcert.outputs import atomic_write_json, atomic_write_text, with_schema

    lines = ["| policy | seed | engine | arithmetic | start width | "
             "30 states: success / certified | 1,000 states: success / certified | "
             "certified volume | tubes followed | s | gain p90 / max |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = []
        for name in sorted(r["starts"], key=lambda k: r["starts"][k]["n"]):
            s = r["starts"][name]
            cells.append(f"{s['success']} / {s['certified']}")
        g = r["local_gain"] or {}
        width = "–" if r["start_width"] is None else f"{r['start_width']:g}"
        lines.append(f"| {r['run']} | {r['seed']} | {r['engine']} | {r['arithmetic']} | "
                     f"{width} | {' | '.join(cells)} | "
                     f"{100 * r['certified_volume']:.2g}% | {r['tubes_followed']} | "
                     f"{r['seconds']:.0f} | "
                     f"{g.get('p90', float('nan')):.1f} / {g.get('max', float('nan')):.1f} |")
    atomic_write_text(out / "table.md", "\n".join(lines) + "\n")
    atomic_write_json(out / "table.json", with_schema("certify_table", {"rows": rows}),
                      indent=1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--archive", default="experiments/results/archive")
    ap.add_argument("--out", default="experiments/results/certify")
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--engine", default="zonotopes",
                    choices=("auto", "zonotopes", "tubes", "abstraction"))
    ap.add_argument("--arithmetic", default="float32,float64",
                    help="comma-separated: float32 (as the env runs the policy), float64")
    ap.add_argument("--only", action="append", default=None,
                    help="certify only runs whose name contains this (repeatable: any of them; "
                         "certify new runs in one invocation, since a second one would see "
                         "the first's table.md modified and record git_dirty)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    certify_all(Path(a.archive), out, a.budget, a.engine, a.arithmetic.split(","), a.only)
    write_table(collect(Path(a.archive), out), out)
    print((out / "table.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
