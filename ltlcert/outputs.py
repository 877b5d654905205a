"""Writing results: atomic files, output directories, and the provenance written with them.

Every result, checkpoint and figure of ltlcert goes through :func:`atomic_file`: the data is
written to a uniquely named temporary file in the target's directory, given the mode a plain
``open(path, "w")`` would have, and moved onto the target with ``os.replace``. So a reader —
or a resumed run — never sees half a file, two writers never share a temporary name, and a
failure leaves nothing behind. This module imports neither torch nor matplotlib, so the MDP
layer, the audit and the job runner can use it cheaply.
"""

from __future__ import annotations

import contextlib
import fcntl
import importlib.metadata
import json
import math
import os
import platform
import re
import subprocess
import tempfile
from pathlib import Path
from typing import Any, Iterator

from ltlcert.errors import ConfigError, DirectoryLockedError

__all__ = ["atomic_file", "atomic_write_text", "atomic_write_json", "dumps_record", "publish_mode",
           "output_dir", "git_commit", "run_metadata", "cpu_model", "locked_dir",
           "remove_temp_files", "LOCK_NAME", "SCHEMAS", "SCHEMA_DIR", "with_schema", "finite_json"]

#: The JSON outputs of ltlcert and the version of each one's layout (docs/schemas.md; the
#: JSON Schema of kind K is docs/schemas/K.schema.json). A version goes up when a field is
#: renamed, removed or changes meaning, not when one is added.
SCHEMAS = {
    "run_config": 1,      # RUN_DIR/config.json (ltlcert train)
    "evaluation": 1,      # RUN_DIR/evaluation.json, ltlcert evaluate --json
    "audit": 1,           # audit_<name>.json, ltlcert audit --json
    "crossval": 1,        # crossval.json, ltlcert crossval --json
    "abstraction": 1,     # ltlcert abstract --json
    "mdp_values": 1,      # ltlcert mdp pmax|discounted --json
    "automaton": 1,       # ltlcert translate --format json
    "summary": 1,         # ltlcert reproduce: summary.json
    "reproduce_run": 1,   # ltlcert reproduce: run.json
    "counterexample": 1,  # python -m ltlcert.certify.search: ce<k>.json
    "comparison": 1,      # ltlcert compare: comparison.json
    "certificate": 1,     # ltlcert certify: certify.json, ltlcert certify --json
    "certificate_check": 1,  # ltlcert check-certificate --json
    "certify_table": 1,   # experiments/scripts/certify_committed.py: certify/table.json
    "train_result": 1,    # ltlcert train --json
    "plot": 1,            # ltlcert plot --json
    "demo": 1,            # ltlcert demo --json
    "reproduce_result": 1,  # ltlcert reproduce --json (with --dry-run too)
    "screening": 1,       # experiments/scripts/screening.py: guided/screen/screening.json
}
#: Where the JSON Schema of each kind lives, relative to the repository root (a test
#: validates every committed file and every command's --json output against it).
SCHEMA_DIR = "docs/schemas"

#: The lock file of an output directory (see :func:`locked_dir`).
LOCK_NAME = ".ltlcert.lock"
#: The names :func:`atomic_file` gives its temporary files: ``.<name>.<8 random>.tmp<suffix>``.
_TEMP_NAME = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp(\.[^.]*)?$")


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix, so writers that go by the
    extension, like ``savefig``, still work); on success it replaces ``path``, on any
    failure it is removed."""
    path = Path(path)
    # The name must match _TEMP_NAME, so that remove_temp_files finds what a kill left.
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.",
                               suffix=".tmp" + path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        publish_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def with_schema(kind: str, data: Any) -> dict[str, Any]:
    """``data`` (a mapping) with ``"schema": "ltlcert.<kind>/<version>"`` as its first key,
    the version from :data:`SCHEMAS` — every JSON output of ltlcert goes through this."""
    if kind not in SCHEMAS:
        raise KeyError(f"unknown JSON output kind {kind!r}; add it to SCHEMAS")
    return {"schema": f"ltlcert.{kind}/{SCHEMAS[kind]}",
            **{k: v for k, v in dict(data).items() if k != "schema"}}


def finite_json(x: Any) -> Any:
    """``x`` with every NaN or infinite float replaced by None, so that ``json.dumps`` writes
    valid JSON (``null``: "not defined") instead of the ``NaN``/``Infinity`` that JSON lacks."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: finite_json(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite_json(v) for v in x]
    return x


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def atomic_write_json(path: str | os.PathLike, data: Any, **dumps: Any) -> Path:
    """Write ``json.dumps(data, **dumps)`` plus a newline to ``path`` atomically (NaN and
    infinities as null: :func:`finite_json`)."""
    return atomic_write_text(path, json.dumps(finite_json(data), allow_nan=False, **dumps) + "\n")


def dumps_record(data: Any) -> str:
    """``data`` as JSON with sorted keys, one key per line and every list of scalars on one
    line: the layout of the reproduction's job results. Their per-state records are lists of
    1,000 numbers, which ``indent=1`` spreads over 1,000 lines (three times the bytes, and
    they are committed); ``json.loads`` reads both layouts to the same value."""
    return _record(finite_json(data), 0)


def _record(x: Any, depth: int) -> str:
    inner, outer = " " * (depth + 1), " " * depth
    if isinstance(x, dict) and x:
        items = (f"{inner}{json.dumps(str(k))}: {_record(x[k], depth + 1)}" for k in sorted(x))
        return "{\n" + ",\n".join(items) + "\n" + outer + "}"
    if isinstance(x, (list, tuple)) and any(isinstance(v, (dict, list, tuple)) for v in x):
        return "[\n" + ",\n".join(inner + _record(v, depth + 1) for v in x) + "\n" + outer + "]"
    return json.dumps(x, allow_nan=False)


def publish_mode(path: str | os.PathLike) -> None:
    """Give a temporary file the mode ``open(path, "w")`` would give (0o666 less the umask):
    mkstemp creates it 0o600 and os.replace keeps that, which would make every result
    private to its owner (a problem for a shared ``--work`` directory)."""
    umask = os.umask(0)   # the only portable way to read the umask is to set it
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def output_dir(path: str | os.PathLike, what: str, create: bool = True) -> Path:
    """The output directory ``path``, created (with its parents) unless ``create`` is False.

    Raises ConfigError naming ``what`` (e.g. ``--out``) and the path when it, or a parent,
    is an existing file, or when it cannot be created — before any work is done, instead of
    a FileExistsError from mkdir or a failure in every job that writes there."""
    p = Path(path)
    for q in (p, *p.parents):
        if q.exists() and not q.is_dir():
            raise ConfigError(f"{what} {p}: {q} is a file, not a directory")
    if create:
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ConfigError(f"{what} {p}: cannot create the directory ({e.strerror})"
                              ) from e
    return p


#: Real paths of the directories this process holds locks on, so that a nested
#: ``locked_dir`` of the same directory is a no-op instead of refusing its own process —
#: flock locks belong to an open file, not to a process.
_HELD: set[str] = set()


@contextlib.contextmanager
def locked_dir(path: str | os.PathLike, what: str = "directory",
               hint: str = "wait for it to finish, or use another directory") -> Iterator[Path]:
    """Create ``path`` (as :func:`output_dir`) and hold an exclusive lock on it while the
    block runs: ``fcntl.flock`` on ``path/.ltlcert.lock``, which records the holder's pid.

    A second writer gets :class:`DirectoryLockedError` at once, naming the holder's pid. The
    kernel releases a flock when its process dies, however it dies, so a lock left by a
    killed process never blocks; on taking the lock, the temporary files such a process left
    (:func:`remove_temp_files`) are deleted — no other writer can be using them."""
    p = output_dir(path, what)
    key = os.path.realpath(p)
    if key in _HELD:
        yield p
        return
    lock = p / LOCK_NAME
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as e:
        raise ConfigError(f"{what} {p}: cannot create the lock file {LOCK_NAME} "
                          f"({e.strerror})") from e
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = _lock_holder(fd)
        os.close(fd)
        raise DirectoryLockedError(
            f"{what} {p} is in use by another ltlcert process "
            f"(pid {holder if holder is not None else 'unknown'}); {hint}", str(p),
            holder) from None
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        remove_temp_files(p)
        _HELD.add(key)
        yield p
    finally:
        _HELD.discard(key)
        os.close(fd)       # releases the lock; the file stays (unlinking it would race)


def _lock_holder(fd: int) -> int | None:
    with contextlib.suppress(OSError, ValueError):
        return int(os.pread(fd, 32, 0).decode().strip())
    return None


def remove_temp_files(directory: str | os.PathLike, recursive: bool = False) -> list[Path]:
    """Delete the temporary files of :func:`atomic_file` that a killed writer left in
    ``directory`` (and below it, if ``recursive``); returns them. Call it only while no
    writer can be active there (under :func:`locked_dir`)."""
    d = Path(directory)
    found = d.rglob(".*.tmp*") if recursive else d.glob(".*.tmp*")
    gone = [f for f in found if _TEMP_NAME.match(f.name) and f.is_file()]
    for f in gone:
        with contextlib.suppress(FileNotFoundError):
            f.unlink()
    return gone


def _git(*args: str) -> str | None:
    # No timeout: a 5 s one expired under load and recorded git_commit null in a
    # reproduction's summary.json. git status on this tree takes well under a second idle.
    try:
        out = subprocess.run(["git", *args], capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


_SHA = re.compile(r"[0-9a-f]{40}")


def git_commit() -> str | None:
    """HEAD of the checkout ltlcert is imported from (None outside a git checkout): read
    from the repository's files (HEAD, the ref it names, packed-refs; worktrees too), which
    no load can time out; ``git rev-parse HEAD`` only where they do not say."""
    with contextlib.suppress(OSError, UnicodeDecodeError):
        head = _head_from_files()
        if head is not None:
            return head
    out = _git("rev-parse", "HEAD")
    return out.strip() or None if out is not None else None


def _git_dir() -> Path | None:
    """The git directory of the checkout holding this package (a ``.git`` directory, or the
    ``gitdir:`` a worktree's ``.git`` file names), or None."""
    for d in Path(__file__).resolve().parents:
        dot = d / ".git"
        if dot.is_dir():
            return dot
        if dot.is_file():
            text = dot.read_text().strip()
            if text.startswith("gitdir:"):
                return (d / text[len("gitdir:"):].strip()).resolve()
            return None
    return None


def _head_from_files() -> str | None:
    gitdir = _git_dir()
    if gitdir is None:
        return None
    head = (gitdir / "HEAD").read_text().strip()
    if _SHA.fullmatch(head):                      # a detached HEAD
        return head
    if not head.startswith("ref: "):
        return None
    ref = head[len("ref: "):].strip()
    common = gitdir
    if (gitdir / "commondir").is_file():          # a worktree: its refs live in the main repo
        common = (gitdir / (gitdir / "commondir").read_text().strip()).resolve()
    for base in (gitdir, common):
        if (base / ref).is_file():
            sha = (base / ref).read_text().strip()
            return sha if _SHA.fullmatch(sha) else None
    if (common / "packed-refs").is_file():
        for line in (common / "packed-refs").read_text().splitlines():
            sha, _, name = line.partition(" ")
            if name == ref and _SHA.fullmatch(sha):
                return sha
    return None


def run_metadata() -> dict[str, Any]:
    """Versions, git commit (and whether tracked files differed from it) and platform,
    recorded next to every run and result."""
    import ltlcert

    versions = {"python": platform.python_version(), "ltlcert": ltlcert.__version__}
    for dist in ("numpy", "torch"):
        with contextlib.suppress(importlib.metadata.PackageNotFoundError):
            versions[dist] = importlib.metadata.version(dist)
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {"versions": versions, "git_commit": git_commit(),
            "git_dirty": None if status is None else bool(status.strip()),
            "platform": platform.platform(), "cpu": cpu_model()}


def cpu_model() -> str:
    """The processor's model name (Linux: /proc/cpuinfo; elsewhere platform.processor()):
    float results of torch can depend on the instruction set, so runs record it."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()
