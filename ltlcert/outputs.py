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
import importlib.metadata
import json
import os
import platform
import subprocess
import tempfile
from pathlib import Path
from typing import Any, Iterator

from ltlcert.errors import ConfigError

__all__ = ["atomic_file", "atomic_write_text", "atomic_write_json", "publish_mode",
           "output_dir", "git_commit", "run_metadata", "cpu_model"]


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix, so writers that go by the
    extension, like ``savefig``, still work); on success it replaces ``path``, on any
    failure it is removed."""
    path = Path(path)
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


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def atomic_write_json(path: str | os.PathLike, data: Any, **dumps: Any) -> Path:
    """Write ``json.dumps(data, **dumps)`` plus a newline to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(data, **dumps) + "\n")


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


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(["git", *args], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout if out.returncode == 0 else None


def git_commit() -> str | None:
    """HEAD of the checkout ltlcert is imported from (None outside a git checkout)."""
    out = _git("rev-parse", "HEAD")
    return out.strip() or None if out is not None else None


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
