"""Checks of an archive's job records, before anything reads their fields.

A record is a job's ``result.json`` or ``done.json`` (:mod:`ltlcert.reproduce.archive`). The
archive's manifest says a record is what was committed; these checks say it is well formed,
so that an edited record whose manifest was regenerated too is refused with one line naming
the file and the field — never a KeyError deep in the report, a policy loaded from outside
the archive, or a simulation of 10^9 states:

* every record is a JSON object (:func:`read_record`: size cap, UTF-8, bounded nesting);
* ``done.json`` holds its job's ``key`` (a string);
* a record naming a training run (``run``) names one plain directory of ``runs/``;
* an evaluation record (:func:`check_evaluation`) has nonnegative integer ``member`` and
  ``seed``, a ``horizon`` of 1..:data:`MAX_HORIZON`, and for each of its ``sets`` (at most
  :data:`MAX_RECORD_STATES` states) a list of that many integers per outcome, and the
  ``episode_steps`` the report reads;
* a training record's provenance (``git_commit``, ``cpu``, ``wall_s``…) has the types the
  report prints.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from ltlcert.errors import ConfigError

__all__ = ["read_record", "check_run_name", "check_evaluation", "check_job_files",
           "MAX_RECORD_STATES", "MAX_HORIZON"]

#: Most states a committed record may hold per set (the paper's sets have 30 and 1,000),
#: and the longest horizon re-simulated (the paper's is 600 steps): a record is simulated
#: again, so these bound the time a record can ask for.
MAX_RECORD_STATES = 10_000
MAX_HORIZON = 10_000
#: A run's directory name: one plain path component (no "/", no "..", not absolute).
_RUN_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")
_OUTCOMES = ("success", "first_accept", "trapped", "final_q")


def read_record(path: Path, archive: Path) -> dict[str, Any]:
    from ltlcert.inputs import read_json

    res = read_json(path, error=lambda m: ConfigError(f"{path.relative_to(archive)}: {m}"))
    if not isinstance(res, dict):
        raise ConfigError(f"{path.relative_to(archive)}: a record is a JSON object, got "
                          f"{type(res).__name__}")
    return res


def check_run_name(res: dict[str, Any], where: str) -> str:
    run = res.get("run")
    if not isinstance(run, str) or not _RUN_NAME.fullmatch(run):
        raise ConfigError(f"{where}: 'run' must name a directory of the archive's runs/ "
                          f"(one plain name, no '/' or '..'), got {run!r}")
    return run


def _nonnegative_int(res: dict[str, Any], key: str, where: str) -> int:
    value = res.get(key)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(f"{where}: {key!r} must be a nonnegative integer, got {value!r}")
    return value


def check_evaluation(res: dict[str, Any], path: Path, archive: Path) -> dict[str, Any]:
    """``res`` if it is a well-formed evaluation record (module docstring), else
    ConfigError naming the file and the field."""
    where = str(path.relative_to(archive))
    check_run_name(res, where)
    for key in ("member", "seed", "horizon"):
        _nonnegative_int(res, key, where)
    if not 0 < res["horizon"] <= MAX_HORIZON:
        raise ConfigError(f"{where}: 'horizon' must be 1..{MAX_HORIZON}, got {res['horizon']}")
    sets = res.get("sets")
    if not isinstance(sets, dict) or not sets:
        raise ConfigError(f"{where}: 'sets' must map set names to [states, state seed], got "
                          f"{sets!r}")
    for name, spec in sets.items():
        ok = isinstance(spec, list) and len(spec) == 2 and all(
            isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in spec)
        if not ok or not 0 < spec[0] <= MAX_RECORD_STATES:
            raise ConfigError(f"{where}: sets.{name} must be [states (1..{MAX_RECORD_STATES}),"
                              f" state seed], got {spec!r}")
        rec = res.get(name)
        if not isinstance(rec, dict) or not rec or any(
                k not in _OUTCOMES or not isinstance(v, list) or len(v) != spec[0]
                or not all(isinstance(x, int) and not isinstance(x, bool) for x in v)
                for k, v in rec.items()):
            raise ConfigError(f"{where}: {name!r} must hold {spec[0]} integers for each of "
                              f"{', '.join(_OUTCOMES)}")
    return res



_PROVENANCE = {"git_commit": (str, type(None)), "git_dirty": (bool, type(None)),
               "cpu": (str, type(None)), "wall_s": (int, float, type(None)),
               "cpu_s": (int, float, type(None)), "versions": (dict, type(None))}


def check_job_files(job_dir: Path, archive: Path) -> None:
    """ConfigError naming the file unless ``job_dir``'s ``done.json`` and ``result.json``
    are well-formed records of their job's kind (``jobs/<kind>/...``, module docstring)."""
    done = read_record(job_dir / "done.json", archive)
    where = str((job_dir / "done.json").relative_to(archive))
    if not isinstance(done.get("key"), str):
        raise ConfigError(f"{where}: 'key' must be a string, got {done.get('key')!r}")
    path = job_dir / "result.json"
    res = read_record(path, archive)
    where = str(path.relative_to(archive))
    kind = job_dir.relative_to(archive / "jobs").parts[0]
    if "run" in res:
        check_run_name(res, where)
    if kind == "evaluate":     # every evaluation names its run: one without is malformed
        check_evaluation(res, path, archive)
        if isinstance(res.get("episode_steps"), bool) or not isinstance(
                res.get("episode_steps"), int):
            raise ConfigError(f"{where}: 'episode_steps' must be an integer, got "
                              f"{res.get('episode_steps')!r}")
    if kind == "train":
        for key, types in _PROVENANCE.items():
            if key in res and (not isinstance(res[key], types) or (
                    isinstance(res[key], bool) and bool not in types)):
                raise ConfigError(f"{where}: {key!r} has the wrong type "
                                  f"({type(res[key]).__name__})")
