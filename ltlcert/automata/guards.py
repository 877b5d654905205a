"""Readable guards: Boolean functions over letters as small unions of cubes.

A guard over ``k`` atomic propositions is a set of letters, given as a dense truth table
``on`` of shape (2**k,) (letter σ is the bitmask of the propositions that hold). For output it
is written as a disjunction of cubes; a cube is ``(pos_mask, neg_mask)``: the conjunction of
the propositions in ``pos_mask`` and the negations of those in ``neg_mask``. ``(0, 0)`` is
``true``; the empty list is ``false``.

:func:`cubes_of` computes the prime implicants by Quine–McCluskey (with don't-cares, which
may be covered or not) and then covers the required letters with the essential primes and a
greedy choice of the rest, which is exact enough for the small k of automata guards. From
:data:`ISOP_APS` propositions on, where Quine–McCluskey's up to 3**k implicants take seconds
per guard (the five-pair strong-fairness automaton over 10 propositions took 16 s to write
as HOA), it uses Minato–Morreale's irredundant sum of products instead (S. Minato, "Fast
generation of prime-irredundant covers from binary decision diagrams", IEICE Trans.
Fundamentals, 1993), recursive on the truth table halves: every cube is prime within the
recursion and none is redundant, and it runs in time about linear in 2**k per level.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ltlcert.ltl.printer import ap_to_string

__all__ = ["Cube", "cubes_of", "cube_letters", "cubes_letters", "guard_to_string",
           "guard_to_hoa", "MAX_GUARD_APS"]

Cube = tuple[int, int]
#: Largest number of propositions :func:`cubes_of` accepts.
MAX_GUARD_APS = 16
#: From this many propositions on, :func:`cubes_of` uses the ISOP cover (module docstring).
ISOP_APS = 7


def cube_letters(cube: Cube, k: int) -> np.ndarray:
    """The letters of ``cube`` over ``k`` propositions, shape (2**k,) bool."""
    pos, neg = cube
    letters = np.arange(1 << k)
    return ((letters & pos) == pos) & ((letters & neg) == 0)


def cubes_letters(cubes: Sequence[Cube], k: int) -> np.ndarray:
    """The letters of the union of ``cubes``, shape (2**k,) bool."""
    out = np.zeros(1 << k, dtype=bool)
    for cube in cubes:
        out |= cube_letters(cube, k)
    return out


def _k_of(on: np.ndarray) -> int:
    n = on.shape[0] if on.ndim == 1 else -1
    k = n.bit_length() - 1
    if n < 1 or 1 << k != n:
        raise ValueError(f"a guard table must have shape (2**k,), got {on.shape}")
    if k > MAX_GUARD_APS:
        raise ValueError(f"guards over more than {MAX_GUARD_APS} propositions are not supported")
    return k


def _prime_implicants(allowed: set[int], k: int) -> list[tuple[int, int]]:
    """Prime implicants ``(value, free_mask)`` of the letter set ``allowed`` (Quine–McCluskey)."""
    primes: list[tuple[int, int]] = []
    level = {(v, 0) for v in allowed}
    while level:
        merged: set[tuple[int, int]] = set()
        nxt: set[tuple[int, int]] = set()
        for value, free in level:
            for i in range(k):
                bit = 1 << i
                if free & bit or value & bit:
                    continue
                partner = (value | bit, free)
                if partner in level:
                    nxt.add((value, free | bit))
                    merged.add((value, free))
                    merged.add(partner)
        primes.extend(level - merged)
        level = nxt
    return primes


def _cube_sort_key(cube: Cube, k: int) -> tuple:
    # Literals in proposition order, positive before negative before absent.
    pos, neg = cube
    return tuple(0 if pos >> i & 1 else 1 if neg >> i & 1 else 2 for i in range(k))


def cubes_of(on: np.ndarray, dont_care: np.ndarray | None = None) -> list[Cube]:
    """A small DNF of the letter set ``on``: prime implicants covering it.

    Parameters
    ----------
    on : ndarray, shape (2**k,), bool
        Letters that must satisfy the guard.
    dont_care : ndarray, shape (2**k,), bool, optional
        Letters that may or may not satisfy it (for example letters no state can produce).

    Returns
    -------
    list of Cube
        ``(pos_mask, neg_mask)`` pairs, in a canonical order; their union contains every
        letter of ``on`` and none outside ``on | dont_care``. ``[]`` is false, ``[(0, 0)]``
        true.
    """
    on = np.asarray(on, dtype=bool)
    k = _k_of(on)
    dc = np.zeros_like(on) if dont_care is None else np.asarray(dont_care, dtype=bool)
    if dc.shape != on.shape:
        raise ValueError(f"dont_care has shape {dc.shape}, expected {on.shape}")
    if not on.any():
        return []
    members = np.flatnonzero(on)
    if not dc.any() and _is_cube(members):    # the unique minimal cover, found directly
        full = (1 << k) - 1
        care = full & ~(int(np.bitwise_and.reduce(members)) ^ int(np.bitwise_or.reduce(members)))
        value = int(members[0]) & care
        return [(value, care & ~value)]
    if k >= ISOP_APS:
        return sorted(_isop(on, on | dc, k)[0], key=lambda c: _cube_sort_key(c, k))
    allowed = {int(x) for x in np.flatnonzero(on | dc)}
    full = (1 << k) - 1
    primes = sorted(_prime_implicants(allowed, k), key=lambda p: (-bin(p[1]).count("1"), p))
    values = np.array([v for v, _ in primes], dtype=np.int64)
    free = np.array([f for _, f in primes], dtype=np.int64)
    letters = np.arange(1 << k, dtype=np.int64)
    # covers[i, x]: prime i contains required letter x.
    covers = ((letters[None, :] & ~free[:, None]) == values[:, None]) & on[None, :]
    chosen: list[int] = []
    # Essential primes: the only cover of some required letter.
    holders = covers.sum(axis=0)
    for x in np.flatnonzero(holders == 1):
        i = int(np.argmax(covers[:, x]))
        if i not in chosen:
            chosen.append(i)
    left = on & ~covers[chosen].any(axis=0)
    while left.any():
        # Greedy: most uncovered letters; ties go to fewer literals (primes are sorted so).
        best = int(np.argmax(covers[:, left].sum(axis=1)))
        chosen.append(best)
        left &= ~covers[best]
    # Drop any chosen cube that the others already cover (smallest first).
    for i in sorted(chosen, key=lambda i: int(covers[i].sum())):
        others = [j for j in chosen if j != i]
        if others and not (covers[i] & ~covers[others].any(axis=0)).any():
            chosen.remove(i)
    cubes = []
    for i in chosen:
        value, free = primes[i]
        care = full & ~free
        cubes.append((value & care, care & ~value))
    return sorted(cubes, key=lambda c: _cube_sort_key(c, k))


def _is_cube(members: np.ndarray) -> bool:
    """Whether the sorted letters ``members`` are exactly one cube: the bits on which they
    differ are free, and all 2**free combinations occur."""
    free = int(np.bitwise_and.reduce(members)) ^ int(np.bitwise_or.reduce(members))
    return members.size == 1 << bin(free).count("1")


def _isop(lower: np.ndarray, upper: np.ndarray, k: int) -> tuple[list[Cube], np.ndarray]:
    """Irredundant cubes C with lower ⊆ ∪C ⊆ upper over propositions 0..k-1, and ∪C.

    Split on the top proposition v (the high half of the table is v = 1): cubes that need
    ¬v cover what v = 1 cannot, cubes that need v likewise, and the rest is covered by
    cubes free of v inside upper's both halves.
    """
    if not lower.any():
        return [], np.zeros_like(lower)
    if upper.all():
        return [(0, 0)], np.ones_like(lower)
    members = np.flatnonzero(upper)
    if members.size <= 64 and _is_cube(members):      # upper is one cube: it covers lower
        free = int(np.bitwise_and.reduce(members)) ^ int(np.bitwise_or.reduce(members))
        care = ((1 << k) - 1) & ~free
        value = int(members[0]) & care
        return [(value, care & ~value)], upper.copy()
    v = k - 1
    half, bit = 1 << v, 1 << v
    l0, l1, u0, u1 = lower[:half], lower[half:], upper[:half], upper[half:]
    c0, cov0 = _isop(l0 & ~u1, u0, v)
    c1, cov1 = _isop(l1 & ~u0, u1, v)
    cs, covs = _isop((l0 & ~cov0) | (l1 & ~cov1), u0 & u1, v)
    cubes = [(p, n | bit) for p, n in c0] + [(p | bit, n) for p, n in c1] + cs
    return cubes, np.concatenate([cov0 | covs, cov1 | covs])


def _literals(cube: Cube, names: Sequence[str]) -> list[str]:
    pos, neg = cube
    out = []
    for i, name in enumerate(names):
        if pos >> i & 1:
            out.append(name)
        elif neg >> i & 1:
            out.append("!" + name)
    return out


def guard_to_string(cubes: Sequence[Cube], aps: Sequence[str]) -> str:
    """Spot syntax of a union of cubes: ``"a & !b | c"``, ``"true"``, ``"false"``.

    Propositions are quoted where the LTL parser needs it, so the text parses with
    :func:`ltlcert.ltl.parse`.
    """
    if not cubes:
        return "false"
    names = [ap_to_string(p) for p in aps]
    terms = [" & ".join(_literals(c, names)) or "true" for c in cubes]
    return "true" if "true" in terms else " | ".join(terms)


def guard_to_hoa(cubes: Sequence[Cube]) -> str:
    """HOA label syntax (propositions by index): ``"0&!1 | 2"``, ``"t"``, ``"f"``."""
    if not cubes:
        return "f"
    width = max((max(p, n).bit_length() for p, n in cubes), default=0)
    names = [str(i) for i in range(width)]
    terms = ["&".join(_literals(c, names)) or "t" for c in cubes]
    return "t" if "t" in terms else " | ".join(terms)
