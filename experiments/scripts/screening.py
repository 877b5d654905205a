"""Export finished screening runs of the guidance levers and tabulate them.

    python experiments/scripts/screening.py WORK_DIR [WORK_DIR ...] --out experiments/results/guided/screen

Every run directory under WORK_DIR whose checkpoint has reached its steps is exported to
OUT/archive/runs/<name>/ (``ltlcert.reproduce.archive.export_run``: policy, progress,
learning curves, strided diagnostics). OUT/screening.json and OUT/screening.md then list,
per run, the success of each seed on the config's 30 evaluation states from q₀ at the last
progress step, their mean and standard deviation, and the reproduction's unguided seeds of the
same (config, method) at the same step (their committed ``progress.csv``), so that a lever is
compared with the run it would replace at equal steps.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from pathlib import Path

from ltlcert.config import build_task, config_from_dict
from ltlcert.outputs import atomic_write_text, with_schema
from ltlcert.reproduce.archive import export_run
from ltlcert.reproduce.manifest import write_manifest
from ltlcert.reproduce.time_to_success import variant_of

ROOT = Path(__file__).resolve().parents[2]
REPRODUCTION = ROOT / "experiments" / "results" / "archive" / "runs"


def _progress(run: Path) -> dict[int, dict[int, float]]:
    """{seed: {step: rate}} of a run's progress.csv."""
    out: dict[int, dict[int, float]] = {}
    with open(run / "progress.csv", newline="") as f:
        for r in csv.DictReader(f):
            out.setdefault(int(r["seed"]), {})[int(r["step"])] = float(r["rate"])
    return out


def _baseline(config: str, method: str, step: int) -> list[float]:
    """The reproduction's unguided seeds of (config, method) at ``step`` (empty if none)."""
    rates = []
    for run in sorted(REPRODUCTION.glob(f"{config}-{method}-s*")):
        rates += [by_step[step] for by_step in _progress(run).values() if step in by_step]
    return rates


def _row(run: Path) -> dict:
    meta = json.loads((run / "config.json").read_text())
    prog = _progress(run)
    step = max(max(s) for s in prog.values())
    rates = [prog[k][step] for k in sorted(prog)]
    config, method = meta["experiment"]["name"], meta["method"]
    base = _baseline(config, method, step)
    # "+": the working tree had uncommitted changes when the run's config.json was written
    commit = (meta.get("git_commit") or "")[:7] + ("+" if meta.get("git_dirty") else "")
    return {"run": run.name, "commit": commit,
            "config": config, "method": method, "variant": variant_of(meta),
            "step": step, "seeds": sorted(prog), "success": rates,
            "mean": statistics.fmean(rates), "std": statistics.stdev(rates),
            "unguided_success": base,
            "unguided_mean": statistics.fmean(base) if base else None}


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}%"


def _table(rows: list[dict]) -> str:
    lines = ["| run | commit | config | method | variant | step | seeds (success) | mean ± std "
             "| unguided at that step (reproduction) |", "|---|---|---|---|---|---:|---|---|---|"]
    for r in rows:
        seeds = ", ".join(f"{100 * x:.0f}" for x in r["success"])
        base = (", ".join(f"{100 * x:.0f}" for x in r["unguided_success"]) +
                f" (mean {_pct(r['unguided_mean'])})") if r["unguided_success"] else "–"
        lines.append(f"| {r['run']} | {r['commit']} | {r['config']} | {r['method']} | "
                     f"{r['variant']} | {r['step']:,} | "
                     f"{seeds} | {_pct(r['mean'])} ± {100 * r['std']:.1f} | {base} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("work", nargs="+", help="directories holding the run directories")
    ap.add_argument("--out", required=True, help="the committed folder of the screening")
    args = ap.parse_args()
    out = Path(args.out)
    runs_out = out / "archive" / "runs"
    for work in args.work:
        for run in sorted(p.parent for p in Path(work).glob("*/checkpoint.pt")):
            meta = json.loads((run / "config.json").read_text())
            # the automaton does not depend on [guidance], which the runs made under the
            # positional-construction bug recorded out of range (README.md): leave it out
            task_only = {k: v for k, v in meta["experiment"].items() if k != "guidance"}
            ldba = build_task(config_from_dict(task_only)).ldba
            export_run(run, runs_out / run.name, ldba)
    write_manifest(out / "archive")      # the archive's SHA-256 manifest (docs/robustness.md)
    rows = [_row(r) for r in sorted(runs_out.iterdir()) if (r / "policy.npz").exists()]
    rows.sort(key=lambda r: (r["config"], r["method"], r["variant"]))
    atomic_write_text(out / "screening.json",
                      json.dumps(with_schema("screening", {"runs": rows}), indent=1) + "\n")
    atomic_write_text(out / "screening.md", _table(rows) + "\n")
    print(_table(rows))


if __name__ == "__main__":
    main()
