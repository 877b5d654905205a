"""Plain-text helpers of the CLI: help texts without reStructuredText markup, and tables.

Module docstrings double as help texts (``description=__doc__``) and keep their markup for
readers of the source; :func:`plain` removes it where argparse shows them.
"""

from __future__ import annotations

import argparse
import re
from typing import Any, Sequence

__all__ = ["plain", "plain_help", "table", "cell"]

_ROLE = re.compile(r":[a-z]+:`(?:([^`<]*?)\s*<[^`>]*>|~?([^`]*?))`")
_LITERAL = re.compile(r"``(.+?)``", re.S)


def plain(text: str | None) -> str | None:
    """``x`` → x; :class:`~a.b.C` → C; :func:`a.b` → a.b; :ref:`text <target>` → text."""
    if not text:
        return text

    def role(m: re.Match) -> str:
        if m.group(1) is not None:
            return m.group(1)
        target = m.group(2)
        return target.rsplit(".", 1)[-1] if m.group(0).split("`")[1].startswith("~") \
            else target

    return _LITERAL.sub(r"\1", _ROLE.sub(role, text))


def plain_help(parser: argparse.ArgumentParser) -> None:
    """Apply :func:`plain` to a parser's description, epilog and help texts, and to its
    subcommands' (recursively)."""
    parser.description = plain(parser.description)
    parser.epilog = plain(parser.epilog)
    for action in parser._actions:
        if action.help not in (None, argparse.SUPPRESS):
            action.help = plain(action.help)
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                choice.help = plain(choice.help)
            for sub in {id(p): p for p in action.choices.values()}.values():
                plain_help(sub)


def cell(value: Any) -> str:
    """A table cell: – for None, yes/no for booleans, 4 significant digits for floats."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]], indent: str = "  ") -> str:
    """A plain-text table: a header line, a rule, one line per row; the first column is
    left-aligned, the others right-aligned."""
    cells = [list(headers)] + [[cell(v) for v in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]

    def line(r: list[str]) -> str:
        return indent + "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                                  for i, (c, w) in enumerate(zip(r, widths))).rstrip()

    rule = indent + "  ".join("-" * w for w in widths)
    return "\n".join([line(cells[0]), rule, *map(line, cells[1:])])
