"""Re-check a committed reproduction: simulate its committed policies again and compare.

:func:`recheck` walks the evaluation records of an archive (:mod:`ltlcert.reproduce.archive`),
loads each record's committed policy, evaluates that seed on the record's initial states with
the record's horizon, and compares every state's outcome (success, first accepting step,
trapped, final automaton state) with the committed one. A difference is an
:class:`~ltlcert.errors.ArchiveMismatchError`: the committed numbers would not be what the
committed policies do. ``make demo`` runs it on the 30 states of every config.

Bit-for-bit equality is a claim about one instruction set: torch's float32 kernels round
differently on different CPUs (the committed records were made on Intel Xeons and on AMD
EPYCs), and a closed loop of 600 steps can turn a last-bit difference into a different first
accepting step. So a record is held to equality only where this machine's CPU model is the
one its run was trained and evaluated on (the training job's ``cpu``); elsewhere the
differing states are counted and reported, not raised.

The archive is verified against its manifest first (:mod:`ltlcert.reproduce.manifest`), and
every record is checked before it is used: a JSON object whose ``run`` is one plain name of
the archive's ``runs/`` (never a path that leaves the archive), and the fields of
:func:`ltlcert.reproduce.records.check_evaluation`; a ConfigError names the file and the
field otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from ltlcert.errors import ArchiveMismatchError, ConfigError
from ltlcert.reproduce.jobs import METHODS
from ltlcert.reproduce.records import check_evaluation, check_run_name, read_record

__all__ = ["RecheckedSeed", "recheck", "committed_records", "differing_states"]


@dataclass
class RecheckedSeed:
    """One committed seed, simulated again: its rate on a set and its traces from the
    paper's start points (for Figure 1)."""

    stem: str
    method: str
    seed: int
    run: str
    successes: int
    n: int
    traces: list[dict[str, Any]] = field(default_factory=list)
    record_cpu: str | None = None   #: CPU model the record was made on (None: unknown)
    exact: bool = True              #: held to equality (the record's CPU model is this one)
    differing: int = 0              #: states whose outcome differs (another CPU only)

    @property
    def rate(self) -> float:
        return self.successes / self.n


def committed_records(archive: Path, configs: Iterable[str] | None = None
                      ) -> list[tuple[str, str, dict[str, Any]]]:
    """(config stem, method, evaluation result) of every evaluation record in ``archive``
    that names its run (record version 2), sorted by config, method and seed."""
    root = Path(archive) / "jobs" / "evaluate"
    if not root.is_dir():
        raise ConfigError(f"{archive}: no committed evaluation records (no jobs/evaluate/); "
                          f"is this the archive of a reproduction?")
    wanted = None if configs is None else set(configs)
    out = []
    for path in sorted(root.glob("*/*/s*/result.json")):
        stem, method = path.parts[-4], path.parts[-3]
        if method not in METHODS or (wanted is not None and stem not in wanted):
            continue
        res = read_record(path, Path(archive))
        if "run" in res:
            out.append((stem, method, check_evaluation(res, path, Path(archive))))
    out.sort(key=lambda t: (t[0], METHODS.index(t[1]), t[2]["seed"]))
    return out


def record_cpus(archive: Path) -> dict[str, str]:
    """{run name: CPU model its training job ran on} from the archive's training records."""
    out = {}
    for path in Path(archive).glob("jobs/train/*/*/s*/result.json"):
        res = read_record(path, Path(archive))
        if "run" in res and res.get("cpu"):
            cpu = res["cpu"]
            if not isinstance(cpu, str):
                raise ConfigError(f"{path.relative_to(archive)}: 'cpu' must be a string, got "
                                  f"{cpu!r}")
            out[check_run_name(res, str(path.relative_to(archive)))] = cpu
    return out


def recheck(archive: str | Path, set_name: str = "eval", configs: Iterable[str] | None = None,
            starts: bool = True, cpu: str | None = None, jobs: int = 1,
            progress: Callable[[int], Any] | None = None) -> list[RecheckedSeed]:
    """Simulate every committed seed of ``archive`` on its ``set_name`` states again and
    compare with its record; returns the re-simulated seeds.

    ``cpu`` is this machine's CPU model (default :func:`ltlcert.outputs.cpu_model`). Raises
    ArchiveMismatchError naming the record and the first differing state, for a record made
    on this CPU model (or on an unknown one); a record made on another CPU model only
    counts its differing states (``RecheckedSeed.differing``). ``jobs`` > 1 simulates the
    seeds in that many spawned processes of one torch thread each (the records' own setting);
    the comparison is the same. ``progress`` is called with the number of seeds of each run
    simulated, as the runs finish (a bar's ``update``; :func:`committed_records` gives the
    total)."""
    from ltlcert.outputs import cpu_model
    from ltlcert.reproduce.manifest import verify_archive

    archive = Path(archive)
    if (archive / "jobs").is_dir():
        verify_archive(archive)      # every record, CPU model included, as committed
    here, made_on = cpu or cpu_model(), record_cpus(archive)
    records = committed_records(archive, configs)
    runs: dict[str, list[tuple]] = {}
    for stem, method, res in records:
        if set_name not in res["sets"]:
            raise ConfigError(f"evaluate/{stem}/{method}/s{res['seed']}: the record has no "
                              f"set {set_name!r} (it has {', '.join(res['sets'])})")
        runs.setdefault(res["run"], []).append(
            (int(res["member"]), int(res["seed"]), res["sets"][set_name], int(res["horizon"])))
    for run, members in runs.items():      # before any simulation: a bad one fails fast
        _check_members(archive, run, [m[0] for m in members])
    tasks = [(str(archive), run, members, starts) for run, members in runs.items()]
    tick = progress or (lambda _: None)
    if jobs > 1 and len(tasks) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(min(jobs, len(tasks)), multiprocessing.get_context("spawn"),
                                 initializer=_one_thread) as pool:
            futures = [pool.submit(_simulate_run, t) for t in tasks]
            for f in as_completed(futures):
                tick(len(f.result()))
            per_run = [f.result() for f in futures]
    else:
        per_run = []
        for t in tasks:
            per_run.append(_simulate_run(t))
            tick(len(per_run[-1]))
    done = {(run, m[0]): sim for (_, run, members, _), sims in zip(tasks, per_run)
            for m, sim in zip(members, sims)}
    sims = [done[res["run"], int(res["member"])] for _, _, res in records]
    out = []
    for (stem, method, res), (again, traces) in zip(records, sims):
        where, record_cpu = f"{stem}/{method}/s{res['seed']}", made_on.get(res["run"])
        exact = record_cpu is None or record_cpu == here
        differing = _differing(again, res[set_name], where, set_name, exact)
        out.append(RecheckedSeed(stem, method, int(res["seed"]), res["run"],
                                 int(sum(again["success"])), len(again["success"]), traces,
                                 record_cpu, exact, differing))
    return out


def _check_members(archive: Path, run: str, members: list[int]) -> None:
    """ConfigError unless ``runs/<run>/config.json`` is there and has every member."""
    from ltlcert.inputs import read_json

    path = archive / "runs" / run / "config.json"
    meta = read_json(path, error=lambda m: ConfigError(f"runs/{run}/config.json: {m}"))
    n = meta.get("n_seeds") if isinstance(meta, dict) else None
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"runs/{run}/config.json: 'n_seeds' must be a positive integer, got "
                          f"{n!r}")
    if max(members) >= n:
        raise ConfigError(f"runs/{run}: a record names member {max(members)}, the run has {n}")


def _one_thread() -> None:
    import torch

    torch.set_num_threads(1)


def _simulate_run(task: tuple) -> list[tuple[dict[str, list[int]], list[dict[str, Any]]]]:
    """Per member of one run: (its records on its states, its traces from the paper's start
    points). The run's agent is loaded once."""
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.envs import initial_states
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent

    archive, run, members, starts = task
    agent, meta = load_agent(Path(archive) / "runs" / run)
    cfg = config_from_dict(meta["experiment"])
    env_task = build_task(cfg)
    out = []
    for member_index, seed, (n, state_seed), horizon in members:
        member = agent.member(member_index)
        r = evaluate(member, env_task, states=initial_states(env_task.workspace, int(n),
                                                             int(state_seed)),
                     horizon=horizon, seeds=[seed])
        traces = []
        if starts and cfg.evaluation.starts:
            traces = evaluate(member, env_task, states=np.asarray(cfg.evaluation.starts, float),
                              horizon=horizon).traces()[0]
        out.append((r.records()[0], traces))
    return out


def _differing(new: dict[str, list[int]], old: dict[str, list[int]], where: str,
               set_name: str, exact: bool) -> int:
    """How many states' outcomes differ (any key). ArchiveMismatchError naming the first
    difference if ``exact`` and one differs, or if the lengths differ."""
    if exact or any(len(new[key]) != len(old[key]) for key in old):
        _compare(new, old, where, set_name)
    return differing_states(new, old)


def differing_states(new: dict[str, list[int]], old: dict[str, list[int]]) -> int:
    """How many states of two records of the same states differ in any of ``old``'s
    outcomes (success, first accepting step, trapped, final automaton state)."""
    n = len(next(iter(old.values())))
    return sum(any(new[key][i] != old[key][i] for key in old) for i in range(n))


def _compare(new: dict[str, list[int]], old: dict[str, list[int]], where: str,
             set_name: str) -> None:
    for key, committed in old.items():
        again = new[key]
        if again != committed:
            i = next(i for i, (a, b) in enumerate(zip(again, committed)) if a != b) \
                if len(again) == len(committed) else 0
            raise ArchiveMismatchError(
                f"evaluate/{where}: the committed policy does not reproduce its record: "
                f"{set_name} state {i}, {key} = {again[i] if again else None} now, "
                f"{committed[i] if committed else None} committed")
