"""``ltlcert manifest``: write or check an archive's integrity manifest (SHA256SUMS).

    ltlcert manifest ARCHIVE [ARCHIVE ...] [--check]

Writes ARCHIVE/SHA256SUMS, the SHA-256 of every file of the archive (``sha256sum`` layout,
so ``sha256sum -c`` checks it too), after refusing symlinks. ``ltlcert reproduce`` runs it
whenever it changes an archive; run it by hand only after changing an archive's files on
purpose, and commit the manifest with them. ``--check`` verifies instead (what ``ltlcert
demo`` and ``ltlcert reproduce`` do before reading an archive) and exits 2 naming the first
file that differs, is missing, or is not listed.
"""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("manifest", help="write (or --check) the SHA-256 manifest of "
                                               "an archive of committed evidence",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("archives", nargs="+", metavar="ARCHIVE",
                   help="archive directories (e.g. experiments/results/archive)")
    p.add_argument("--check", action="store_true",
                   help="verify the manifest instead of writing it")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from pathlib import Path

    from ltlcert.errors import ConfigError
    from ltlcert.reproduce.manifest import MANIFEST_NAME, verify_archive, write_manifest

    for arg in args.archives:
        archive = Path(arg)
        if not archive.is_dir():
            raise ConfigError(f"{archive}: not a directory")
        if args.check:
            print(f"{archive}: {verify_archive(archive)} files match {MANIFEST_NAME}")
        else:
            path = write_manifest(archive)
            n = len(path.read_text().splitlines())
            print(f"{path}: {n} files")
    return 0
