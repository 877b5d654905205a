"""Reading the files a user hands to ltlcert: every limit enforced from the first byte read.

Each reader of ltlcert (DRN, HOA, TOML/JSON configs, run and archive JSON, summary.json)
goes through :func:`read_text` or :func:`read_json`, which

* refuse a file larger than its cap *before* reading it (``os.fstat`` on the open file, then
  at most cap + 1 bytes are read, so a file that grows meanwhile is refused too);
* refuse what is not UTF-8, naming the byte;
* bound the nesting of JSON (and of TOML's arrays and inline tables) *before* parsing it: a
  deep ``[[[[…]]]]`` would otherwise end in a RecursionError inside the parser.

Every refusal is an :class:`~ltlcert.errors.LtlcertError`: ``error(message)`` when the
caller gives a factory (e.g. one that adds the file as a DRNError's ``source``), else a
ConfigError whose message starts with the file's path. This module imports nothing
heavy: the MDP layer and the archive checks use it.
"""

from __future__ import annotations

import json
import os
import re
from typing import Any, Callable

from ltlcert.errors import ConfigError, LtlcertError

__all__ = ["read_text", "read_bytes", "read_json", "loads_json", "decode_utf8", "nesting_depth", "check_depth",
           "MAX_TEXT_BYTES", "MAX_JSON_BYTES", "MAX_CONFIG_BYTES", "MAX_DEPTH"]

#: Cap on a model or automaton file (DRN, HOA): 256 MiB, far above any explicit model
#: ltlcert can solve in memory (a DRN line per transition).
MAX_TEXT_BYTES = 256 << 20
#: Cap on one JSON result (an archive record, summary.json, a run's config.json): the
#: largest committed record is about 60 kB.
MAX_JSON_BYTES = 64 << 20
#: Cap on an experiment config (TOML or JSON): the committed ones are about 2 kB.
MAX_CONFIG_BYTES = 1 << 20
#: Nesting depth allowed in JSON and TOML values (ltlcert's own files nest at most 6 deep).
MAX_DEPTH = 64

ErrorFactory = Callable[[str], LtlcertError]


def _factory(path: str | os.PathLike, error: ErrorFactory | None) -> ErrorFactory:
    return error if error is not None else (lambda m: ConfigError(f"{path}: {m}"))


def read_bytes(path: str | os.PathLike, limit: int, error: ErrorFactory | None = None,
               what: str = "the file") -> bytes:
    """The bytes of ``path``; refused if it is larger than ``limit`` bytes or unreadable."""
    fail = _factory(path, error)
    try:
        with open(path, "rb") as fh:
            size = os.fstat(fh.fileno()).st_size
            if size > limit:
                raise fail(f"{what} has {size} bytes, more than the {_size(limit)} "
                           f"ltlcert reads")
            data = fh.read(limit + 1)    # bounded also where st_size says nothing (a pipe)
    except OSError as e:
        raise fail(f"cannot read {what} ({e.strerror or e})") from e
    if len(data) > limit:
        raise fail(f"{what} has more than the {_size(limit)} ltlcert reads")
    return data


def read_text(path: str | os.PathLike, limit: int, error: ErrorFactory | None = None,
              what: str = "the file") -> str:
    """:func:`read_bytes` decoded as UTF-8 (refused naming the first bad byte)."""
    return decode_utf8(read_bytes(path, limit, error, what), _factory(path, error))


def decode_utf8(data: bytes, error: ErrorFactory) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise error(f"not a UTF-8 text file (byte {e.start}: {e.reason})") from None


def read_json(path: str | os.PathLike, limit: int = MAX_JSON_BYTES,
              error: ErrorFactory | None = None, what: str = "the file") -> Any:
    """The JSON value of ``path``: size cap, UTF-8, nesting at most :data:`MAX_DEPTH`.
    ``NaN`` and ``Infinity`` are read (Python's json writes them: an audit's undefined
    ratio, the spread of one seed), so a reader checks its numbers' ranges itself."""
    return loads_json(read_text(path, limit, error, what), _factory(path, error))


def loads_json(text: str, error: ErrorFactory) -> Any:
    """``json.loads`` with the checks of :func:`read_json`."""
    check_depth(text, error)
    try:
        return json.loads(text)
    except ValueError as e:      # JSONDecodeError
        raise error(f"not valid JSON ({_one_line(e)})") from None
    except RecursionError:       # the depth scan is exact for JSON; kept as a backstop
        raise error(f"nested more than {MAX_DEPTH} deep") from None


#: JSON and TOML string literals (and TOML comments): brackets inside them do not nest.
_STRINGS = re.compile(r'"""[\s\S]*?"""|\'\'\'[\s\S]*?\'\'\'|"(?:[^"\\\n]|\\.)*"'
                      r"|'[^'\n]*'|#[^\n]*")


def nesting_depth(text: str, opens: str = "[{", closes: str = "]}") -> int:
    """The deepest nesting of ``opens``/``closes`` brackets in ``text`` outside string
    literals (and TOML comments): linear time, no recursion."""
    stripped = _STRINGS.sub("", text)
    depth = best = 0
    table = {**{c: 1 for c in opens}, **{c: -1 for c in closes}}
    for c in re.findall(f"[{re.escape(opens + closes)}]", stripped):
        depth += table[c]
        best = max(best, depth)
    return best


def check_depth(text: str, error: ErrorFactory, limit: int = MAX_DEPTH) -> None:
    """Refuse ``text`` (``error(message)``) if its brackets nest deeper than ``limit``,
    before any recursive parser sees it."""
    depth = nesting_depth(text)
    if depth > limit:
        raise error(f"nested {depth} deep; at most {limit} levels are read")


def _size(n: int) -> str:
    return f"{n >> 20} MiB" if n >= 1 << 20 else f"{n} bytes"


def _one_line(e: BaseException) -> str:
    lines = str(e).strip().splitlines()
    return lines[0] if lines else type(e).__name__
