"""The limit-deterministic Büchi automaton (Definition 2 of the paper).

States are integers ``0..n-1``. With atomic propositions ``aps[0..k-1]`` a letter is an
integer bitmask (bit i ⇔ ``aps[i]`` holds), so the alphabet is ``range(2**k)``. The automaton
is stored as dense tables for speed:

* ``next[q, σ]`` — the unique letter successor of q (the automaton is complete: a state whose
  language is empty goes to a rejecting sink rather than having no successor);
* ``acc[i, q, σ]`` — whether the edge ``(q, σ, next[q, σ])`` belongs to the acceptance set F_i
  (transition-based generalized Büchi, m = ``acc.shape[0]`` ≥ 1 sets);
* ``eps[q]`` — the ε-successors of q (only from Q_N into Q_D);
* ``in_deterministic_part[q]`` — whether q ∈ Q_D.

Readable guards are derived from the tables when printing (see ``guards``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ltlcert.errors import AutomatonError

__all__ = ["LDBA", "check_ldba", "letter_of", "letter_set", "MAX_ACC_SETS",
           "check_acc_sets"]

#: Acceptance marks are int64 bitmasks (bit i ⇔ F_i) throughout the automata layer, and
#: shifts and ``(1 << m) - 1`` must stay clear of the sign bit: at most this many sets.
MAX_ACC_SETS = 62


def check_acc_sets(m: int, what: str, error=AutomatonError) -> None:
    """Raise ``error`` if ``what`` needs more acceptance sets than :data:`MAX_ACC_SETS`."""
    if m > MAX_ACC_SETS:
        raise error(f"{what} needs {m} acceptance sets; at most {MAX_ACC_SETS} are supported "
                    f"(marks are 64-bit masks)")


@dataclass(frozen=True, eq=False)
class LDBA:
    """A transition-based generalized Büchi LDBA over letters ``range(2**len(aps))``.

    Parameters
    ----------
    aps : tuple of str
        Atomic propositions; bit i of a letter is ``aps[i]``.
    initial : int
        The initial state q_0.
    next : ndarray, shape (n, 2**k), int
        ``next[q, σ]`` is the letter successor of q on σ.
    acc : ndarray, shape (m, n, 2**k), bool
        ``acc[i, q, σ]`` ⇔ ``(q, σ, next[q, σ]) ∈ F_i``.
    eps : tuple of tuple of int, length n
        ε-successors of each state.
    in_deterministic_part : ndarray, shape (n,), bool
        Membership of Q_D.
    state_names : tuple of str, optional
        Human-readable names (for example the formula a state stands for).
    """

    aps: tuple[str, ...]
    initial: int
    next: np.ndarray
    acc: np.ndarray
    eps: tuple[tuple[int, ...], ...]
    in_deterministic_part: np.ndarray
    state_names: tuple[str, ...] | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("next", "acc", "in_deterministic_part"):
            arr = np.ascontiguousarray(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "aps", tuple(self.aps))
        object.__setattr__(self, "eps", tuple(tuple(int(t) for t in e) for e in self.eps))

    @property
    def n_states(self) -> int:
        return int(self.next.shape[0])

    @property
    def n_letters(self) -> int:
        return int(self.next.shape[1])

    @property
    def n_acc(self) -> int:
        """m, the number of acceptance sets."""
        return int(self.acc.shape[0])

    @property
    def has_epsilon(self) -> bool:
        return any(self.eps)

    @property
    def is_deterministic(self) -> bool:
        """No ε-edges: a complete deterministic automaton."""
        return not self.has_epsilon

    def acc_bits(self) -> np.ndarray:
        """``bits[q, σ]`` = Σ_i 2**i · acc[i, q, σ]: the acceptance marks of each edge as a mask."""
        if "acc_bits" not in self._cache:
            check_acc_sets(self.n_acc, "this LDBA")  # wider masks would wrap silently
            weights = (1 << np.arange(self.n_acc, dtype=np.int64))[:, None, None]
            bits = (self.acc.astype(np.int64) * weights).sum(axis=0)
            bits.setflags(write=False)
            self._cache["acc_bits"] = bits
        return self._cache["acc_bits"]

    def accepting_sinks(self) -> np.ndarray:
        """(n,) bool: q has no ε-edge, loops on every letter, and its loop is in every F_i —
        a trace that reaches q satisfies the formula whatever it does next."""
        loops = (self.next == np.arange(self.n_states)[:, None]).all(axis=1)
        no_eps = np.array([not e for e in self.eps], dtype=bool)
        return loops & no_eps & self.acc.all(axis=(0, 2))

    @property
    def first_acceptance_satisfies(self) -> bool:
        """Every accepting edge is the loop of an accepting sink, so the first accepting edge
        of a trace already satisfies the formula (the automata of the paper's co-safety
        examples); false for recurrence formulas such as GF a ∧ GF b."""
        sinks = self.accepting_sinks()
        return bool(sinks[self.acc.any(axis=(0, 2))].all())

    def eps_edges(self) -> np.ndarray:
        """All ε-edges as an array of shape (n_eps, 2): rows ``[q, q']``."""
        pairs = [(q, t) for q, succ in enumerate(self.eps) for t in succ]
        return np.array(pairs, dtype=np.int64).reshape(-1, 2)

    def name(self, q: int) -> str:
        return self.state_names[q] if self.state_names else str(q)


def letter_of(aps: tuple[str, ...] | list[str], true_aps) -> int:
    """The letter (bitmask) in which exactly the propositions ``true_aps`` hold."""
    index = {p: i for i, p in enumerate(aps)}
    letter = 0
    for p in true_aps:
        if p not in index:
            raise AutomatonError(f"unknown atomic proposition {p!r}; known: {list(aps)}")
        letter |= 1 << index[p]
    return letter


def letter_set(aps: tuple[str, ...] | list[str], letter: int) -> frozenset[str]:
    """The propositions that hold in ``letter``."""
    return frozenset(p for i, p in enumerate(aps) if letter >> i & 1)


def check_ldba(aut: LDBA) -> None:
    """Check Definition 2 of the paper; raise :class:`AutomatonError` naming the violation.

    Checks: table shapes; 1 ≤ m ≤ :data:`MAX_ACC_SETS`; successors in range; a Q_D state's
    letter successors stay in Q_D and it has no ε-edge; a Q_N state's letter successors stay
    in Q_N; ε-edges go from Q_N to Q_D; acceptance marks only on edges inside Q_D. (Exactly
    one letter successor per state and letter holds by construction of the dense table.)
    """
    n, k = aut.n_states, len(aut.aps)
    if aut.next.ndim != 2 or aut.next.shape[1] != 1 << k:
        raise AutomatonError(f"next has shape {aut.next.shape}, expected ({n}, {1 << k})")
    if aut.acc.ndim != 3 or aut.acc.shape[1:] != aut.next.shape or aut.acc.dtype != bool:
        raise AutomatonError(f"acc has shape {aut.acc.shape} and dtype {aut.acc.dtype}, "
                             f"expected bool (m, {n}, {1 << k})")
    if aut.n_acc < 1:
        raise AutomatonError("an LDBA needs at least one acceptance set (m ≥ 1)")
    check_acc_sets(aut.n_acc, "the LDBA")
    if aut.in_deterministic_part.shape != (n,):
        raise AutomatonError("in_deterministic_part must have one entry per state")
    if len(aut.eps) != n:
        raise AutomatonError(f"eps has {len(aut.eps)} entries for {n} states")
    if not 0 <= aut.initial < n:
        raise AutomatonError(f"initial state {aut.initial} out of range 0..{n - 1}")
    if n and (aut.next.min() < 0 or aut.next.max() >= n):
        raise AutomatonError("a letter successor is out of range")
    det = aut.in_deterministic_part
    succ_det = det[aut.next]
    bad = np.argwhere(succ_det != det[:, None])
    if bad.size:
        q, s = map(int, bad[0])
        part = "Q_D" if det[q] else "Q_N"
        raise AutomatonError(f"state {q} ({part}) leaves its part on letter {s} "
                             f"to state {int(aut.next[q, s])}")
    for q, succ in enumerate(aut.eps):
        for t in succ:
            if not 0 <= t < n:
                raise AutomatonError(f"ε-successor {t} of state {q} out of range")
            if det[q] or not det[t]:
                raise AutomatonError(f"ε-edge {q} → {t} does not go from Q_N to Q_D")
    marked_outside = aut.acc.any(axis=0) & ~det[:, None]
    if marked_outside.any():
        q, s = map(int, np.argwhere(marked_outside)[0])
        raise AutomatonError(f"accepting edge from state {q} on letter {s} is not inside Q_D")
