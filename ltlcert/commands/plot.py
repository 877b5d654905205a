"""``ltlcert plot``: the paper-style figures of one or more training runs.

    ltlcert plot RUN_DIR [RUN_DIR ...] [--out DIR] [--bins N] [--json]

Writes trajectories.png (closed-loop traces of every run's first seed from the config's
evaluation.starts - the paper's figure start points - over the workspace, regions named, start
marked), curves.png (normalised reward against training steps, mean ± std across seeds) and,
when every run has a diagnostics.csv, diagnostics.png (critic and actor loss, mean Q,
gradient norms and exploration noise of every seed against steps) into --out (default: the
first RUN_DIR). Several runs of the same experiment (e.g. fixed and uniform) are overlaid, as
in Figs. 2-5. ``--json`` prints the figures written as one JSON object
(``ltlcert.plot/1``).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from ltlcert.console import get_logger
from ltlcert.errors import ConfigError

__all__ = ["register"]

log = get_logger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("plot", help="trajectory and training-curve PNGs of runs",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dirs", nargs="+", metavar="RUN_DIR", help="directories of ltlcert train")
    p.add_argument("--out", default=None, help="output directory (default: first RUN_DIR)")
    p.add_argument("--bins", type=int, default=50, help="bins of the training curve")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)


def _run(args) -> int:
    import numpy as np

    from ltlcert.config import build_task, config_from_dict
    from ltlcert.outputs import output_dir
    from ltlcert.envs import initial_states
    from ltlcert.rl.evaluate import rollout
    from ltlcert.rl.curves import read_csv_rows
    from ltlcert.rl.plot import plot_curves, plot_diagnostics, plot_trajectories
    from ltlcert.rl.train import load_agent

    if args.bins < 1:
        raise ConfigError(f"--bins must be ≥ 1, got {args.bins}")
    out = output_dir(args.out or args.run_dirs[0], "--out")
    traces, curves, diag, task, cfg = {}, {}, {}, None, None
    for run in args.run_dirs:
        agent, meta = load_agent(run)
        log.debug("simulating %s from its evaluation starts", run)
        cfg = config_from_dict(meta["experiment"])
        task = task or build_task(cfg)
        label = f"{meta['method']} (seed {meta['seed']})"
        starts = np.array(cfg.evaluation.starts or initial_states(task.workspace, 1, 0))
        r = rollout(agent, task, starts, cfg.evaluation.horizon)
        traces[label] = r["states"][0]
        curves[label] = _read_curves(Path(run) / "curves.csv")
        diag[label] = Path(run) / "diagnostics.csv"
    t = plot_trajectories(task.workspace, traces, out / "trajectories.png",
                          title=f"{cfg.name}: {cfg.task.formula}")
    c = plot_curves(curves, out / "curves.png", n_bins=args.bins, title=cfg.name)
    written = {"trajectories": t, "curves": c}
    if all(p.exists() for p in diag.values()):
        written["diagnostics"] = plot_diagnostics({k: read_csv_rows(p) for k, p in diag.items()},
                                                  out / "diagnostics.png", title=cfg.name)
    if args.json:
        import json

        from ltlcert.outputs import with_schema

        print(json.dumps(with_schema("plot", {
            "runs": list(args.run_dirs), "out": str(out), "experiment": cfg.name,
            "figures": {k: str(v) for k, v in written.items()}})))
        return 0
    print("wrote " + ", ".join(map(str, written.values())))
    return 0


#: The columns of curves.csv (ltlcert.rl.train.CURVE_FIELDS) that plot_curves reads.
_NEEDED = ("step", "member", "normalized_reward")


def _read_curves(path: Path) -> list[dict[str, str]]:
    """The rows of a run's curves.csv; ConfigError naming the file when it is missing or
    lacks a column or a number the plot needs."""
    try:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            rows, header = list(reader), reader.fieldnames or []
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        why = getattr(e, "strerror", None) or e
        raise ConfigError(f"{path}: cannot read the training curves ({why}); train first "
                          f"(ltlcert train)") from e
    missing = [k for k in _NEEDED if k not in header]
    if missing:
        raise ConfigError(f"{path}: no column {', '.join(missing)}; not written by "
                          f"ltlcert train?")
    for line, row in enumerate(rows, start=2):
        try:
            float(row["step"]), int(row["member"]), float(row["normalized_reward"])
        except (TypeError, ValueError):
            raise ConfigError(f"{path}, line {line}: expected numbers in "
                              f"{', '.join(_NEEDED)}") from None
    return rows
