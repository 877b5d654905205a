"""The annotated LDBA of the paper: Algorithm 1 (b_i maps), traps, the V vector and E-sets.

Everything works on the automaton restricted to the realizable letters Σ_W (docs/design.md §2):
edges on other letters are never marked and never used to decide traps.

* **Algorithm 1**, sweep semantics: for each i, g(q) = 1 where q has an F_i edge on a
  realizable letter (those edges get b_i = 1; ``sweep[i, q] = 0``). Then in sweep k = 1, 2, …
  every q with g(q) = 0 marks each realizable letter edge and each ε-edge whose target had
  g = 1 *at the start of the sweep*, and if it marked one, g(q) = 1 and ``sweep[i, q] = k``.
  Marks therefore follow strict progress in backward distance to F_i; the result does not
  depend on the order of states; a self-loop is marked only when it is accepting.
  ``sweep[i, q] = -1`` where g stays 0.
* **Traps** (exact): q is a trap iff no accepting run over Σ_W starts in q, i.e. q cannot
  reach, by realizable letter edges and ε-edges, an SCC whose internal realizable edges meet
  every F_i. ``syntactic_trap[q]``: Algorithm 1's notion, g_i(q) = 0 for some i.
* **V vector**: an int bitmask v ∈ 1..2**m−1 (bit i ⇔ V[i] = 1), full at episode start;
  its tables have 2**m rows, so m ≤ :data:`MAX_ANNOTATED_ACC_SETS`.
  b(e) = OR_i (b_i(e) ∧ V[i]) with V before the update (Eq. (b)); taking an edge in F_i
  clears bit i, and an all-zero result resets to full.
* **E-sets** (Eq. (E)): the realizable letters on marked edges out of q under V, as cubes
  with the unrealizable letters as don't-cares. A marked ε-edge q → q' counts as the marked
  letter edges of q' it leads to (ε-closure; ε-edges go Q_N → Q_D only, so one level): without
  it a Q_N state whose only progress is an ε-jump would have an empty E, and R_p would pay
  r_n · 0, the best non-goal reward, wherever the robot is. So E is empty only at a trap.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

import numpy as np

from ltlcert.automata.explicit import accepting_sccs
from ltlcert.automata.guards import Cube, cubes_of
from ltlcert.automata.ldba import LDBA

__all__ = ["AnnotatedLDBA", "annotate", "exclusive_letters", "MAX_ANNOTATED_ACC_SETS"]

#: The V-vector tables (``marked``, ``next_v``, ``e_letters``) have 2**m rows of (n, 2**k)
#: entries, so annotation refuses more acceptance sets than this (each experiment config's
#: formula is co-safety: m = 1).
MAX_ANNOTATED_ACC_SETS = 16


def exclusive_letters(aps: Iterable[str], groups: Iterable[Iterable[str]]) -> np.ndarray:
    """Letters in which at most one proposition of each group holds (Spot's --exclusive-ap).

    Returns
    -------
    ndarray, shape (2**k,), bool
        Propositions of a group that are not in ``aps`` are ignored.
    """
    aps = tuple(aps)
    letters = np.arange(1 << len(aps))
    ok = np.ones(letters.size, dtype=bool)
    for group in groups:
        mask = 0
        for p in group:
            if p in aps:
                mask |= 1 << aps.index(p)
        held = np.zeros(letters.size, dtype=np.int64)
        for i in range(len(aps)):
            if mask >> i & 1:
                held += letters >> i & 1
        ok &= held <= 1
    return ok


@dataclass(frozen=True, eq=False)
class AnnotatedLDBA:
    """An LDBA with Algorithm 1's maps over Σ_W, exact traps and V-vector tables.

    Attributes
    ----------
    ldba : LDBA
    letters : ndarray (2**k,) bool — Σ_W.
    b : ndarray (m, n, 2**k) bool — b_i on letter edges (False on unrealizable letters).
    b_eps : ndarray (m, n_eps) bool — b_i on ε-edges, in the order of ``ldba.eps_edges()``.
    sweep : ndarray (m, n) int — sweep in which g_i(q) became 1 (0: has an F_i edge; -1: never).
    trap : ndarray (n,) bool — no accepting run over Σ_W from q.
    syntactic_trap : ndarray (n,) bool — g_i(q) = 0 for some i.
    """

    ldba: LDBA
    letters: np.ndarray
    b: np.ndarray
    b_eps: np.ndarray
    sweep: np.ndarray
    trap: np.ndarray
    syntactic_trap: np.ndarray
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def full(self) -> int:
        """The all-ones V (the start value)."""
        return (1 << self.ldba.n_acc) - 1

    def _cached(self, name: str, build):
        if name not in self._cache:
            arr = build()
            arr.setflags(write=False)
            self._cache[name] = arr
        return self._cache[name]

    def _v_bits(self) -> np.ndarray:
        """(2**m, m) bool: bit i of each V value."""
        m = self.ldba.n_acc
        return (np.arange(1 << m)[:, None] >> np.arange(m)[None, :] & 1).astype(bool)

    def marked(self) -> np.ndarray:
        """(2**m, n, 2**k) bool: b(e) under V = v (Eq. (b)); row v = 0 is all False."""
        return self._cached("marked", lambda: np.einsum(
            "vi,iqs->vqs", self._v_bits().astype(np.int8), self.b.astype(np.int8)) > 0)

    def marked_eps(self) -> np.ndarray:
        """(2**m, n_eps) bool: b on ε-edges under V = v."""
        return self._cached("marked_eps", lambda: (
            self._v_bits().astype(np.int8) @ self.b_eps.astype(np.int8)) > 0)

    def next_v(self) -> np.ndarray:
        """(2**m, n, 2**k) int: V after taking (q, σ) from V = v (clear F_i bits; 0 → full)."""
        def build():
            v = np.arange(1 << self.ldba.n_acc)[:, None, None]
            out = v & ~self.ldba.acc_bits()[None]
            return np.where(out == 0, self.full, out)
        return self._cached("next_v", build)

    def e_letters(self) -> np.ndarray:
        """(2**m, n, 2**k) bool: the letters of E under (q, v): realizable and marked, out of
        q or out of the target of a marked ε-edge of q (module docstring)."""
        def build():
            direct = self.marked() & self.letters[None, None, :]
            out = direct.copy()
            eps = self.ldba.eps_edges()
            if len(eps):
                via = self.marked_eps()[:, :, None] & direct[:, eps[:, 1]]
                np.logical_or.at(out, (slice(None), eps[:, 0]), via)
            return out
        return self._cached("e_letters", build)

    def e_cubes(self, q: int, v: int) -> list[Cube]:
        """E's letters at (q, v) as a DNF of cubes (pos_mask, neg_mask); Σ∖Σ_W don't-care."""
        key = ("cubes", q, v)
        if key not in self._cache:
            on = self.e_letters()[v, q]
            self._cache[key] = cubes_of(on, ~self.letters) if on.any() else []
        return self._cache[key]


def _algorithm1(aut: LDBA, letters: np.ndarray, i: int, eps: np.ndarray):
    """b_i on letter edges, b_i on ε-edges, and sweep_i (see the module docstring)."""
    acc = aut.acc[i] & letters[None, :]
    b = acc.copy()
    b_eps = np.zeros(len(eps), dtype=bool)
    sweep = np.where(acc.any(axis=1), 0, -1)
    k = 0
    while True:
        k += 1
        g = sweep >= 0
        new_letter = ~g[:, None] & g[aut.next] & letters[None, :]
        new_eps = ~g[eps[:, 0]] & g[eps[:, 1]] if len(eps) else np.zeros(0, dtype=bool)
        gained = new_letter.any(axis=1)
        if len(eps):
            np.logical_or.at(gained, eps[:, 0], new_eps)
        if not gained.any():
            return b, b_eps, sweep
        b |= new_letter
        b_eps |= new_eps
        sweep[gained] = k


def _traps(aut: LDBA, letters: np.ndarray, eps: np.ndarray) -> np.ndarray:
    ok = np.broadcast_to(letters[None, :], aut.next.shape)
    _, live = accepting_sccs(aut.next, aut.acc_bits(), aut.n_acc, ok)
    while True:  # backward closure over realizable letter edges and ε-edges
        new = live | (ok & live[aut.next]).any(axis=1)
        if len(eps):
            np.logical_or.at(new, eps[:, 0], live[eps[:, 1]])
        if (new == live).all():
            return ~live
        live = new


def annotate(ldba: LDBA, letters: np.ndarray | None = None) -> AnnotatedLDBA:
    """Annotate ``ldba`` over the realizable letters (default: all letters).

    Parameters
    ----------
    ldba : LDBA
    letters : ndarray (2**k,) bool, optional
        Σ_W, the letters the workspace can produce.

    Returns
    -------
    AnnotatedLDBA

    Example
    -------
    Example 1 of the paper, with a and b disjoint regions: the edge on ``a`` out of the
    initial state is marked, because ``a & b`` (the direct edge to acceptance) is not
    realizable.

    >>> from ltlcert.automata.translate import translate
    >>> aut = translate("F(a & F b)")
    >>> ann = annotate(aut, exclusive_letters(aut.aps, [["a", "b"]]))
    >>> bool(ann.b[0, aut.initial, 0b01]), int(ann.sweep[0, aut.initial])
    (True, 2)
    """
    from ltlcert.errors import AutomatonError

    L = ldba.n_letters
    w = np.ones(L, dtype=bool) if letters is None else np.asarray(letters, dtype=bool)
    if w.shape != (L,):
        raise AutomatonError(f"letters must have shape ({L},), got {w.shape}")
    if ldba.n_acc > MAX_ANNOTATED_ACC_SETS:
        raise AutomatonError(
            f"the LDBA has {ldba.n_acc} acceptance sets; annotation supports at most "
            f"{MAX_ANNOTATED_ACC_SETS} (its V-vector tables have 2**m rows)")
    eps = ldba.eps_edges()
    parts = [_algorithm1(ldba, w, i, eps) for i in range(ldba.n_acc)]
    b = np.stack([p[0] for p in parts])
    b_eps = np.stack([p[1] for p in parts]).reshape(ldba.n_acc, len(eps))
    sweep = np.stack([p[2] for p in parts])
    arrays = dict(letters=w.copy(), b=b, b_eps=b_eps, sweep=sweep, trap=_traps(ldba, w, eps),
                  syntactic_trap=(sweep < 0).any(axis=0))
    for arr in arrays.values():
        arr.setflags(write=False)
    return AnnotatedLDBA(ldba=ldba, **arrays)
