"""The integrity manifest of an archive: the SHA-256 of every file, committed with it.

An archive (:mod:`ltlcert.reproduce.archive`) is evidence: ``ltlcert demo`` re-simulates its
policies against its records, ``ltlcert reproduce --report-only`` rebuilds the report from
them, and the records also say which CPU a run was made on, which decides how strictly
``demo`` compares. An edited record changed a committed table under ``--report-only`` (exit 0)
and an edited ``cpu`` made ``demo`` compare loosely. So the archive carries
``SHA256SUMS``: one line ``<sha256>  <path>`` per file, paths relative to the archive with
``/``, sorted — the layout of ``sha256sum``, so ``cd ARCHIVE && sha256sum -c SHA256SUMS``
checks it without ltlcert.

:func:`verify_archive` (run by ``demo`` and by every ``reproduce`` before it reads an
archive) refuses, naming the file: a manifest line that is not ``<64 hex>  <path>``, a path
that is absolute or leaves the archive (``..``), a symlink anywhere in the archive, a file
that is missing, one whose hash differs, and a file the manifest does not list.
:func:`write_manifest` regenerates it: the archive writer
(:func:`~ltlcert.reproduce.archive.export_archive`) runs it after every change, and
``ltlcert manifest DIR`` is the explicit command (``--check`` verifies only).
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from ltlcert.errors import ArchiveMismatchError
from ltlcert.outputs import LOCK_NAME, atomic_write_text

__all__ = ["MANIFEST_NAME", "write_manifest", "verify_archive", "archive_files",
           "MAX_MANIFEST_BYTES"]

MANIFEST_NAME = "SHA256SUMS"
#: Largest manifest read (a line is ~120 bytes; the committed archives have < 1,000 files).
MAX_MANIFEST_BYTES = 16 << 20
_LINE = re.compile(r"([0-9a-f]{64})  (\S(?:.*\S)?)")
_TEMP = re.compile(r"^\..+\.tmp")       # atomic_file's temporaries, never evidence


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def archive_files(archive: str | os.PathLike) -> list[str]:
    """The archive's files as sorted relative ``/`` paths (not the manifest, a lock or a
    temporary file). ArchiveMismatchError for a symlink or anything that is neither a file
    nor a directory, naming it."""
    root = Path(archive)
    out = []
    for dirpath, dirnames, filenames in os.walk(root):   # os.walk never follows a symlink
        for name in dirnames + filenames:
            p = Path(dirpath) / name
            rel = p.relative_to(root).as_posix()
            if p.is_symlink():
                raise ArchiveMismatchError(f"{root}: {rel} is a symlink; an archive holds "
                                           f"plain files only")
            if name in filenames and not p.is_file():
                raise ArchiveMismatchError(f"{root}: {rel} is not a regular file")
        out += [(Path(dirpath) / n).relative_to(root).as_posix() for n in filenames
                if not (dirpath == str(root) and n in (MANIFEST_NAME, LOCK_NAME))
                and not _TEMP.match(n)]
    return sorted(out)


def write_manifest(archive: str | os.PathLike) -> Path:
    """Write ``archive/SHA256SUMS`` for the archive's files as they are now; returns it."""
    root = Path(archive)
    lines = [f"{_digest(root / rel)}  {rel}\n" for rel in archive_files(root)]
    return atomic_write_text(root / MANIFEST_NAME, "".join(lines))


def _safe_path(rel: str) -> bool:
    parts = rel.split("/")
    return not rel.startswith("/") and "\\" not in rel and all(
        p not in ("", ".", "..") for p in parts)


def read_manifest(archive: str | os.PathLike) -> dict[str, str]:
    """{relative path: sha256} of the archive's manifest; ArchiveMismatchError naming the
    line for a malformed one, an unsafe path or a repeated one."""
    from ltlcert.inputs import read_text

    root = Path(archive)
    path = root / MANIFEST_NAME
    if not path.is_file() or path.is_symlink():
        raise ArchiveMismatchError(
            f"{root}: no {MANIFEST_NAME} (the integrity manifest); an archive written by "
            f"ltlcert has one — after checking the files, create it with `ltlcert manifest "
            f"{root}`")
    text = read_text(path, MAX_MANIFEST_BYTES, lambda m: ArchiveMismatchError(f"{path}: {m}"))
    out: dict[str, str] = {}
    for i, line in enumerate(text.splitlines(), start=1):
        m = _LINE.fullmatch(line)
        if m is None:
            raise ArchiveMismatchError(f"{path}, line {i}: expected '<sha256>  <path>'")
        sha, rel = m.groups()
        if not _safe_path(rel):
            raise ArchiveMismatchError(f"{path}, line {i}: {rel!r} is not a path inside the "
                                       f"archive (absolute, '..', or empty parts)")
        if rel in out:
            raise ArchiveMismatchError(f"{path}, line {i}: {rel} is listed twice")
        out[rel] = sha
    return out


def verify_archive(archive: str | os.PathLike) -> int:
    """Check every file of ``archive`` against its manifest; returns the number of files.
    ArchiveMismatchError naming the first file that differs, is missing, is not listed, or
    is a symlink (module docstring)."""
    root = Path(archive)
    listed = read_manifest(root)
    present = archive_files(root)
    extra = sorted(set(present) - set(listed))
    if extra:
        raise ArchiveMismatchError(f"{root}: {extra[0]} is not in {MANIFEST_NAME} "
                                   f"({len(extra)} such file(s)); it is not evidence of this "
                                   f"archive")
    for rel, sha in sorted(listed.items()):
        p = root / rel
        if not p.is_file():
            raise ArchiveMismatchError(f"{root}: {rel} is listed in {MANIFEST_NAME} but "
                                       f"missing")
        if _digest(p) != sha:
            raise ArchiveMismatchError(f"{root}: {rel} does not match its SHA-256 in "
                                       f"{MANIFEST_NAME}: the file was changed after the "
                                       f"archive was written")
    return len(listed)
