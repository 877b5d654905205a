"""The work budget of one translation: what bounds its time and memory.

``max_states`` bounds the states of every intermediate automaton, but a state can cost a
lot: with k propositions each state has 2**k letters, and a tableau state expands per
letter into alternatives whose number is a product over its conjuncts (the five-pair
strong-fairness formula has 243 alternatives per letter on 1,024 letters). So every
construction also pays into one :class:`Work` counter per translation, in *steps*: one step
per edge created, visited or stored (a tableau alternative, a subset member's edge followed,
a row entry of an explicit automaton, a product edge). Time is about linear in the steps and
memory at most linear (every stored edge was paid for when it was created), so a
translation that stays within ``max_work`` steps stays within a few seconds and a few hundred
MB; one that would not raises :class:`~ltlcert.errors.TranslationLimitError` at the point it
runs out. The count is deterministic: the same formula and limits give the same outcome on
every machine.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from contextvars import ContextVar

from ltlcert.errors import TranslationLimitError

__all__ = ["Work", "MAX_WORK", "MAX_SECONDS", "charge", "current"]

MAX_WORK = 8_000_000
"""Default step budget: a few seconds of Python (0.5–3 µs a step). The translations of every
formula in the test suite and the benchmark need far less (the largest, the six-pair
``GF a_i <-> GF b_i`` conjunction of the fuzz families, 1.3 million)."""

MAX_SECONDS = 8.0
"""Default wall-clock backstop: steps differ in cost (a tableau alternative over large
obligation sets costs more than a table entry), so the clock is also read every
:data:`CLOCK_EVERY` steps, and after parsing and simplifying. Unlike the step count it
depends on the machine and its load (a formula near the limit can pass in one run and be
refused in another), which is why it is the backstop and not the budget; 8 s leaves room for
the post-processing that follows the last step within a 10 s bound."""

CLOCK_EVERY = 4_000
"""Steps between two reads of the clock (a few ms)."""


class Work:
    """A step counter that raises :class:`TranslationLimitError` past ``limit`` steps or
    ``seconds`` of wall-clock time (None: no clock).

    A child (``Work(limit, parent)``) has its own, smaller limit for a cheap attempt whose
    failure is not an error, and pays every step into its parent as well.
    """

    __slots__ = ("limit", "used", "parent", "seconds", "deadline", "check_at")

    def __init__(self, limit: int = MAX_WORK, parent: "Work | None" = None,
                 seconds: float | None = None):
        if limit < 1:
            raise TranslationLimitError(f"max_work must be positive, got {limit}")
        if seconds is not None and not seconds > 0:
            raise TranslationLimitError(f"max_seconds must be positive, got {seconds}")
        self.limit = limit
        self.used = 0
        self.parent = parent
        self.seconds = seconds
        self.deadline = None if seconds is None else time.monotonic() + seconds
        self.check_at = CLOCK_EVERY

    def charge(self, steps: int, what: str = "the translation") -> None:
        """Pay ``steps``; raise once the total (or the parent's) exceeds its limit."""
        self.used += steps
        if self.parent is not None:
            self.parent.charge(steps, what)
        if self.used > self.limit:
            raise TranslationLimitError(
                f"{what} needs more than max_work={self.limit} steps (edges built or "
                f"visited); raise --max-work or simplify the formula")
        if self.deadline is not None and self.used >= self.check_at:
            self.check_at = self.used + CLOCK_EVERY
            self.check_clock(what)

    def check_clock(self, what: str = "the translation") -> None:
        """Raise if ``max_seconds`` have passed (and on the parent's clock), whatever the
        step count: for phases whose cost is not counted in steps."""
        if self.parent is not None:
            self.parent.check_clock(what)
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise TranslationLimitError(
                f"{what} took more than max_seconds={self.seconds:g} (after "
                f"{self.used} steps); raise --max-seconds or simplify the formula")


_CURRENT: ContextVar[Work | None] = ContextVar("ltlcert_translation_work", default=None)


@contextmanager
def current(work: Work):
    """Make ``work`` the budget that :func:`charge` pays into (for code, such as the
    state-formula algebra of :mod:`~ltlcert.automata.derivative`, that is shared by every
    construction and has no context argument)."""
    token = _CURRENT.set(work)
    try:
        yield work
    finally:
        _CURRENT.reset(token)


def charge(steps: int, what: str = "the translation") -> None:
    """Pay into the current translation's budget, if there is one."""
    work = _CURRENT.get()
    if work is not None:
        work.charge(steps, what)
