"""An iterative parser for LTL in Spot's syntax (docs/ltl-and-automata.md).

Grammar, from the loosest to the tightest binding (Spot's ``parsetl.yy`` priorities):

========================  =====================================  =============
level                     operators                              associativity
========================  =====================================  =============
1                         ``->`` ``=>`` ``<->`` ``<=>``          right
2                         ``|`` ``||``                           left
3                         ``xor`` ``^``                          left
4                         ``&`` ``&&``                           left
5                         ``U`` ``R`` ``W`` ``M``                right
prefix (tightest)         ``!`` ``X`` ``F`` ``G`` ``[]`` ``<>``
========================  =====================================  =============

Atoms: ``true`` ``false`` ``1`` ``0``; atomic propositions are identifiers that start with a
lowercase letter or ``_`` (letters, digits, ``_``), or double-quoted strings (``\\"`` and
``\\\\`` are the only escapes). A word that starts with an uppercase letter is read as a run
of operator letters followed by an operand, so ``GFa`` is ``G(F(a))``, ``Xtrue`` is
``X(true)`` and ``aUb`` (lowercase start) is one proposition.

The parser is a shunting-yard loop with explicit stacks, so nesting depth is limited only by
memory, never by Python's recursion limit.
"""

from __future__ import annotations

from typing import NamedTuple

from ltlcert.errors import LTLSyntaxError
from ltlcert.ltl.syntax import (
    AP, FALSE, TRUE, And, Equiv, Finally, Formula, Globally, Implies, Next, Not, Or,
    Release, StrongRelease, Until, WeakUntil, Xor,
)

__all__ = ["parse", "BINARY_PRECEDENCE", "RIGHT_ASSOCIATIVE", "MAX_FORMULA_LENGTH"]

#: Longest formula text parsed (checked before the first token): 100,000 characters parse in
#: about half a second; the largest formula of the tests and benchmarks has a few hundred.
MAX_FORMULA_LENGTH = 100_000

#: Binding strength of each binary connective (higher binds tighter); unary operators bind
#: tighter than all of them.
BINARY_PRECEDENCE: dict[type, int] = {
    Implies: 1, Equiv: 1, Or: 2, Xor: 3, And: 4,
    Until: 5, Release: 5, WeakUntil: 5, StrongRelease: 5,
}
#: Precedence levels whose operators group to the right.
RIGHT_ASSOCIATIVE = frozenset({1, 5})

_SYMBOLS: tuple[tuple[str, str, object], ...] = (
    # Longest first, so "<->" wins over "<>" and "&&" over "&".
    ("<->", "bin", Equiv), ("<=>", "bin", Equiv), ("->", "bin", Implies),
    ("=>", "bin", Implies), ("<>", "un", Finally), ("[]", "un", Globally),
    ("&&", "bin", And), ("||", "bin", Or), ("&", "bin", And), ("|", "bin", Or),
    ("^", "bin", Xor), ("!", "un", Not), ("(", "lp", None), (")", "rp", None),
)
_OPERATOR_LETTERS = {"X": ("un", Next), "F": ("un", Finally), "G": ("un", Globally),
                     "U": ("bin", Until), "R": ("bin", Release), "W": ("bin", WeakUntil),
                     "M": ("bin", StrongRelease)}
_KEYWORDS = {"true": ("atom", TRUE), "false": ("atom", FALSE), "xor": ("bin", Xor)}


class _Token(NamedTuple):
    kind: str  # "atom" | "un" | "bin" | "lp" | "rp" | "end"
    value: object  # a Formula for atoms, a node class for operators
    pos: int
    text: str


def _is_word_char(c: str) -> bool:
    return c.isascii() and (c.isalnum() or c == "_")


def _lex_word(text: str, start: int, end: int) -> list[_Token]:
    """Tokens of the identifier-like word ``text[start:end]``."""
    word = text[start:end]
    if word[0].islower() or word[0] == "_":
        kind, value = _KEYWORDS.get(word, ("atom", None))
        return [_Token(kind, AP(word) if value is None else value, start, word)]
    tokens = []
    i = start
    while i < end and text[i] in _OPERATOR_LETTERS:
        kind, cls = _OPERATOR_LETTERS[text[i]]
        tokens.append(_Token(kind, cls, i, text[i]))
        i += 1
    if i < end:
        rest = text[i:end]
        if rest[0].isupper():
            raise LTLSyntaxError(
                f"unknown operator or proposition {text[start:end]!r}: atomic propositions "
                f'start with a lowercase letter or "_" (quote other names: "{rest}")', text, i)
        tokens.extend(_lex_word(text, i, end) if not rest[0].isdigit()
                      else _lex_number(text, i, end))
    return tokens


def _lex_number(text: str, start: int, end: int) -> list[_Token]:
    word = text[start:end]
    if word == "1":
        return [_Token("atom", TRUE, start, word)]
    if word == "0":
        return [_Token("atom", FALSE, start, word)]
    raise LTLSyntaxError(f"unexpected {word!r}: the only numbers are the constants 1 and 0",
                         text, start)


def _lex_quoted(text: str, start: int) -> tuple[_Token, int]:
    chars: list[str] = []
    i = start + 1
    while i < len(text):
        c = text[i]
        if c == '"':
            if not chars:
                raise LTLSyntaxError("empty atomic proposition \"\"", text, start)
            return _Token("atom", AP("".join(chars)), start, text[start:i + 1]), i + 1
        if c == "\\" and i + 1 < len(text) and text[i + 1] in '"\\':
            i += 1
            c = text[i]
        chars.append(c)
        i += 1
    raise LTLSyntaxError('unterminated quoted proposition: add the closing "', text, start)


def _tokens(text: str) -> list[_Token]:
    tokens: list[_Token] = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c.isspace():
            i += 1
            continue
        if c == '"':
            tok, i = _lex_quoted(text, i)
            tokens.append(tok)
            continue
        if _is_word_char(c):
            j = i
            while j < n and _is_word_char(text[j]):
                j += 1
            if c.isdigit():
                # Digits end a number; "1a" is the constant 1 followed by a.
                j = i
                while j < n and text[j].isdigit():
                    j += 1
                tokens.extend(_lex_number(text, i, j))
            else:
                tokens.extend(_lex_word(text, i, j))
            i = j
            continue
        for sym, kind, value in _SYMBOLS:
            if text.startswith(sym, i):
                tokens.append(_Token(kind, value, i, sym))
                i += len(sym)
                break
        else:
            raise LTLSyntaxError(f"unexpected character {c!r}", text, i)
    tokens.append(_Token("end", None, n, ""))
    return tokens


def _describe(tok: _Token) -> str:
    return "the end of the formula" if tok.kind == "end" else repr(tok.text)


def parse(text: str) -> Formula:
    """Parse an LTL formula written in Spot's syntax (see the module docstring).

    Parameters
    ----------
    text : str
        The formula, e.g. ``"G(a -> F b) & !c U d"``.

    Returns
    -------
    Formula
        The interned AST; binary chains follow the associativity of the table above.

    Raises
    ------
    LTLSyntaxError
        With the 0-based character ``position`` of the problem and a caret under it; also
        for a text longer than :data:`MAX_FORMULA_LENGTH` (before any parsing).

    Example
    -------
    >>> parse("a U b U c") is parse("a U (b U c)")
    True
    """
    if not isinstance(text, str):
        raise TypeError(f"parse() takes a str, got {type(text).__name__}")
    if len(text) > MAX_FORMULA_LENGTH:
        raise LTLSyntaxError(f"the formula has {len(text)} characters; at most "
                             f"{MAX_FORMULA_LENGTH} are parsed", text, MAX_FORMULA_LENGTH)
    out: list[Formula] = []
    ops: list[_Token] = []  # pending "un", "bin" and "lp" tokens

    def reduce() -> None:
        op = ops.pop()
        if op.kind == "un":
            out[-1] = op.value(out[-1])
        else:
            right = out.pop()
            out[-1] = op.value(out[-1], right)

    expect_operand = True
    for tok in _tokens(text):
        if expect_operand:
            if tok.kind == "atom":
                out.append(tok.value)
                expect_operand = False
            elif tok.kind in ("un", "lp"):
                ops.append(tok)
            else:
                raise LTLSyntaxError(f"expected a formula but found {_describe(tok)}",
                                     text, tok.pos)
        elif tok.kind == "bin":
            prec = BINARY_PRECEDENCE[tok.value]
            right = prec in RIGHT_ASSOCIATIVE
            while ops and ops[-1].kind != "lp" and (
                    ops[-1].kind == "un" or BINARY_PRECEDENCE[ops[-1].value] > prec
                    or (BINARY_PRECEDENCE[ops[-1].value] == prec and not right)):
                reduce()
            ops.append(tok)
            expect_operand = True
        elif tok.kind == "rp":
            while ops and ops[-1].kind != "lp":
                reduce()
            if not ops:
                raise LTLSyntaxError("unmatched ')'", text, tok.pos)
            ops.pop()
        elif tok.kind == "end":
            while ops and ops[-1].kind != "lp":
                reduce()
            if ops:
                raise LTLSyntaxError("unclosed '(': add a matching ')'", text, ops[-1].pos)
        else:
            raise LTLSyntaxError(
                f"expected a binary operator or ')' but found {_describe(tok)}", text, tok.pos)
    return out[0]
