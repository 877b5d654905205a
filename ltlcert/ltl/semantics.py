"""Exact LTL semantics on lasso words ``prefix · loop^ω``.

A lasso word has finitely many distinct suffixes: position i (0 ≤ i < n = |prefix| + |loop|)
stands for the suffix starting at i, and its successor is i + 1, except that the last position
closes back to |prefix|. On this one-successor graph every temporal operator is a fixpoint of
its one-step expansion (least for U and M, greatest for R and W), exactly as in CTL model
checking of a single path. Each subformula's truth values over the n positions are kept as one
Python integer (bit i ⇔ holds at i), so a step is a shift and fixpoints take ≤ n + 1 rounds.
"""

from __future__ import annotations

from typing import Collection, Sequence

from ltlcert.ltl.syntax import (
    AP, And, Const, Equiv, Finally, Formula, Globally, Implies, Next, Not, Or, Release,
    StrongRelease, Until, WeakUntil, Xor, postorder,
)

__all__ = ["holds", "evaluate", "check_letters"]


def check_letters(word: Sequence[Collection[str]], what: str) -> None:
    """Refuse a ``str`` letter: iterating it would silently read ``"ab"`` as ``{"a", "b"}``."""
    for i, letter in enumerate(word):
        if isinstance(letter, str):
            raise TypeError(f"{what}[{i}] is the str {letter!r}; a letter is a collection of "
                            f"AP names, e.g. {{{letter!r}}}")


def evaluate(formula: Formula, prefix: Sequence[Collection[str]],
             loop: Sequence[Collection[str]]) -> int:
    """Truth of ``formula`` at every position of the lasso, as a bitmask.

    Returns
    -------
    int
        Bit i is set ⇔ the suffix of ``prefix · loop^ω`` starting at position i satisfies the
        formula, for 0 ≤ i < len(prefix) + len(loop).
    """
    if len(loop) == 0:
        raise ValueError("the loop of a lasso word must be non-empty")
    check_letters(prefix, "prefix")
    check_letters(loop, "loop")
    word = [frozenset(x) for x in (*prefix, *loop)]
    n, start = len(word), len(prefix)
    full = (1 << n) - 1

    def step(v: int) -> int:
        # bit i of the result = bit succ(i) of v; succ(n-1) = start.
        return (v >> 1) | (((v >> start) & 1) << (n - 1))

    def lfp(base: int, guard: int) -> int:
        # Least v with v = base | (guard & step(v)).
        v = base
        while True:
            w = base | (guard & step(v))
            if w == v:
                return v
            v = w

    def gfp(base: int, guard: int) -> int:
        # Greatest v with v = base & (guard | step(v)).
        v = full
        while True:
            w = base & (guard | step(v))
            if w == v:
                return v
            v = w

    val: dict[Formula, int] = {}
    for f in postorder(formula):
        if isinstance(f, Const):
            v = full if f.value else 0
        elif isinstance(f, AP):
            v = sum(1 << i for i, letter in enumerate(word) if f.name in letter)
        elif isinstance(f, Not):
            v = full & ~val[f.arg]
        elif isinstance(f, Next):
            v = step(val[f.arg])
        elif isinstance(f, Finally):
            v = lfp(val[f.arg], full)
        elif isinstance(f, Globally):
            v = gfp(val[f.arg], 0)
        else:
            l, r = val[f.left], val[f.right]
            if isinstance(f, And):
                v = l & r
            elif isinstance(f, Or):
                v = l | r
            elif isinstance(f, Implies):
                v = (full & ~l) | r
            elif isinstance(f, Equiv):
                v = full & ~(l ^ r)
            elif isinstance(f, Xor):
                v = l ^ r
            elif isinstance(f, Until):          # r | (l & X(l U r)), least
                v = lfp(r, l)
            elif isinstance(f, WeakUntil):      # r | (l & X(l W r)), greatest
                v = gfp(l | r, r)
            elif isinstance(f, Release):        # r & (l | X(l R r)), greatest
                v = gfp(r, l)
            elif isinstance(f, StrongRelease):  # r & (l | X(l M r)), least
                v = lfp(l & r, r)
            else:  # pragma: no cover - every node class is handled above
                raise TypeError(f"unknown formula node {type(f).__name__}")
        val[f] = v
    return val[formula]


def holds(formula: Formula, prefix: Sequence[Collection[str]],
          loop: Sequence[Collection[str]]) -> bool:
    """Whether the infinite word ``prefix · loop^ω`` satisfies ``formula`` (exact).

    Parameters
    ----------
    formula : Formula
    prefix, loop : sequences of collections of AP names
        Each letter is the set of propositions that hold; ``loop`` must be non-empty.
        Propositions not in the formula are ignored.

    Example
    -------
    >>> from ltlcert.ltl import parse
    >>> holds(parse("GF a"), [], [{"a"}, set()])
    True
    """
    return bool(evaluate(formula, prefix, loop) & 1)
