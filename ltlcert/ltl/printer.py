"""Print formulas in Spot's syntax with the fewest parentheses that parse back to the same tree.

``parse(to_string(f)) is f`` for every formula: parentheses are added exactly where the
precedence and associativity of :mod:`ltlcert.ltl.parser` would otherwise regroup the tree.
The printer is iterative (an explicit stack of pieces), so any depth prints.
"""

from __future__ import annotations

import re

from ltlcert.ltl.parser import BINARY_PRECEDENCE, RIGHT_ASSOCIATIVE
from ltlcert.ltl.syntax import AP, Const, Formula, Not

__all__ = ["to_string", "ap_to_string"]

_UNARY_LEVEL = 6
_ATOM_LEVEL = 7
_PLAIN_AP = re.compile(r"[a-z_][A-Za-z0-9_]*\Z")
_RESERVED = frozenset({"true", "false", "xor"})


def ap_to_string(name: str) -> str:
    """An AP name as the parser reads it back: bare when it is a plain identifier, else quoted."""
    if _PLAIN_AP.match(name) and name not in _RESERVED:
        return name
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _level(f: Formula) -> int:
    if isinstance(f, (AP, Const)):
        return _ATOM_LEVEL
    return BINARY_PRECEDENCE.get(type(f), _UNARY_LEVEL)


def _atom_text(f: Formula) -> str:
    if isinstance(f, Const):
        return "true" if f.value else "false"
    return ap_to_string(f.name)


def to_string(formula: Formula, *, full_parens: bool = False) -> str:
    """Spot-syntax text of ``formula``.

    Parameters
    ----------
    formula : Formula
    full_parens : bool
        Parenthesise every operand that is not an atom (unambiguous for other tools).

    Returns
    -------
    str
        For example ``"G(a -> Fb) & (c U d)"``; binary operators are spaced, unary operators
        are written like Spot's (``!a``, ``Fa``, ``GFa``, ``X(a | b)``, ``F true``).
    """
    parts: list[str] = []
    stack: list[Formula | str] = [formula]

    def push(child: Formula, parens: bool) -> None:
        # The stack is LIFO: push the closing piece first.
        if parens:
            stack.extend((")", child, "("))
        else:
            stack.append(child)

    while stack:
        item = stack.pop()
        if isinstance(item, str):
            parts.append(item)
            continue
        level = _level(item)
        if level == _ATOM_LEVEL:
            parts.append(_atom_text(item))
        elif level == _UNARY_LEVEL:
            child = item.arg
            parens = _level(child) < _UNARY_LEVEL or (full_parens and
                                                       _level(child) != _ATOM_LEVEL)
            # The space is for readability only: "Ftrue" lexes as F(true) here and in Spot
            # (whose lexer starts a proposition with F/G/X only before a digit, as in "F1").
            gap = " " if isinstance(child, Const) and not isinstance(item, Not) else ""
            parts.append(item.symbol + gap)
            push(child, parens)
        else:
            left, right = item.left, item.right
            ll, rl = _level(left), _level(right)
            if level in RIGHT_ASSOCIATIVE:
                lp, rp = ll <= level, rl < level
            else:
                lp, rp = ll < level, rl <= level
            if full_parens:
                lp, rp = ll != _ATOM_LEVEL, rl != _ATOM_LEVEL
            push(right, rp)
            stack.append(f" {item.symbol} ")
            push(left, lp)
    return "".join(parts)
