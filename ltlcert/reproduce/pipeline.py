"""``reproduce(plan, ...)``: build the job graph, run it (resumably), write the report."""

from __future__ import annotations

import fnmatch
import os
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

from ltlcert.errors import ConfigError
from ltlcert.reproduce.archive import ARCHIVE_NAME, export_archive, import_archive
from ltlcert.reproduce.jobs import Job, Plan, build_jobs
from ltlcert.reproduce.report import (finished_evaluations, finished_ids, run_label,
                                      write_report)
from ltlcert.reproduce.runner import RunReport, run_jobs

__all__ = ["reproduce", "run_meta", "select_jobs"]


def run_meta(plan: Plan, command: str | None = None) -> dict[str, Any]:
    """What every output of a reproduction records: command, commit, versions, budget."""
    import scipy

    from ltlcert.outputs import run_metadata

    rm = run_metadata()
    steps = plan.steps or 1_000_000
    return {"command": command or " ".join(["ltlcert"] + sys.argv[1:]),
            "git_commit": rm["git_commit"], "git_dirty": rm["git_dirty"], "quick": plan.quick,
            "label": run_label(plan.quick, steps, plan.seeds, len(plan.configs)),
            "versions": {**rm["versions"], "scipy": scipy.__version__},
            "platform": rm["platform"],
            "plan": {"configs": list(plan.configs), "seeds": plan.seeds, "steps": plan.steps,
                     "seed0": plan.seed0, "n_eval": plan.n_eval, "n_tight": plan.n_tight,
                     "horizon": plan.horizon, "grid": list(plan.grid), "ddpg": dict(plan.ddpg),
                     "audit": plan.audit, "crossval": plan.crossval,
                     "batch_seeds": {Path(c).stem: plan.batch_for(Path(c).stem)
                                     for c in plan.configs},
                     **({"overrides": dict(plan.overrides)} if plan.overrides else {})}}


def _finished_label(plan: Plan, jobs, done) -> str | None:
    """The budget label of what has *finished* (job ids in ``done``): the fewest evaluated
    seeds of any (config, method) and the configs with results, so that a report of an
    incomplete plan (a failure, ``--report-only``) never reads as the paper's full budget."""
    count = {pair: len(evals) for pair, evals in finished_evaluations(jobs, done).items()}
    seeds = min(count.values(), default=0)
    configs = len({stem for (stem, _), n in count.items() if n})
    return run_label(plan.quick, plan.steps or 1_000_000, seeds, configs)


def select_jobs(jobs: Sequence[Job], patterns: Sequence[str]) -> list[Job]:
    """The jobs whose id matches one of the glob ``patterns``, with every job they depend
    on (transitively; finished ones are skipped by the runner), in the graph's order.
    ConfigError if a pattern matches no job, naming it."""
    by_id = {j.id: j for j in jobs}
    for pat in patterns:
        if not any(fnmatch.fnmatchcase(j.id, pat) for j in jobs):
            raise ConfigError(f"--only {pat!r} matches no job of the plan (ids look like "
                              f"{jobs[0].id if jobs else 'train/example1/uniform/s0'!r}; "
                              "see --dry-run)")
    keep = {j.id for j in jobs if any(fnmatch.fnmatchcase(j.id, p) for p in patterns)}
    todo = list(keep)
    while todo:
        for dep in by_id[todo.pop()].deps:
            if dep not in keep:
                keep.add(dep)
                todo.append(dep)
    return [j for j in jobs if j.id in keep]


def reproduce(plan: Plan, out: str | os.PathLike, work: str | os.PathLike, *,
              backend: str = "process", n_jobs: int = 1, address: str | None = None,
              limit: int | None = None, command: str | None = None, figures: bool = True,
              log: Callable[[str], None] | None = None, report_only: bool = False,
              archive: str | os.PathLike | None = None, only: Sequence[str] | None = None
              ) -> tuple[dict[str, Any], RunReport]:
    """Run the reproduction of ``plan`` and write its report into ``out``.

    Jobs and training runs live in ``work`` (checkpoints: not for committing); finished jobs
    there are skipped. ``n_jobs == 1`` runs the jobs in this process. Returns the summary
    (``summary.json``) and the :class:`RunReport` of this invocation. ``report_only`` runs
    nothing and reports the finished jobs (the unfinished ones are listed as blocked).

    ``archive`` (default ``out/archive``) is the committed evidence
    (:mod:`ltlcert.reproduce.archive`): its finished jobs are laid into ``work`` first where
    ``work`` has none of its own, and every finished job is exported to it afterwards.

    ``only`` (glob patterns of job ids) restricts what runs to the matching jobs and their
    dependencies (:func:`select_jobs`); the report covers the whole plan either way.
    """
    jobs = build_jobs(plan)
    meta = run_meta(plan, command)   # the commit the run started from
    be = "inline" if n_jobs == 1 and backend == "process" else backend
    archive = Path(out) / ARCHIVE_NAME if archive is None else Path(archive)
    imported = import_archive(archive, Path(work), {j.id: j.key for j in jobs})
    if imported and log is not None:
        log(f"{imported} finished job(s) taken from {archive}")
    if not report_only:
        todo = jobs if only is None else select_jobs(jobs, only)
        rep = run_jobs(todo, Path(work), backend=be, n_jobs=n_jobs, address=address,
                       limit=limit, log=log)
    done = finished_ids(jobs, work)       # the markers are read once, here
    if report_only:
        rep = RunReport(skipped=[j.id for j in jobs if j.id in done],
                        blocked=[j.id for j in jobs if j.id not in done])
    meta["report_only"] = report_only
    meta["label"] = _finished_label(plan, jobs, done)
    meta["jobs"] = {"total": len(jobs), "ran": len(rep.ran), "skipped": len(rep.skipped),
                    "failed": rep.failed, "blocked": rep.blocked}
    summary = write_report(jobs, Path(work), Path(out), meta, figures=figures,
                           written=rep.written, done=done)
    rep.written += export_archive(jobs, Path(work), archive, done)
    return summary, rep
