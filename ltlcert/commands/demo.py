"""``ltlcert demo``: the committed policies at work, checked against their records.

    ltlcert demo [--archive DIR] [--out DIR] [--configs CFG ...] [--jobs J] [--json]

Verifies the reproduction's archive (experiments/results/archive) against its SHA256SUMS
manifest (a changed, missing, unlisted or symlinked file is an error naming it), loads every
committed policy, simulates each seed again from the 30 fixed initial states of its config, checks that every
state's outcome equals the committed record (an error if not: the committed numbers would not
be what the policies do), prints Table 1 from these simulations beside the paper's numbers,
and draws Figure 1 (trajectories from the paper's start points) into --out
(runs/demo/figure1_trajectories.png). `make demo` runs it before the quick pipeline. A
progress bar (seeds simulated, with an ETA) is drawn on stderr where it is a terminal;
--json prints the seeds, the table and the figure as one JSON object (ltlcert.demo/1).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from ltlcert.console import get_logger

__all__ = ["register"]

log = get_logger(__name__)

DEFAULT_ARCHIVE = Path("experiments/results/archive")


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="re-simulate the committed policies: Table 1 and "
                                           "Figure 1, checked against the committed records",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--archive", default=None, metavar="DIR",
                   help="archive of a reproduction (experiments/results/archive)")
    p.add_argument("--out", default="runs/demo", metavar="DIR",
                   help="where Figure 1 goes (runs/demo)")
    p.add_argument("--configs", nargs="+", default=None, metavar="CFG",
                   help="config stems to show (all in the archive)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, metavar="J",
                   help="processes that simulate the seeds (CPU count)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)


def _archive(arg: str | None) -> Path:
    if arg:
        return Path(arg)
    from ltlcert.reproduce.jobs import _repo_root

    here = Path.cwd() / DEFAULT_ARCHIVE
    return here if here.is_dir() else _repo_root() / DEFAULT_ARCHIVE


def _run(args) -> int:
    import json

    import numpy as np

    from ltlcert.console import bar
    from ltlcert.errors import ConfigError
    from ltlcert.outputs import cpu_model, output_dir, with_schema
    from ltlcert.reproduce.figures import draw_trajectories
    from ltlcert.reproduce.jobs import METHODS, PAPER_SUCCESS
    from ltlcert.reproduce.recheck import committed_records, recheck
    from ltlcert.reproduce.report import METHOD_NAMES, format_table

    if args.jobs < 1:
        raise ConfigError(f"--jobs must be ≥ 1, got {args.jobs}")
    from ltlcert.reproduce.manifest import MANIFEST_NAME, verify_archive

    archive = _archive(args.archive)
    if not (archive / "jobs").is_dir():
        raise ConfigError(f"{archive}: no committed evaluation records (no jobs/); is this "
                          f"the archive of a reproduction?")
    log.debug("%s: %d files match %s", archive, verify_archive(archive), MANIFEST_NAME)
    out = output_dir(args.out, "--out")        # refused before the simulations, not after
    n = len(committed_records(archive, args.configs))
    log.info("simulating the %d committed seed(s) of %s again", n, archive)
    with bar(n, desc="demo", unit="seed") as seeds_bar:
        seeds = recheck(archive, "eval", args.configs, jobs=args.jobs,
                        progress=seeds_bar.update)
    if not seeds:
        raise ConfigError(f"{archive}: no committed policy with an evaluation record")
    table, configs, traces = [], {}, {}
    for stem in dict.fromkeys(s.stem for s in seeds):
        for method in METHODS:
            mine = [s for s in seeds if s.stem == stem and s.method == method]
            if not mine:
                continue
            rates = np.array([s.rate for s in mine])
            table.append({"config": stem, "method": method, "seeds": len(mine),
                          "per_seed": rates.tolist(), "mean": float(rates.mean()),
                          "std": float(rates.std(ddof=1)) if len(rates) > 1 else 0.0,
                          "paper": PAPER_SUCCESS.get(stem, {}).get(method)})
            traces[stem, method] = [t for s in mine for t in s.traces]
        configs[stem] = _config_data(archive, next(s.run for s in seeds if s.stem == stem))
    path = draw_trajectories(configs, traces, out / "figure1_trajectories.png",
                             "\n(committed policies, every seed)")
    if args.json:
        print(json.dumps(with_schema("demo", {
            "archive": str(archive), "cpu": cpu_model(),
            "seeds": [{"config": s.stem, "method": s.method, "seed": s.seed, "run": s.run,
                       "successes": s.successes, "n": s.n, "record_cpu": s.record_cpu,
                       "exact": s.exact, "differing": s.differing} for s in seeds],
            "table": table, "figure": str(path)})))
        return 0
    print(_recheck_summary(seeds))
    print("Table 1 — success on the 30 fixed initial states, from the committed policies\n")
    print(format_table(["config", "method", "seeds", "per seed (%)", "mean ± std", "paper"],
                       [[r["config"], METHOD_NAMES[r["method"]], r["seeds"],
                         ", ".join(f"{100 * x:.1f}" for x in r["per_seed"]),
                         f"{100 * r['mean']:.1f} ± {100 * r['std']:.1f}%",
                         "–" if r["paper"] is None else f"{100 * r['paper']:.1f}%"]
                        for r in table]))
    print(f"Figure 1: {path}")
    return 0


def _recheck_summary(seeds) -> str:
    """What the re-simulation showed: equal records, and those made on another CPU model."""
    from ltlcert.outputs import cpu_model

    other = [s for s in seeds if not s.exact]
    same = len(seeds) - len(other)
    lines = [f"{len(seeds)} committed seed(s) of {len({s.run for s in seeds})} run(s) simulated "
             f"again from their initial states on this CPU ({cpu_model()}): each of the "
             f"{same} recorded on this CPU model equals its committed record state for state."]
    if other:
        cpus = ", ".join(sorted({s.record_cpu for s in other}))
        diff = [s for s in other if s.differing]
        n = sum(s.n for s in other)
        lines.append(
            f"{len(other)} were recorded on another CPU model ({cpus}); float32 kernels round "
            f"differently there, so they are compared, not held to equality: "
            f"{sum(s.differing for s in other)} of their {n} states differ in some outcome "
            f"(success, first accepting step, trapped or final state), in {len(diff)} seed(s)"
            + (": " + ", ".join(f"{s.stem}/{s.method}/s{s.seed} ({s.differing})" for s in diff)
               if diff else "") + ". The table shows this machine's simulations.")
    return "\n".join(lines) + "\n"


def _config_data(archive: Path, run: str) -> dict:
    """The run's experiment config, validated as a config before the figures read it (an
    archived config.json without it, or with a string in its place, was a KeyError or a
    TypeError; found by the 10-minute archive fuzz run)."""
    from ltlcert.config import config_from_dict
    from ltlcert.errors import ConfigError
    from ltlcert.inputs import read_json

    path = archive / "runs" / run / "config.json"
    data = read_json(path)
    exp = data.get("experiment") if isinstance(data, dict) else None
    if not isinstance(exp, dict):
        raise ConfigError(f"{path}: 'experiment' must be the run's config (a table), got "
                          f"{str(exp)[:40]!r}")
    try:
        cfg = config_from_dict(exp, source=str(path))
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    return cfg.to_dict()     # every key the figures read, defaults filled in
