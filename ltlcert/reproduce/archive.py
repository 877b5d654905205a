"""The committed evidence of a reproduction: what a fresh clone re-checks it from.

A reproduction's work directory (``runs/reproduce``) holds hundreds of megabytes of
checkpoints and is never committed. Its *archive* (``experiments/results/archive`` for the
default ``--out``) holds what the report was computed from and what is needed to re-check it:

* ``jobs/<job id>/result.json`` and ``done.json`` — every finished job's result and key (the
  evaluation records per state: success, first accepting step, trapped, final automaton
  state; the satisfiable masks; the audits; the training jobs' provenance), written in the
  record layout (:func:`ltlcert.outputs.dumps_record`, lists on one line);
* ``runs/<run>/`` per training run — ``policy.npz`` and ``config.json``
  (:mod:`ltlcert.rl.policy`: final actor and critic of every seed), ``progress.csv`` (success
  from q_0 during training), ``learning.csv`` (the binned q_0 reward curve,
  :mod:`ltlcert.rl.curves`) and ``diagnostics.csv`` thinned to every
  :data:`DIAGNOSTICS_STRIDE` steps, and ``stages.csv`` (training successes by start state,
  :func:`ltlcert.rl.curves.stage_success_bins`).

:func:`export_archive` writes it after a reproduction; :func:`import_archive` lays it into an
empty work directory before one, so that ``ltlcert reproduce --report-only`` on a fresh clone
rebuilds the committed report from it, and evaluation jobs can re-run from the committed
policies (``ltlcert.rl.train.load_agent`` reads a policy directory). Both skip what is already
in place, and copy only from archive to work or back, never elsewhere.

A training run is exported from its *final* checkpoint only: where a finished job came from
the archive while its run is being retrained in the work directory, the checkpoint there is
short of the run's steps and nothing of it is exported. Whether the archived policy is that
checkpoint's is decided by comparing the arrays (:func:`ltlcert.rl.policy.is_exported`); the
run's config.json is the same at every checkpoint.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Container, Sequence

from ltlcert.outputs import atomic_file, atomic_write_text, dumps_record
from ltlcert.reproduce.jobs import Job
from ltlcert.reproduce.runner import job_dir

__all__ = ["export_archive", "export_run", "import_archive", "DIAGNOSTICS_STRIDE",
           "ARCHIVE_NAME"]

ARCHIVE_NAME = "archive"
#: Steps between two committed rows of diagnostics.csv (the run directory has every 1,000).
DIAGNOSTICS_STRIDE = 10_000
_JOB_FILES = ("result.json", "done.json")
_RUN_FILES = ("config.json", "policy.npz", "progress.csv", "learning.csv", "diagnostics.csv",
              "stages.csv")


def _write_if_changed(dst: Path, data: bytes) -> bool:
    """Write ``data`` to ``dst`` atomically unless ``dst`` holds it already; whether it wrote."""
    if dst.exists() and dst.read_bytes() == data:
        return False
    dst.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(dst) as tmp:
        tmp.write_bytes(data)
    return True


def _copy_if_changed(src: Path, dst: Path) -> bool:
    return _write_if_changed(dst, src.read_bytes())


def _export_record(src: Path, dst: Path) -> bool:
    """Write the job file ``src`` to ``dst`` in the record layout (work directories of older
    versions hold ``indent=1``) unless ``dst`` already holds it; whether it wrote."""
    return _write_if_changed(dst, (dumps_record(json.loads(src.read_text())) + "\n").encode())


def export_archive(jobs: Sequence[Job], work: Path, archive: Path,
                   done: Container[str]) -> list[Path]:
    """Copy the finished jobs (ids in ``done``) of ``work`` into ``archive``, with the
    committable files of their training runs; returns the paths written."""
    work, archive = Path(work), Path(archive)
    written: list[Path] = []
    for j in jobs:
        if j.id not in done:
            continue
        for name in _JOB_FILES:
            dst = job_dir(archive, j.id) / name
            if _export_record(job_dir(work, j.id) / name, dst):
                written.append(dst)
        if j.kind == "train":
            written += _export_run(work / "runs" / j.params["run"],
                                   archive / "runs" / j.params["run"], j)
    return written


def _export_run(src: Path, dst: Path, job: Job) -> list[Path]:
    from ltlcert.config import build_task
    from ltlcert.reproduce.tasks import config_of

    return export_run(src, dst, build_task(config_of(job.params["config"])).ldba)


def export_run(src: Path, dst: Path, ldba) -> list[Path]:
    """Export the committable files of the finished training run ``src`` (with automaton
    ``ldba``) to ``dst``: learning, progress, strided diagnostics, stages and the policy;
    nothing while its checkpoint is short of its steps. Returns the paths written."""
    from ltlcert.rl.curves import LEARNING_FIELDS, q0_reward_bins, read_csv_rows
    from ltlcert.rl.policy import export_policy, is_exported
    from ltlcert.rl.train import checkpoint_steps, load_agent

    src, dst = Path(src), Path(dst)
    if not (src / "checkpoint.pt").exists():      # imported from the archive: nothing new
        return []
    meta = json.loads((src / "config.json").read_text())
    steps, seed = int(meta["steps"]), int(meta["seed"])
    if checkpoint_steps(src) < steps:
        # A retrain of a run whose finished job came from the archive (its done-marker was
        # imported) is still under way: its checkpoint is not the result. Keep the archive's.
        return []
    agent, meta = load_agent(src)
    if is_exported(agent, meta, dst):
        if (dst / "stages.csv").exists():
            return []
        # exported before stages.csv existed: add it, leave the rest as committed
        _write_stages(read_csv_rows(src / "curves.csv"), meta, ldba.n_states, dst)
        return [dst / "stages.csv"]
    q0 = ldba.initial
    curves = read_csv_rows(src / "curves.csv")
    lines = [",".join(LEARNING_FIELDS)]
    for k in range(int(meta["n_seeds"])):
        b = q0_reward_bins(curves, k, q0, steps)
        for end, n, v in zip(b["bin_end"], b["episodes"], b["normalized_reward"]):
            lines.append(f"{k},{seed + k},{end},{n},{'' if v is None else repr(v)}")
    dst.mkdir(parents=True, exist_ok=True)
    atomic_write_text(dst / "learning.csv", "\n".join(lines) + "\n")
    shutil.copyfile(src / "progress.csv", dst / "progress.csv")
    diag = (src / "diagnostics.csv").read_text().splitlines()
    keep = [diag[0]] + [r for r in diag[1:] if int(r.split(",", 1)[0]) % DIAGNOSTICS_STRIDE == 0]
    atomic_write_text(dst / "diagnostics.csv", "\n".join(keep) + "\n")
    _write_stages(curves, meta, ldba.n_states, dst)
    export_policy(agent, meta, dst)      # last: its config.json says the export is complete
    return [dst / name for name in _RUN_FILES]


def _write_stages(curves: list[dict[str, str]], meta: dict, n_q: int, dst: Path) -> None:
    from ltlcert.rl.curves import STAGE_FIELDS, stage_success_bins

    steps, seed = int(meta["steps"]), int(meta["seed"])
    lines = [",".join(STAGE_FIELDS)]
    for k in range(int(meta["n_seeds"])):
        b = stage_success_bins(curves, k, n_q, steps)
        for q in range(n_q):
            for j, end in enumerate(b["bin_end"]):
                lines.append(f"{k},{seed + k},{q},{end},{b['episodes'][q, j]},"
                             f"{b['successes'][q, j]}")
    atomic_write_text(dst / "stages.csv", "\n".join(lines) + "\n")


def import_archive(archive: Path, work: Path) -> int:
    """Lay the archive's jobs and runs into ``work`` where ``work`` has none of its own;
    returns the number of jobs imported."""
    archive, work = Path(archive), Path(work)
    if not (archive / "jobs").is_dir():
        return 0
    n = 0
    for marker in sorted((archive / "jobs").rglob("done.json")):
        rel = marker.parent.relative_to(archive / "jobs")
        target = work / "jobs" / rel
        if (target / "done.json").exists():
            continue
        for name in _JOB_FILES:
            _copy_if_changed(marker.parent / name, target / name)
        n += 1
    for run in sorted(p for p in (archive / "runs").glob("*") if p.is_dir()):
        target = work / "runs" / run.name
        if not (target / "config.json").exists():
            for f in run.iterdir():
                _copy_if_changed(f, target / f.name)
    return n
