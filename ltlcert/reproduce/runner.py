"""Run a job graph, resumably, on a backend: in process, a process pool, or a Ray cluster.

Each job writes ``<work>/jobs/<job id>/result.json`` atomically and then ``done.json`` (with
the job's key). A job whose ``done.json`` carries its current key is finished and skipped, so
a killed reproduction started again runs only what is left; a training job that was cut off
resumes from its checkpoint (``ltlcert.rl.train(resume=True)``). A failed job leaves
``error.txt``; the jobs that depend on it are not run, every other job still is.

Backends
--------
``inline``  — one after the other in this process (``--jobs 1``; tests).
``process`` — ``concurrent.futures.ProcessPoolExecutor`` with the *spawn* start method (no
              forked torch state) and one torch thread per worker.
``ray``     — the same function as a Ray task (``num_cpus=1``) on ``ray.init(address)``:
              a local instance by default, a cluster with ``address="auto"`` or ``ray://…``.
"""

from __future__ import annotations

import json
import os
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

from ltlcert.console import bar
from ltlcert.errors import BackendError, ConfigError
from ltlcert.outputs import atomic_write_text, dumps_record
from ltlcert.reproduce.jobs import Job, topological

__all__ = ["run_jobs", "RunReport", "execute", "is_done", "load_result", "job_dir",
           "BACKENDS", "make_backend"]

BACKENDS = ("inline", "process", "ray")
_PRIORITY = {"train": 0, "audit": 1, "satisfiable": 2}   # long jobs first


def job_dir(work: Path, job_id: str) -> Path:
    return Path(work) / "jobs" / job_id


def _atomic_json(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, dumps_record(data) + "\n")


def is_done(work: Path, job: Job) -> bool:
    """Whether ``job`` finished with its current parameters."""
    try:
        marker = json.loads((job_dir(work, job.id) / "done.json").read_text())
    except (OSError, ValueError):       # also not UTF-8
        return False
    return isinstance(marker, dict) and marker.get("key") == job.key and (job_dir(work, job.id) / "result.json").exists()


def load_result(work: Path, job_id: str) -> dict[str, Any]:
    """The result of a finished job."""
    return json.loads((job_dir(work, job_id) / "result.json").read_text())


def _limit_threads() -> None:
    """One intra-op thread per worker: before torch is imported the environment decides,
    after it ``torch.set_num_threads`` (jobs that never need torch never import it)."""
    import sys

    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def execute(job_id: str, kind: str, params: dict, key: str, work: str) -> dict[str, Any]:
    """Run one job and record it (result, then done-marker). Top level: picklable."""
    from ltlcert.reproduce.tasks import JOB_KINDS

    _limit_threads()
    d = job_dir(Path(work), job_id)
    d.mkdir(parents=True, exist_ok=True)
    (d / "error.txt").unlink(missing_ok=True)
    t0 = time.perf_counter()
    try:
        result = JOB_KINDS[kind](params, Path(work))
    except BaseException:
        (d / "error.txt").write_text(traceback.format_exc())
        raise
    _atomic_json(d / "result.json", result)
    _atomic_json(d / "done.json", {"key": key, "kind": kind,
                                   "wall_s": round(time.perf_counter() - t0, 3)})
    return result


# -- backends ---------------------------------------------------------------------------------
class _Finished:
    """The (hashable) handle of a job that ran inline: its outcome."""

    def __init__(self, status: str, value: Any):
        self.status, self.value = status, value


class _Inline:
    def __init__(self, n_jobs: int, **_: Any):
        self.n_jobs = 1

    def submit(self, *args: Any) -> Any:
        try:
            return _Finished("ok", execute(*args))
        except Exception as e:  # noqa: BLE001 — recorded, dependants skipped
            return _Finished("error", e)

    def wait(self, pending: list) -> list:
        return list(pending)

    def outcome(self, handle: Any) -> tuple[str, Any]:
        return handle.status, handle.value

    def close(self) -> None:
        pass


class _Process:
    def __init__(self, n_jobs: int, **_: Any):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.n_jobs = n_jobs
        self.pool = ProcessPoolExecutor(n_jobs, mp_context=multiprocessing.get_context("spawn"),
                                        initializer=_limit_threads)

    def submit(self, *args: Any) -> Any:
        return self.pool.submit(execute, *args)

    def wait(self, pending: list) -> list:
        from concurrent.futures import FIRST_COMPLETED, wait

        return list(wait(pending, return_when=FIRST_COMPLETED).done)

    def outcome(self, handle: Any) -> tuple[str, Any]:
        e = handle.exception()
        return ("error", e) if e is not None else ("ok", handle.result())

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class _Ray:
    def __init__(self, n_jobs: int, address: str | None = None, **_: Any):
        try:
            import ray
        except ImportError as e:
            raise ConfigError("--backend ray needs Ray: pip install 'ltlcert[ray]'") from e
        self.ray, self.n_jobs, self.started = ray, n_jobs, False
        if not ray.is_initialized():
            local = address is None
            # No runtime_env: execute() limits the threads itself, and a runtime
            # environment would add an agent round trip to every worker start.
            try:
                ray.init(address=address, num_cpus=n_jobs if local else None,
                         include_dashboard=False, log_to_driver=False)
            except Exception as e:  # noqa: BLE001 — Ray raises many types; one line for all
                raise BackendError(f"--backend ray: Ray could not start "
                                   f"({'a local instance' if local else address}): "
                                   f"{_first_line(e)}") from None
            self.started = True
        self.remote = ray.remote(num_cpus=1, max_retries=0)(execute)

    def submit(self, *args: Any) -> Any:
        return self.remote.remote(*args)

    def wait(self, pending: list) -> list:
        done, _ = self.ray.wait(list(pending), num_returns=1)
        return done

    def outcome(self, handle: Any) -> tuple[str, Any]:
        try:
            return ("ok", self.ray.get(handle))
        except Exception as e:  # noqa: BLE001 — RayTaskError wraps the job's exception
            return ("error", e)

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


def _first_line(e: BaseException) -> str:
    lines = [line for line in str(e).splitlines() if line.strip()]
    return f"{type(e).__name__}: {lines[0].strip() if lines else ''}"


def make_backend(name: str, n_jobs: int, address: str | None = None):
    """A backend object (see the module docstring); ``n_jobs`` ≥ 1 workers."""
    if name not in BACKENDS:
        raise ConfigError(f"--backend must be one of {', '.join(BACKENDS)}, got {name!r}")
    if n_jobs < 1:
        raise ConfigError(f"--jobs must be ≥ 1, got {n_jobs}")
    return {"inline": _Inline, "process": _Process, "ray": _Ray}[name](n_jobs, address=address)


# -- scheduling -------------------------------------------------------------------------------
def _work_units(job: Job) -> float:
    """What a job's duration scales with: env steps × seeds for training, 1 otherwise."""
    if job.kind == "train":
        return float(job.params.get("steps", 1)) * float(job.params.get("n_seeds", 1))
    return 1.0


class _Eta:
    """Jobs done / total and the time left, from the seconds per work unit of the jobs of
    each kind that have finished (their done-markers' wall time, and this run's)."""

    def __init__(self, work: Path, order: Sequence[Job], finished: set[str], n_jobs: int):
        self.total, self.finished, self.n_jobs = len(order), finished, n_jobs
        self.rate: dict[str, list[float]] = {}
        for j in order:
            if j.id in finished:
                try:
                    wall = json.loads((job_dir(work, j.id) / "done.json").read_text())["wall_s"]
                except (OSError, ValueError, KeyError, TypeError):
                    continue
                self.learn(j, float(wall))

    def learn(self, job: Job, seconds: float) -> None:
        if seconds > 0:
            self.rate.setdefault(job.kind, []).append(seconds / _work_units(job))

    def _seconds(self, job: Job) -> float | None:
        r = self.rate.get(job.kind)
        return None if not r else sum(r) / len(r) * _work_units(job)

    def line(self, todo: Sequence[Job], running, started: Mapping[str, float]) -> str:
        left = self.left(todo, running, started)
        return f"{len(self.finished)}/{self.total} done" + (f", {left}" if left else "")

    def left(self, todo: Sequence[Job], running, started: Mapping[str, float]) -> str:
        """``~1h20m left`` (``+ k job(s) of a kind not timed yet``), or "" when no job of
        what remains has been timed."""
        now, left, unknown = time.perf_counter(), 0.0, 0
        for j in [*todo, *running]:
            s = self._seconds(j)
            if s is None:
                unknown += 1
            else:
                left += max(s - (now - started[j.id]), 0.0) if j.id in started else s
        if not left and unknown:
            return ""
        return f"~{_duration(left / self.n_jobs)} left" + (
            f" + {unknown} job(s) of a kind not timed yet" if unknown else "")


def _duration(seconds: float) -> str:
    m = int(round(seconds / 60))
    return f"{m // 60}h{m % 60:02d}m" if m >= 60 else f"{max(m, 0)} min"


@dataclass
class RunReport:
    """Which jobs ran now, were already done, failed (id → message) or could not run;
    ``written``: the report files written afterwards (``pipeline.reproduce``)."""

    ran: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    blocked: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    written: list[Path] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return not self.failed and not self.blocked


def run_jobs(jobs: Sequence[Job], work: str | os.PathLike, *, backend: str = "inline",
             n_jobs: int = 1, address: str | None = None, limit: int | None = None,
             log: Callable[[str], None] | None = None) -> RunReport:
    """Run every unfinished job of ``jobs`` (dependencies first, up to ``n_jobs`` at once).

    ``limit`` stops after that many jobs have run (what a kill does; tests use it). Jobs
    whose dependencies failed are reported as blocked.
    """
    work = Path(work)
    order = topological(list(jobs))
    rank = {j.id: (_PRIORITY.get(j.kind, 3), i) for i, j in enumerate(order)}
    rep, t0, log = RunReport(), time.perf_counter(), log or (lambda _: None)
    finished = {j.id for j in order if is_done(work, j)}
    rep.skipped = [j.id for j in order if j.id in finished]
    todo = [j for j in order if j.id not in finished]
    if not todo:
        return rep
    be = make_backend(backend, n_jobs, address)
    running: dict[Any, Job] = {}
    started: dict[str, float] = {}
    budget = len(todo) if limit is None else int(limit)
    eta = _Eta(work, order, finished, be.n_jobs)
    # The bar's ETA is _Eta's (seconds per step of the finished jobs of each kind), not
    # tqdm's jobs per second: one training job takes as long as hundreds of evaluations.
    jobs_bar = bar(len(order), desc="reproduce", unit="job", initial=len(finished),
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} jobs "
                              "[{elapsed}{postfix}]")
    try:
        while todo or running:
            failed_ids = set(rep.failed) | set(rep.blocked)
            for j in [j for j in todo if any(d in failed_ids for d in j.deps)]:
                rep.blocked.append(j.id)
                todo.remove(j)
            ready = sorted((j for j in todo if all(d in finished for d in j.deps)),
                           key=lambda j: rank[j.id])
            while ready and len(running) < be.n_jobs and budget > 0:
                j = ready.pop(0)
                todo.remove(j)
                budget -= 1
                started[j.id] = time.perf_counter()
                # Logged before the submit: the inline backend runs the job inside it.
                log(f"start  {j.id}  ({eta.line(todo, [*running.values(), j], started)})")
                running[be.submit(j.id, j.kind, dict(j.params), j.key, str(work))] = j
            if not running:
                break
            for h in be.wait(list(running)):
                j = running.pop(h)
                status, value = be.outcome(h)
                if status == "ok":
                    finished.add(j.id)
                    rep.ran.append(j.id)
                    eta.learn(j, time.perf_counter() - started[j.id])
                    log(f"done   {j.id}  ({eta.line(todo, running.values(), started)})")
                else:
                    rep.failed[j.id] = f"{type(value).__name__}: {value}"
                    log(f"FAILED {j.id}: {rep.failed[j.id]}")
                jobs_bar.update(1)
                left = eta.left(todo, running.values(), started)
                jobs_bar.set_postfix_str(", ".join(
                    x for x in (left, f"{len(rep.failed)} failed" if rep.failed else "") if x))
    finally:
        jobs_bar.close()
        be.close()
    rep.blocked += [j.id for j in todo if j.id not in rep.blocked and limit is None]
    rep.wall_s = round(time.perf_counter() - t0, 2)
    return rep
