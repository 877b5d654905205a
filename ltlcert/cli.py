"""The ``ltlcert`` command.

Each subcommand lives in its own module under :mod:`ltlcert.commands` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (a callable taking the parsed
arguments and returning an exit code). Modules are discovered, so adding a command never
touches this file. Errors derived from :class:`LtlcertError` are printed on stderr as one line
without a traceback and exit with status 2.

stdout carries the results only; status lines and progress bars go to stderr
(:mod:`ltlcert.console`), set by the options every command takes, before or after its name:
``-q``/``--quiet``, ``-v``/``--verbose`` and ``--progress auto|on|off``.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import pkgutil
import platform
import sys

from ltlcert import __version__
from ltlcert.commands._text import plain_help
from ltlcert.console import PROGRESS_MODES, configure
from ltlcert.errors import LtlcertError

__all__ = ["main", "build_parser", "reference"]

log = logging.getLogger("ltlcert.cli")

_EPILOG = """\
stdout carries a command's result (its table, or one JSON object with --json); status
lines and progress bars go to stderr. -q, -v and --progress may also follow COMMAND.
"""


def _add_console_options(parser: argparse.ArgumentParser, hidden: bool) -> None:
    """-q, -v and --progress; ``hidden``: a command's copy (no help, no default, so that
    the top-level value stands unless the option follows the command)."""
    def kw(text: str, default):
        return ({"help": argparse.SUPPRESS, "default": argparse.SUPPRESS} if hidden else
                {"help": text, "default": default})

    parser.add_argument("-q", "--quiet", action="store_true",
                        **kw("status lines off (warnings and errors stay), and the progress "
                             "bars", False))
    parser.add_argument("-v", "--verbose", action="store_true",
                        **kw("debug lines too, and an error's traceback before its line",
                             False))
    parser.add_argument("--progress", choices=PROGRESS_MODES,
                        **kw("progress bars on stderr: auto (default: where stderr is a "
                             "terminal, not with --quiet), on, off", "auto"))


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction | None:
    return next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)),
                None)


def _commands(parser: argparse.ArgumentParser, prefix: str = "ltlcert"):
    """(``ltlcert mdp pmax``, its parser) for every command and nested command, in order."""
    sub = _subparsers(parser)
    for name, cmd in sorted((sub.choices if sub else {}).items()):
        yield f"{prefix} {name}", cmd
        yield from _commands(cmd, f"{prefix} {name}")


def build_parser() -> argparse.ArgumentParser:
    import ltlcert.commands as commands

    parser = argparse.ArgumentParser(
        prog="ltlcert",
        description="Motion planning with LTL goals whose results can be checked.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"ltlcert {__version__}")
    _add_console_options(parser, hidden=False)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True,
                                       help="one of these; ltlcert COMMAND --help for its "
                                            "arguments")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"ltlcert.commands.{info.name}").register(subparsers)
    for _, cmd in _commands(parser):
        _add_console_options(cmd, hidden=True)
    plain_help(parser)    # the descriptions are module docstrings: no ``markup`` in --help
    return parser


#: The conventions section of docs/cli.md (after the top-level help).
_CONVENTIONS = """\
## Conventions

* **stdout** carries a command's result: its table, or with `--json` one JSON object whose
  `"schema"` field names its kind, `ltlcert.<kind>/<version>`; each kind has a JSON Schema in
  `docs/schemas/` ([docs/schemas.md](schemas.md)). Every command that reports takes `--json`
  (`translate` has `--format json`).
* **stderr** carries what is said on the way: status lines through Python's `logging` (the
  logger `ltlcert`; `warning: …`, `error: …`), and progress bars (tqdm) with an ETA for
  `demo`, `evaluate`, `certify`, `reproduce` and `train`.
* `-q`/`--quiet` leaves warnings and errors only, and no bar; `-v`/`--verbose` adds `debug: …`
  lines and, on an error, its traceback before its line. `--progress auto` (the default) draws
  the bars only where stderr is a terminal and not with `--quiet` (so logs, pipes and tests
  get plain lines); `on` draws them anyway (at most every 5 s into a file), `off` never. These
  options may come before or after the command: `ltlcert -q demo` = `ltlcert demo -q`.
* **Exit status**: 0 success; 2 bad input, with one line `ltlcert COMMAND: error: …` on stderr
  and no traceback; 1 a result that is not an answer (`mdp discounted` not converged,
  `check-certificate` rejecting, a partial `reproduce --report-only`, failed jobs); 130
  interrupted.
"""


def reference(width: int = 96) -> str:
    """docs/cli.md: every command's ``--help``, nested ones (``mdp pmax``) included, as
    Markdown (``python -m ltlcert.cli --reference > docs/cli.md`` writes it; a test checks
    that it is current)."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)      # argparse wraps to $COLUMNS
    try:
        parser = build_parser()
        parts = ["# Command-line reference", "",
                 "Generated from `--help` by `python -m ltlcert.cli --reference > docs/cli.md`;"
                 " `tests/test_readme.py` checks that it is current.", "",
                 "```", parser.format_help().rstrip(), "```", "", _CONVENTIONS.rstrip()]
        for name, cmd in _commands(parser):
            level = "#" * (name.count(" ") + 1)
            parts += ["", f"{level} {name}", "", "```", cmd.format_help().rstrip(), "```"]
        return "\n".join(parts) + "\n"
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.quiet and args.verbose:
        parser.error("give --quiet or --verbose, not both")
    configure("quiet" if args.quiet else "verbose" if args.verbose else "normal",
              args.progress)
    log.debug("ltlcert %s on Python %s (%s); arguments: %s", __version__,
              platform.python_version(), platform.platform(),
              sys.argv[1:] if argv is None else argv)
    try:
        return int(args.func(args) or 0)
    except LtlcertError as err:
        log.debug("traceback of the error below:", exc_info=True)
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
