"""Explicit automata under construction, and the post-processing every translation ends with.

:class:`Raw` is the mutable-free intermediate form (dense ``next`` and acceptance-mark tables,
ε-lists, the Q_D flags, state names) that the constructions of :mod:`translate` build with
:func:`explore` and hand to :func:`postprocess`, which

1. removes unreachable states;
2. merges every state with an empty language (no path to an SCC whose internal edges carry
   every acceptance mark) into one rejecting sink per part (Q_N and Q_D each need their own
   sink when both reach one: Definition 2 forbids letter edges between the parts);
3. drops acceptance marks on edges that lie in no accepting SCC (no run sees them infinitely
   often, so the language is unchanged);
4. merges bisimilar states (Moore-style partition refinement over the signature
   ⟨part, successor blocks per letter, marks per letter, ε-successor blocks⟩; bisimilar
   states have equal languages, so this is sound, and for a deterministic automaton whose
   marks sit only on an accepting sink's loop — co-safety — it is DFA minimisation);
5. numbers the states in breadth-first order from the initial state.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from itertools import product as cartesian
from typing import Callable, Hashable, Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ltlcert.automata.budget import Work
from ltlcert.automata.ldba import LDBA, check_acc_sets
from ltlcert.errors import TranslationLimitError

__all__ = ["LazyName", "Raw", "explore", "postprocess", "product", "compose",
           "degeneralize", "to_ldba",
           "accepting_sccs", "accepting_sccs_edges", "single_sink", "strong_components",
           "reachable"]


class LazyName:
    """A state name computed only when printed: most intermediate states never are."""

    __slots__ = ("fn", "key", "text")

    def __init__(self, fn: Callable, key: Hashable):
        self.fn, self.key, self.text = fn, key, None

    def __str__(self) -> str:
        if self.text is None:
            self.text = str(self.fn(self.key))
            self.fn = self.key = None
        return self.text


@dataclass
class Raw:
    """An explicit automaton: ``next`` (n, L) int, ``bits`` (n, L) int marks, ``eps``, ``det``."""

    next: np.ndarray
    bits: np.ndarray
    eps: list[tuple[int, ...]]
    det: np.ndarray
    names: list[str]
    m: int
    initial: int = 0

    @property
    def n(self) -> int:
        return int(self.next.shape[0])

    @property
    def deterministic(self) -> bool:
        return not any(self.eps) and bool(self.det.all())


def explore(init: Hashable, letter_fn: Callable, n_letters: int, m: int, budget: int, *,
            name_fn: Callable = str, det_fn: Callable | None = None,
            eps_fn: Callable | None = None, what: str = "automaton",
            work: Work | None = None) -> Raw:
    """Breadth-first construction from ``init``.

    ``letter_fn(key, σ) -> (key', marks)``; ``eps_fn(key) -> iterable of keys``;
    ``det_fn(key) -> bool`` (default: every state in Q_D). Raises
    :class:`TranslationLimitError` once more than ``budget`` states are created, when a row
    would take ``work`` past its limit (one step per letter), or when ``m`` exceeds
    :data:`~ltlcert.automata.ldba.MAX_ACC_SETS` (a product's sets add up).
    """
    check_acc_sets(m, f"the {what}", TranslationLimitError)
    work = work or Work(1 << 62)
    index: dict[Hashable, int] = {init: 0}
    keys: list[Hashable] = [init]
    nxt: list[list[int]] = []
    bits: list[list[int]] = []
    eps: list[tuple[int, ...]] = []

    def intern(key: Hashable) -> int:
        j = index.get(key)
        if j is None:
            if len(keys) >= budget:
                raise TranslationLimitError(
                    f"the {what} needs more than max_states={budget} states; raise "
                    f"--max-states or simplify the formula")
            j = index[key] = len(keys)
            keys.append(key)
        return j

    i = 0
    while i < len(keys):
        key = keys[i]
        work.charge(4 * n_letters, f"the {what}")   # a letter_fn call and a table entry
        row_n, row_b = [], []
        for s in range(n_letters):
            k2, b = letter_fn(key, s)
            row_n.append(intern(k2))
            row_b.append(b)
        nxt.append(row_n)
        bits.append(row_b)
        eps.append(tuple(dict.fromkeys(intern(k2) for k2 in eps_fn(key))) if eps_fn else ())
        i += 1
    det = np.array([det_fn(k) if det_fn else True for k in keys], dtype=bool)
    return Raw(np.array(nxt, dtype=np.int64).reshape(len(keys), n_letters),
               np.array(bits, dtype=np.int64).reshape(len(keys), n_letters),
               eps, det, [LazyName(name_fn, k) for k in keys], m)


def _edges(raw: Raw, with_eps: bool) -> tuple[np.ndarray, np.ndarray]:
    n, L = raw.next.shape
    src = [np.repeat(np.arange(n), L)]
    dst = [raw.next.ravel()]
    if with_eps:
        pairs = [(q, t) for q, succ in enumerate(raw.eps) for t in succ]
        if pairs:
            arr = np.array(pairs, dtype=np.int64)
            src.append(arr[:, 0])
            dst.append(arr[:, 1])
    return np.concatenate(src), np.concatenate(dst)


def reachable(n: int, src: np.ndarray, dst: np.ndarray, sources) -> np.ndarray:
    """(n,) bool: nodes reachable from ``sources`` along edges ``src[j] → dst[j]``."""
    order = np.argsort(src, kind="stable")
    starts = np.searchsorted(src[order], np.arange(n + 1))
    targets = dst[order]
    seen = np.zeros(n, dtype=bool)
    seen[np.atleast_1d(sources)] = True
    frontier = np.flatnonzero(seen)
    while frontier.size:
        nb = np.concatenate([targets[starts[q]:starts[q + 1]] for q in frontier])
        nb = np.unique(nb[~seen[nb]])
        seen[nb] = True
        frontier = nb
    return seen


def strong_components(n: int, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """SCC label per node of the graph with edges ``src[j] → dst[j]``.

    Small graphs (the usual case) use an iterative Tarjan in Python, which avoids scipy's
    per-call overhead; large ones use :func:`scipy.sparse.csgraph.connected_components`.
    """
    if src.size > 20_000:
        graph = csr_matrix((np.ones(src.size, dtype=np.int8), (src, dst)), shape=(n, n))
        return connected_components(graph, directed=True, connection="strong")[1]
    order = np.argsort(src, kind="stable")
    starts = np.searchsorted(src[order], np.arange(n + 1)).tolist()
    targets = dst[order].tolist()
    index = [-1] * n
    low = [0] * n
    label = [-1] * n
    stack: list[int] = []
    counter = comps = 0
    for root in range(n):
        if index[root] >= 0:
            continue
        work = [(root, starts[root])]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        while work:
            v, i = work[-1]
            if i < starts[v + 1]:
                work[-1] = (v, i + 1)
                w = targets[i]
                if index[w] < 0:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    work.append((w, starts[w]))
                elif label[w] < 0 and index[w] < low[v]:
                    low[v] = index[w]
                continue
            work.pop()
            if work and low[v] < low[work[-1][0]]:
                low[work[-1][0]] = low[v]
            if low[v] == index[v]:
                while True:
                    w = stack.pop()
                    label[w] = comps
                    if w == v:
                        break
                comps += 1
    return np.array(label, dtype=np.int64)


def accepting_sccs(next_: np.ndarray, bits: np.ndarray, m: int,
                   edge_ok: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """SCC labels (n,) and, per state, whether its SCC's internal edges carry all m marks.

    ``edge_ok`` (n, L) bool restricts the letter edges considered (default: all).
    """
    n, L = next_.shape
    ok = (np.ones_like(next_, dtype=bool) if edge_ok is None else edge_ok).ravel()
    return accepting_sccs_edges(n, np.repeat(np.arange(n), L)[ok], next_.ravel()[ok],
                                bits.ravel()[ok], m)


def accepting_sccs_edges(n: int, src: np.ndarray, dst: np.ndarray, bits: np.ndarray,
                         m: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`accepting_sccs` of a multigraph given by its edges ``src → dst`` with marks
    ``bits`` (each (E,) int)."""
    comp = strong_components(n, src, dst)
    internal = comp[src] == comp[dst]
    covered = np.zeros(n, dtype=np.int64)
    np.bitwise_or.at(covered, comp[src[internal]], bits[internal])
    has_internal = np.zeros(n, dtype=bool)
    has_internal[comp[src[internal]]] = True
    acc_comp = has_internal & (covered == (1 << m) - 1)
    return comp, acc_comp[comp]


def _restrict(raw: Raw, keep: np.ndarray) -> Raw:
    old = np.flatnonzero(keep)
    new_of = np.full(raw.n, -1, dtype=np.int64)
    new_of[old] = np.arange(old.size)
    return Raw(new_of[raw.next[old]], raw.bits[old],
               [tuple(new_of[t] for t in raw.eps[q] if keep[t]) for q in old],
               raw.det[old], [raw.names[q] for q in old], raw.m, int(new_of[raw.initial]))


def single_sink(m: int, n_letters: int, name: str = "false") -> Raw:
    """The automaton of the empty language: one rejecting state."""
    return Raw(np.zeros((1, n_letters), dtype=np.int64), np.zeros((1, n_letters), np.int64),
               [()], np.ones(1, dtype=bool), [name], max(m, 1))


def _empty_to_sinks(raw: Raw) -> Raw:
    """Steps 2 and 3 of the module docstring."""
    comp, acc_state = accepting_sccs(raw.next, raw.bits, raw.m)
    src, dst = _edges(raw, True)
    productive = reachable(raw.n, dst, src, np.flatnonzero(acc_state))
    if not productive[raw.initial]:
        return single_sink(raw.m, raw.next.shape[1])
    n, L = raw.next.shape
    sink_of: dict[bool, int] = {}
    for part in (False, True):
        needs = productive & (raw.det == part)
        if (~productive[raw.next[needs]]).any():
            sink_of[part] = n + len(sink_of)
    nxt = raw.next.copy()
    target_sink = np.array([sink_of.get(bool(d), -1) for d in raw.det], dtype=np.int64)
    bad = ~productive[raw.next]
    nxt[bad] = np.broadcast_to(target_sink[:, None], nxt.shape)[bad]
    inner = (comp[:, None] == comp[raw.next]) & acc_state[:, None]
    bits = np.where(inner & ~bad, raw.bits, 0)
    eps = [tuple(t for t in e if productive[t]) for e in raw.eps]
    names = list(raw.names)
    det = list(raw.det)
    for part, idx in sorted(sink_of.items(), key=lambda kv: kv[1]):
        nxt = np.vstack([nxt, np.full((1, L), idx, dtype=np.int64)])
        bits = np.vstack([bits, np.zeros((1, L), dtype=np.int64)])
        eps.append(())
        names.append("false")
        det.append(part)
    keep = np.concatenate([productive, np.ones(len(sink_of), dtype=bool)])
    full = Raw(nxt, bits, eps, np.array(det, dtype=bool), names, raw.m, raw.initial)
    return _restrict(full, keep)


def _bisimulation(raw: Raw) -> np.ndarray:
    """Coarsest partition (block id per state) stable under the signature of the docstring."""
    block = raw.det.astype(np.int64)
    count = len(np.unique(block))
    while True:
        table: dict[tuple, int] = {}
        new = np.empty_like(block)
        rows = np.concatenate([block[:, None], block[raw.next], raw.bits], axis=1)
        for q in range(raw.n):
            sig = (rows[q].tobytes(), tuple(sorted({int(block[t]) for t in raw.eps[q]})))
            new[q] = table.setdefault(sig, len(table))
        if len(table) == count:
            return new
        block, count = new, len(table)


def _bfs_order(raw: Raw) -> np.ndarray:
    order, seen = [], {raw.initial}
    queue = deque([raw.initial])
    while queue:
        q = queue.popleft()
        order.append(q)
        for t in list(raw.next[q]) + list(raw.eps[q]):
            t = int(t)
            if t not in seen:
                seen.add(t)
                queue.append(t)
    return np.array(order, dtype=np.int64)


def postprocess(raw: Raw) -> Raw:
    """Reachability, empty-language sinks, mark clean-up, bisimulation quotient, BFS order."""
    raw = _restrict(raw, reachable(raw.n, *_edges(raw, True), raw.initial))
    raw = _empty_to_sinks(raw)
    block = _bisimulation(raw)
    nb = int(block.max()) + 1
    rep = np.full(nb, raw.n, dtype=np.int64)
    np.minimum.at(rep, block, np.arange(raw.n))
    quot = Raw(block[raw.next[rep]], raw.bits[rep],
               [tuple(sorted({int(block[t]) for t in raw.eps[r]})) for r in rep],
               raw.det[rep], [raw.names[r] for r in rep], raw.m, int(block[raw.initial]))
    order = _bfs_order(quot)
    new_of = np.empty(quot.n, dtype=np.int64)
    new_of[order] = np.arange(order.size)
    return Raw(new_of[quot.next[order]], quot.bits[order],
               [tuple(sorted(int(new_of[t]) for t in quot.eps[q])) for q in order],
               quot.det[order], [quot.names[q] for q in order], quot.m, 0)


def _join(op: str, a: str, b: str) -> str:
    a, b = str(a), str(b)
    wrap = (lambda s: s if s.replace("_", "").isalnum() else f"({s})")
    return f"{wrap(a)} {op} {wrap(b)}"


def product(a: Raw, b: Raw, mode: str, budget: int, work: Work | None = None) -> Raw:
    """Synchronous product of two deterministic automata.

    ``mode="and"``: intersection, marks of ``b`` shifted above those of ``a`` (m = m_a + m_b).
    ``mode="or"``: union of two Büchi automata (m_a = m_b = 1): Inf(F) ∪ Inf(G) = Inf(F ∪ G).
    """
    assert a.deterministic and b.deterministic
    if mode == "or" and (a.m != 1 or b.m != 1):
        raise ValueError("the union product needs two automata with one acceptance set")
    shift = a.m if mode == "and" else 0

    def letter_fn(key, s):
        p, q = key
        return (int(a.next[p, s]), int(b.next[q, s])), int(a.bits[p, s] | b.bits[q, s] << shift)

    op = "&" if mode == "and" else "|"
    return explore((a.initial, b.initial), letter_fn, a.next.shape[1],
                   a.m + b.m if mode == "and" else 1, budget,
                   name_fn=lambda k: _join(op, a.names[k[0]], b.names[k[1]]),
                   what="product automaton", work=work)


def _productive(raw: Raw) -> np.ndarray:
    """(n,) bool: the states with a nonempty language."""
    _, acc_state = accepting_sccs(raw.next, raw.bits, raw.m)
    src, dst = _edges(raw, True)
    return reachable(raw.n, dst, src, np.flatnonzero(acc_state))


def compose(parts: Sequence[Raw], mode: str, budget: int, work: Work | None = None) -> Raw:
    """An LDBA of the intersection (``mode="and"``) or union (``"or"``) of LDBAs, built from
    the parts' automata (no tableau of the whole formula).

    A Q_N state is a tuple (T_1, …, T_k) of ε-closed sets of live states of the parts: for
    ``"and"``, T_i is every state part i can be in after the prefix read so far, each part
    jumping when it likes (the subset construction of each part, run side by side); for
    ``"or"``, only part i's Q_N state and the Q_D states it can jump to now (or the state
    of a deterministic part). Its ε-edges go, for
    ``"and"``, to every tuple of T_1 ∩ Q_D × … × T_k ∩ Q_D, whose Q_D is the synchronous
    product of the parts' Q_D with their acceptance sets side by side (m = Σ m_i); for
    ``"or"``, to every Q_D state of every T_i, Q_D being the disjoint union of the parts'
    Q_D (m = max m_i, a part with fewer sets has the others on every edge).

    Sound: every ε-target is reached by runs of the parts on the prefix read (for "and",
    the tuples reachable after a prefix are exactly T_1 × … × T_k: the parts read the word
    independently). Complete: an accepting run has all its parts in Q_D from some time on,
    and at that time its tuple (its state) is an ε-target. A Q_N state where no part still
    has a Q_N state is dead: its ε-targets were ε-targets one step earlier, moved on.
    Strong-fairness conjunctions stay small this way: ``(GF a1 -> GF b1) & … &
    (GF a5 -> GF b5)`` has one Q_N state and 32 Q_D states, where the tableau of the whole
    formula expands 243 alternatives per letter.
    """
    if mode not in ("and", "or"):
        raise ValueError(f"mode must be 'and' or 'or', got {mode!r}")
    work = work or Work(1 << 62)
    k, L = len(parts), parts[0].next.shape[1]
    live = [_productive(p).tolist() for p in parts]
    nxt = [p.next.tolist() for p in parts]
    bits = [p.bits.tolist() for p in parts]
    det = [p.det.tolist() for p in parts]
    eps = [p.eps for p in parts]
    if mode == "and":
        shift = np.cumsum([0] + [p.m for p in parts]).tolist()
        m = shift[-1]
    else:
        m = max(p.m for p in parts)
        pad = [((1 << m) - 1) ^ ((1 << p.m) - 1) for p in parts]
    dead_d, dead_n = ("sink",), ("N-sink",)
    # A deterministic part is a single run: following it keeps the Q_N state unchanged.
    follow = [mode == "and" or all(d) for d in det]

    def close(i: int, states) -> frozenset:
        out = {q for q in states if live[i][q]}
        out.update(t for q in list(out) if not det[i][q] for t in eps[i][q] if live[i][t])
        return frozenset(out)

    def n_key(sets, initial=False):
        if not initial and not any(not det[i][q] for i, T in enumerate(sets) for q in T):
            return dead_n
        if mode == "and" and not all(sets):
            return dead_n
        return ("N", sets)

    def letter_fn(key, s):
        if key[0] == "N":
            work.charge(sum(map(len, key[1])), f"the {mode}-composition")
            # "or" follows only the Q_N states of nondeterministic parts: a Q_D state of T_i
            # was an ε-target when it entered T_i and is followed from there.
            return n_key(tuple(close(i, {nxt[i][q][s] for q in T
                                         if follow[i] or not det[i][q]})
                               for i, T in enumerate(key[1]))), 0
        if key[0] == "D" and mode == "and":
            t = tuple(nxt[i][q][s] for i, q in enumerate(key[1]))
            if not all(live[i][q] for i, q in enumerate(t)):
                return dead_d, 0
            return ("D", t), sum(bits[i][q][s] << shift[i] for i, q in enumerate(key[1]))
        if key[0] == "D":
            i, q = key[1]
            t = nxt[i][q][s]
            return (("D", (i, t)), bits[i][q][s] | pad[i]) if live[i][t] else (dead_d, 0)
        return key, 0

    def eps_fn(key):
        if key[0] != "N":
            return ()
        d_sets = [sorted(q for q in T if det[i][q]) for i, T in enumerate(key[1])]
        if mode == "or":
            return [("D", (i, q)) for i, d in enumerate(d_sets) for q in d]
        work.charge(int(np.prod([len(d) for d in d_sets], dtype=np.float64)) + 1,
                    f"the {mode}-composition")
        return [("D", t) for t in cartesian(*d_sets)]

    op = " & " if mode == "and" else " | "

    def name_fn(key):
        if key[0] in ("sink", "N-sink"):
            return "false"
        if key[0] == "D" and mode == "or":
            return str(parts[key[1][0]].names[key[1][1]])
        if key[0] == "D":
            return op.join(_wrap(parts[i].names[q]) for i, q in enumerate(key[1]))
        return op.join(_wrap(" | ".join(_wrap(parts[i].names[q]) for q in sorted(T)))
                       for i, T in enumerate(key[1]) if T)

    initial = [p.initial for p in parts]
    alive = [live[i][q] for i, q in enumerate(initial)]
    if not (all(alive) if mode == "and" else any(alive)):
        return single_sink(m, L)
    if mode == "and" and all(det[i][q] for i, q in enumerate(initial)):
        init = ("D", tuple(initial))
    else:
        init = n_key(tuple(close(i, [q]) for i, q in enumerate(initial)), initial=True)
    return explore(init, letter_fn, L, m, budget, name_fn=name_fn,
                   det_fn=lambda key: key[0] in ("D", "sink"), eps_fn=eps_fn,
                   what=f"{mode}-composition automaton", work=work)


def _wrap(name) -> str:
    name = str(name)
    return name if name.replace("_", "").isalnum() else f"({name})"


def degeneralize(a: Raw, budget: int, work: Work | None = None) -> Raw:
    """A deterministic automaton with m sets → one set, by a level counter (standard)."""
    if a.m <= 1:
        return a
    m = a.m

    def letter_fn(key, s):
        q, lvl = key
        b = int(a.bits[q, s])
        while lvl < m and b >> lvl & 1:
            lvl += 1
        return (int(a.next[q, s]), 0 if lvl == m else lvl), int(lvl == m)

    return explore((a.initial, 0), letter_fn, a.next.shape[1], 1, budget,
                   name_fn=lambda k: f"{a.names[k[0]]} [{k[1]}]", what="degeneralized automaton",
                   work=work)


def to_ldba(raw: Raw, aps: Sequence[str]) -> LDBA:
    m = max(raw.m, 1)
    acc = ((raw.bits[None, :, :] >> np.arange(m)[:, None, None]) & 1).astype(bool)
    return LDBA(tuple(aps), raw.initial, raw.next.copy(), acc, tuple(raw.eps),
                raw.det.copy(), tuple(str(x) for x in raw.names))
