"""What the ``ltlcert`` command says while it works: status lines and progress bars, on stderr.

stdout carries a command's result only (its table, or the one JSON object of ``--json``);
everything said along the way goes to stderr:

* **status lines** through :mod:`logging`, under the logger ``ltlcert`` (modules log to
  ``ltlcert.<module>``): INFO lines as they are, ``warning: …``, ``error: …`` and, with
  ``--verbose``, ``debug: <module>: …``;
* **progress bars** through tqdm, with an ETA.

:func:`configure` (called by ``ltlcert.cli.main`` for every command) sets what shows:

========================  =======================  ==========================================
option                    status lines              progress bars
========================  =======================  ==========================================
(none)                    INFO and above            where stderr is a terminal
``-q``/``--quiet``        warnings and errors       none
``-v``/``--verbose``      DEBUG and above           where stderr is a terminal
``--progress on|off``     (unchanged)               always / never (``on`` wins over ``-q``)
========================  =======================  ==========================================

So a pipe, a log file or a test (stderr not a terminal) gets the status lines without the
bars' carriage returns. Library use, without :func:`configure`: the ``ltlcert`` logger has
no handler of its own (Python's default shows warnings), and :func:`bar` draws nothing
unless told ``enabled=True``. This module imports tqdm only when a bar is made.
"""

from __future__ import annotations

import logging
import sys
from typing import Any

__all__ = ["configure", "get_logger", "bar", "bars_enabled", "PROGRESS_MODES"]

#: The values of ``--progress``.
PROGRESS_MODES = ("auto", "on", "off")
#: Levels of ``--quiet``, the default and ``--verbose``.
LEVELS = {"quiet": logging.WARNING, "normal": logging.INFO, "verbose": logging.DEBUG}

_ROOT = "ltlcert"
# "off" until configure(): a library caller gets no bar it did not ask for.
_state = {"progress": "off", "verbosity": "normal"}


class _Formatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        msg = record.getMessage()
        if record.levelno >= logging.ERROR:
            msg = f"error: {msg}"
        elif record.levelno >= logging.WARNING:
            msg = f"warning: {msg}"
        elif record.levelno < logging.INFO:
            where = record.name.removeprefix(_ROOT).lstrip(".") or "cli"
            msg = f"debug: {where}: {msg}"
        if record.exc_info:
            msg += "\n" + self.formatException(record.exc_info)
        return msg


class _Handler(logging.Handler):
    """Writes to whatever ``sys.stderr`` is when a line is logged (a redirection, pytest's
    capture), through ``tqdm.write`` once tqdm is loaded, so that a line does not cut
    through a bar that is being drawn."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            line = self.format(record)
            tqdm = sys.modules.get("tqdm")
            if tqdm is not None:
                tqdm.tqdm.write(line, file=sys.stderr)
            else:
                sys.stderr.write(line + "\n")
                sys.stderr.flush()
        except Exception:       # noqa: BLE001 - logging's own convention
            self.handleError(record)


def configure(verbosity: str = "normal", progress: str = "auto") -> None:
    """Set up the ``ltlcert`` logger and the bars for one command: ``verbosity`` is
    ``"quiet"``, ``"normal"`` or ``"verbose"`` (:data:`LEVELS`), ``progress`` one of
    :data:`PROGRESS_MODES`. Calling it again replaces the previous setting."""
    if verbosity not in LEVELS:
        raise ValueError(f"verbosity must be one of {', '.join(LEVELS)}, got {verbosity!r}")
    if progress not in PROGRESS_MODES:
        raise ValueError(f"progress must be one of {', '.join(PROGRESS_MODES)}, got "
                         f"{progress!r}")
    logger = logging.getLogger(_ROOT)
    for h in [h for h in logger.handlers if isinstance(h, _Handler)]:
        logger.removeHandler(h)
    handler = _Handler()
    handler.setFormatter(_Formatter())
    logger.addHandler(handler)
    logger.setLevel(LEVELS[verbosity])
    _state.update(progress=progress, verbosity=verbosity)


def get_logger(name: str) -> logging.Logger:
    """The logger of module ``name`` (``__name__``; always under ``ltlcert``)."""
    return logging.getLogger(name if name.startswith(_ROOT) else f"{_ROOT}.{name}")


def bars_enabled() -> bool:
    """Whether :func:`bar` draws by default: ``--progress on``; or ``auto`` where stderr is a
    terminal and the command is not ``--quiet``."""
    mode = _state["progress"]
    if mode != "auto":
        return mode == "on"
    return _state["verbosity"] != "quiet" and _isatty()


def bar(total: float | None = None, *, desc: str, unit: str = "it",
        enabled: bool | None = None, **kwargs: Any):
    """A tqdm bar on stderr (``desc``, ``total`` in ``unit``; tqdm's ETA), drawn where
    :func:`bars_enabled` says, or as ``enabled`` says. Not drawn, it is tqdm's disabled
    bar: ``update``, ``set_postfix_str`` and ``close`` cost nothing. Use it as a context
    manager, so that an error closes it before its one-line message."""
    from tqdm import tqdm

    show = bars_enabled() if enabled is None else bool(enabled)
    if show and "mininterval" not in kwargs and not _isatty():
        kwargs["mininterval"] = 5.0     # forced into a log file: a redraw every 5 s at most
    return tqdm(total=total, desc=desc, unit=unit, disable=not show, file=sys.stderr,
                dynamic_ncols=True, **kwargs)


def _isatty() -> bool:
    isatty = getattr(sys.stderr, "isatty", None)
    return bool(isatty and isatty())
