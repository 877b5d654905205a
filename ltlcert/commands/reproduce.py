"""``ltlcert reproduce``: the paper's Tables 1–3 and Figures 1–3 with error bars, one command.

Examples
--------
``ltlcert reproduce --quick``                      (minutes; labelled QUICK RUN; runs/quick)
``ltlcert reproduce --seeds 3 --jobs 2``           (the full budget → experiments/results)
``ltlcert reproduce --configs example1 --steps 30000 --seeds 1 --jobs 1``
``ltlcert reproduce --backend ray --ray-address auto``

Killed and started again with the same arguments, it skips every finished job and resumes
the training runs from their checkpoints.

The plan (configs, seeds, steps, seed groups, flushed groups, overrides) is read from
``OUT/plan.toml`` when that file exists (``--plan FILE`` names another, ``--plan none`` reads
none); options given on the command line win over the file. So plain
``ltlcert reproduce --report-only`` rewrites the committed report from the committed plan.

Progress goes to stderr: a line as each job starts and ends (jobs done, time left), and a bar
where stderr is a terminal, whose ETA is estimated from the seconds per step of the jobs of
each kind that finished (those in the work directory's done-markers included).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
from pathlib import Path

from ltlcert.console import get_logger
from ltlcert.errors import ConfigError

__all__ = ["register", "run", "plan_from_args", "command_line"]

log = get_logger(__name__)

OPTIONAL_KINDS = ("audit", "crossval")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "reproduce", help="train, evaluate and audit both methods on the paper's configs; "
                          "write tables, figures and summary.json",
        description="Reproduce the paper's experiments: train the standard method (fixed "
                    "q_0, the paper's episode lengths) and ours (uniform q_init) on every "
                    "config for N seeds, evaluate them on the same 30 initial states and on a "
                    "large set, compute the satisfiable states on the abstraction, and write "
                    "Markdown tables, PNG figures and summary.json. Resumable.",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__.split(
            "Examples\n--------\n")[1])
    p.add_argument("--quick", action="store_true",
                   help="reduced budget (1 seed, 3000 steps, small networks, 200 large-set "
                        "states, 20x20x12 grid): minutes, labelled QUICK RUN, into runs/quick")
    p.add_argument("--seeds", type=int, default=None, metavar="N",
                   help="seeds per method and config (3; quick: 1)")
    p.add_argument("--batch-seeds", nargs="+", default=None, metavar="K|CFG=K",
                   help="train K seeds as one batched run (one process, more env-steps/s per "
                        "core); CFG=K sets it for one config, e.g. 3 example1=2, and "
                        "CFG=K1+K2+... gives the sizes of its groups, e.g. example1=1+2+3 (1)")
    p.add_argument("--seed0", type=int, default=0, metavar="S", help="first seed (0)")
    p.add_argument("--steps", type=int, default=None, metavar="N",
                   help="training steps per run (the config's: 1000000; quick: 3000)")
    p.add_argument("--jobs", type=int, default=None, metavar="J",
                   help="jobs run at once (CPU count); 1 runs them in this process")
    p.add_argument("--backend", choices=("process", "ray"), default="process",
                   help="process pool (spawn) or a Ray cluster (process)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="Ray cluster address (default: start a local instance)")
    p.add_argument("--configs", nargs="+", default=None, metavar="CFG",
                   help="config stems or paths (the paper's four)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="report directory (experiments/results; quick: runs/quick)")
    p.add_argument("--work", default=None, metavar="DIR",
                   help="jobs and training runs (runs/reproduce; quick: runs/quick/work)")
    p.add_argument("--archive", default=None, metavar="DIR",
                   help="the committed evidence: finished jobs, policies and records, read "
                        "before the run where the work dir lacks them and updated after it "
                        "(OUT/archive)")
    p.add_argument("--n-eval", type=int, default=None, metavar="N",
                   help="fixed initial states of the paper's measure (config: 30)")
    p.add_argument("--n-large", type=int, default=None, metavar="N",
                   help="states of the large evaluation set (1000; quick: 200)")
    p.add_argument("--horizon", type=int, default=None, metavar="T",
                   help="evaluation horizon (config: 600)")
    p.add_argument("--grid", default=None, metavar="NXxNYxNT",
                   help="abstraction grid (40x40x24; quick: 20x20x12)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value for every run: a bare key is a [ddpg] key "
                        "(--set hidden=[256,256]), a dotted one any experiment key "
                        "(--set reward.kind=potential --set episode.on_regress=ignore)")
    p.add_argument("--flush-group", action="append", default=[], metavar="CFG/METHOD/sA-B",
                   help="train this group of seeds with ddpg.flush_denormals = true (repeatable; "
                        "e.g. example1/uniform/s3-5): the only setting that may differ among a "
                        "(config, method)'s seeds; the report lists such groups")
    p.add_argument("--no-audit", action="store_true", help="skip the theorem audit")
    p.add_argument("--no-crossval", action="store_true", help="skip the cross-validation")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: write the tables, figures and summary.json from the "
                        "jobs that have finished (the others are listed as not run)")
    p.add_argument("--only", action="append", default=None, metavar="GLOB",
                   help="run only the jobs whose id matches GLOB (repeatable; e.g. "
                        "'evaluate/example1/*'), and the unfinished jobs they depend on; the "
                        "report still covers the whole plan")
    p.add_argument("--plan", default=None, metavar="FILE",
                   help="TOML file of plan options (keys: the long option names: seeds, steps, "
                        "batch-seeds, flush-group, set, configs, ...); 'none' reads none "
                        "(OUT/plan.toml if it exists; quick: none)")
    p.add_argument("--allow-partial", action="store_true",
                   help="with --report-only, exit 0 even if jobs of the plan have not finished")
    p.add_argument("--dry-run", action="store_true",
                   help="print the job graph (and which jobs are done) and exit")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (ltlcert.reproduce_result/1): every job's "
                        "state, the files written and the summary; progress stays on stderr")
    p.set_defaults(func=run)


#: The options a plan file may set (argparse dest names), and whether each is a list.
PLAN_KEYS = {"seeds": False, "batch_seeds": True, "seed0": False, "steps": False,
             "configs": True, "n_eval": False, "n_large": False, "horizon": False,
             "grid": False, "set": True, "flush_group": True, "no_audit": False,
             "no_crossval": False, "allow_partial": False}


def read_plan_file(path: Path) -> dict:
    """The options of a plan file, checked against :data:`PLAN_KEYS` (``ConfigError`` naming
    the file and the key)."""
    import tomllib

    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"cannot read plan {path}: {exc}") from None
    out = {}
    for key, value in data.items():
        dest = key.replace("-", "_")
        if dest not in PLAN_KEYS:
            raise ConfigError(f"{path}: unknown plan key {key!r}; known: "
                              f"{', '.join(k.replace('_', '-') for k in PLAN_KEYS)}")
        if PLAN_KEYS[dest]:
            if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
                raise ConfigError(f"{path}: {key} must be a list of strings, got {value!r}")
        elif not isinstance(value, (bool, int, str)) or (
                isinstance(value, bool) != (dest.startswith("no_") or dest == "allow_partial")):
            raise ConfigError(f"{path}: {key} has a bad value {value!r}")
        out[dest] = value
    return out


def apply_plan_file(args: argparse.Namespace) -> Path | None:
    """Fill the plan options that the command line left at their defaults from the plan file
    (``--plan``, else ``OUT/plan.toml`` where it exists, none for ``--quick``); returns the
    file read, if any."""
    if args.plan == "none" or (args.plan is None and args.quick):
        return None
    if args.plan is not None:
        path = Path(args.plan)
        if not path.is_file():
            raise ConfigError(f"--plan {args.plan}: no such file")
    else:
        path = Path(args.out or "experiments/results") / "plan.toml"
        if not path.is_file():
            return None
    for dest, value in read_plan_file(path).items():
        if getattr(args, dest) in (None, False, []):
            setattr(args, dest, str(value) if dest == "grid" else value)
    return path


def plan_from_args(args: argparse.Namespace):
    """The :class:`~ltlcert.reproduce.Plan` of parsed arguments."""
    from ltlcert.abstraction.grid import parse_grid
    from ltlcert.config import parse_override
    from ltlcert.reproduce.jobs import PAPER_CONFIGS, Plan, quick_plan

    ddpg, overrides = {}, {}
    for text in args.set:
        k, v = parse_override(text)
        if "." in k and not k.startswith("ddpg."):
            overrides[k] = v
        else:
            ddpg[k.removeprefix("ddpg.")] = v
    grid = None
    if args.grid:
        g = parse_grid(args.grid)
        grid = (g.nx, g.ny, g.nt)
    common = dict(configs=tuple(args.configs or PAPER_CONFIGS), seeds=args.seeds,
                  steps=args.steps, seed0=args.seed0, n_eval=args.n_eval,
                  n_tight=args.n_large, horizon=args.horizon, grid=grid,
                  audit=not args.no_audit, crossval=not args.no_crossval,
                  overrides=overrides or None,
                  flushed_groups=tuple(args.flush_group) or None)
    common.update(_batching(args.batch_seeds or []))
    if args.quick:
        plan = quick_plan(**common)
        return plan if not ddpg else Plan(**{**plan.__dict__, "ddpg": {**plan.ddpg, **ddpg}})
    return Plan(**{k: v for k, v in common.items() if v is not None}, ddpg=ddpg)


def _batching(items: list[str]) -> dict:
    """``--batch-seeds`` items (``K`` or ``CFG=K``) as Plan fields."""
    out: dict = {}
    for item in items:
        name, sep, value = item.rpartition("=")
        try:
            sizes = tuple(int(v) for v in value.split("+"))
        except ValueError:
            raise ConfigError(f"--batch-seeds {item!r}: expected K, CFG=K or CFG=K1+K2+… "
                              f"with integers") from None
        k = sizes if len(sizes) > 1 else sizes[0]
        if sep:
            out.setdefault("batch_by_config", {})[Path(name).stem] = k
        else:
            out["batch_seeds"] = k
    return out


def command_line(args: argparse.Namespace) -> str:
    """The command that reproduces this run (its non-default options, canonical order)."""
    parts = ["ltlcert reproduce"]
    for flag in ("quick", "no_audit", "no_crossval", "no_figures", "report_only"):
        if getattr(args, flag):
            parts.append("--" + flag.replace("_", "-"))
    for name in ("seeds", "seed0", "steps", "jobs", "backend", "ray_address", "out", "work",
                 "archive", "n_eval", "n_large", "horizon", "grid"):
        value = getattr(args, name)
        if name in ("out", "work", "archive") and value is not None:
            value = _portable_path(value)
        if value is not None and not (name == "seed0" and value == 0) and not (
                name == "backend" and value == "process"):
            parts.append(f"--{name.replace('_', '-')} {shlex.quote(str(value))}")
    if args.batch_seeds:
        parts.append("--batch-seeds " + " ".join(map(shlex.quote, args.batch_seeds)))
    if args.configs:
        parts.append("--configs " + " ".join(map(shlex.quote, args.configs)))
    parts += [f"--set {shlex.quote(s)}" for s in args.set]
    parts += [f"--flush-group {shlex.quote(g)}" for g in args.flush_group]
    return " ".join(parts)


def _portable_path(path: str) -> str | None:
    """``path`` as the recorded command names it: relative to the working directory when it
    lies below it, and left out (None) when it is elsewhere on this machine: a directory of
    one machine reproduces nothing on another, and the results do not depend on it."""
    p = Path(path)
    if not p.is_absolute():
        return path
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return None


def run(args: argparse.Namespace) -> int:
    from ltlcert.outputs import locked_dir, output_dir, remove_temp_files
    from ltlcert.reproduce.archive import ARCHIVE_NAME
    from ltlcert.reproduce.jobs import build_jobs
    from ltlcert.reproduce.pipeline import reproduce
    from ltlcert.reproduce.report import console_table
    from ltlcert.reproduce.runner import is_done

    plan_file = apply_plan_file(args)
    plan = plan_from_args(args)
    # A file where a directory belongs would fail every job on its own: refuse it up front
    # (a dry run only looks, so it creates nothing).
    create = not args.dry_run
    out = output_dir(args.out or ("runs/quick" if plan.quick else "experiments/results"),
                     "--out", create)
    work = output_dir(args.work or ("runs/quick/work" if plan.quick else "runs/reproduce"),
                      "--work", create)
    if args.jobs is not None and args.jobs < 1:   # only an absent --jobs means "CPU count"
        raise ConfigError(f"--jobs must be ≥ 1, got {args.jobs}")
    n_jobs = args.jobs or os.cpu_count() or 1
    archive = Path(args.archive) if args.archive else out / ARCHIVE_NAME
    if args.dry_run:
        jobs = [(j, "done" if is_done(work, j) or is_done(archive, j) else "todo")
                for j in build_jobs(plan)]
        if args.json:
            _print_json({"dry_run": True, "quick": plan.quick, "out": str(out),
                         "work": str(work), "archive": str(archive),
                         "jobs": [{"id": j.id, "kind": j.kind, "deps": list(j.deps),
                                   "state": state} for j, state in jobs]})
            return 0
        for j, mark in jobs:
            print(f"{mark}  {j.id}" + (f"  (after {', '.join(j.deps)})" if j.deps else ""))
        return 0
    # One reproduction per work (and report) directory: a second one is refused. Holding
    # the lock, the temp files that a killed run's jobs left under work/jobs are removed
    # (each training run's directory has its own lock, taken by train).
    with locked_dir(work, "--work"), locked_dir(out, "--out"):
        if plan.quick:
            log.warning("QUICK RUN — reduced budget, not the paper's numbers")
        if plan_file is not None:
            log.info("plan: %s", plan_file)
        remove_temp_files(work / "jobs", recursive=True)
        summary, rep = reproduce(plan, out, work, backend=args.backend, n_jobs=n_jobs,
                                 address=args.ray_address, figures=not args.no_figures,
                                 command=command_line(args), log=log.info,
                                 report_only=args.report_only, archive=archive,
                                 only=args.only)
    into_archive = [p for p in rep.written if archive in p.parents]
    # The audit and the cross-validation are extras of the report: their failures are
    # reported but only a missing training, evaluation or abstraction fails the run.
    core = [j for j in [*rep.failed, *rep.blocked] if j.split("/")[0] not in OPTIONAL_KINDS]
    partial = bool(args.report_only and rep.blocked)
    if partial:
        log.warning("report only: %d job(s) of the plan not finished, left out of the "
                    "tables: %s", len(rep.blocked), ", ".join(rep.blocked))
        if not args.allow_partial:
            log.error("the report is partial (--allow-partial accepts that)")
    code = (1 if partial and not args.allow_partial else 0) if args.report_only else (
        1 if core else 0)
    if args.json:
        from ltlcert.outputs import finite_json, with_schema

        states = {**{j: "ran" for j in rep.ran}, **{j: "skipped" for j in rep.skipped},
                  **{j: "failed" for j in rep.failed}, **{j: "blocked" for j in rep.blocked}}
        _print_json({
            "dry_run": False, "quick": plan.quick, "report_only": bool(args.report_only),
            "partial": partial, "exit_status": code, "command": command_line(args),
            "out": str(out), "work": str(work), "archive": str(archive),
            "jobs": [{"id": j.id, "kind": j.kind, "deps": list(j.deps),
                      "state": states.get(j.id, "not selected"),
                      **({"error": rep.failed[j.id]} if j.id in rep.failed else {})}
                     for j in build_jobs(plan)],
            "wall_s": rep.wall_s,
            "written": [str(p) for p in rep.written if p not in into_archive],
            "archive_written": [str(p) for p in into_archive],
            "summary": with_schema("summary", finite_json(summary))})
        return code
    label = None if not summary else next(iter(next(iter(summary.values())).values())
                                          ).get("label")
    print(console_table(summary, label))
    print(f"\njobs: {len(rep.ran)} ran, {len(rep.skipped)} already done, "
          f"{len(rep.failed)} failed, {len(rep.blocked)} blocked ({rep.wall_s:.0f} s)")
    for jid, msg in rep.failed.items():
        print(f"  FAILED {jid}: {msg}  (see {work / 'jobs' / jid / 'error.txt'})")
    written = ", ".join(p.name for p in rep.written if p not in into_archive) or \
        "nothing (no run evaluated yet)"
    print(f"wrote into {out}: {written} (work dir: {work})")
    if into_archive:
        print(f"archive {archive}: {len(into_archive)} file(s) added or updated")
    return code


def _print_json(data: dict) -> None:
    from ltlcert.outputs import finite_json, with_schema

    print(json.dumps(finite_json(with_schema("reproduce_result", data)), allow_nan=False))
