"""The ``ltlcert`` command.

Each subcommand lives in its own module under :mod:`ltlcert.commands` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable taking the parsed
arguments and returning an exit code). Modules are discovered, so adding a command never
touches this file. Errors derived from :class:`LtlcertError` are printed on stderr without a
traceback and exit with status 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from ltlcert import __version__
from ltlcert.commands._text import plain_help
from ltlcert.errors import LtlcertError

__all__ = ["main", "build_parser", "reference"]


def build_parser() -> argparse.ArgumentParser:
    import ltlcert.commands as commands

    parser = argparse.ArgumentParser(
        prog="ltlcert",
        description="Motion planning with LTL goals whose results can be checked.",
    )
    parser.add_argument("--version", action="version", version=f"ltlcert {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True,
                                       help="one of these; ltlcert COMMAND --help for its "
                                            "arguments")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"ltlcert.commands.{info.name}").register(subparsers)
    plain_help(parser)    # the descriptions are module docstrings: no ``markup`` in --help
    return parser


def reference(width: int = 96) -> str:
    """docs/cli.md: every command's ``--help``, as Markdown (``python -m ltlcert.cli
    --reference > docs/cli.md`` writes it; a test checks that it is current)."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)      # argparse wraps to $COLUMNS
    try:
        parser = build_parser()
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parts = ["# Command-line reference", "",
                 "Generated from `--help` by `python -m ltlcert.cli --reference > docs/cli.md`;"
                 " `tests/test_readme.py` checks that it is current.", "",
                 "```", parser.format_help().rstrip(), "```"]
        for name, cmd in sorted(sub.choices.items()):
            parts += ["", f"## ltlcert {name}", "", "```", cmd.format_help().rstrip(), "```"]
        return "\n".join(parts) + "\n"
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except LtlcertError as err:
        print(f"ltlcert {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"ltlcert {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (``ltlcert reproduce --dry-run | head``): stop quietly, and
        # point stdout at /dev/null so that the interpreter's final flush does not raise
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    if sys.argv[1:] == ["--reference"]:
        sys.stdout.write(reference())
        sys.exit(0)
    sys.exit(main())
