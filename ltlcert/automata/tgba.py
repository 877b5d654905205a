"""LTL → TGBA by the tableau, and breakpoint (semi-)determinisation.

**Tableau** (J.-M. Couvreur, "On-the-fly verification of linear temporal logic", FM 1999;
R. Gerth, D. Peled, M. Vardi, P. Wolper, PSTV 1995). A state is a set of NNF formulas (their
conjunction). Reading a letter σ, each formula expands into alternatives ⟨N, P⟩ — the
obligations N for the next step and the eventualities P it postpones:

    X φ → {⟨{φ}, ∅⟩}      F φ → exp(φ) ∪ {⟨{Fφ}, {Fφ}⟩}      G φ → exp(φ) ⊗ {⟨{Gφ}, ∅⟩}
    φ U ψ → exp(ψ) ∪ exp(φ) ⊗ {⟨{φUψ}, {φUψ}⟩}   φ W ψ → exp(ψ) ∪ exp(φ) ⊗ {⟨{φWψ}, ∅⟩}
    φ R ψ → exp(ψ) ⊗ (exp(φ) ∪ {⟨{φRψ}, ∅⟩})    φ M ψ → exp(ψ) ⊗ (exp(φ) ∪ {⟨{φMψ}, {φMψ}⟩})

(⊗ unions componentwise). There is one acceptance set per F/U/M subformula u: an edge is in
F_u iff it does not postpone u. Alternatives dominated by another (N' ⊆ N and P' ⊆ P) are
dropped: the "eager" run of the completeness proof, which fulfils an eventuality as soon as
it can, never needs them.

**Semi-determinisation** (C. Courcoubetis, M. Yannakakis, "Verifying temporal properties of
finite-state probabilistic programs", FOCS 1988; F. Blahoudek, A. Duret-Lutz, M. Klokočka,
M. Křetínský, J. Strejček, "Seminator: a tool for semi-determinization of omega-automata",
LPAR 2017). Q_N is the subset construction, each subset saturated with the states whose
formula syntactically implies a member's (this keeps the union of the members' languages,
and lets ``FG a`` jump from its initial state). From a subset P there is an ε-edge to the
breakpoint state ⟨{q}, ∅, 0⟩ for each q ∈ P in an accepting SCC C. A breakpoint state
⟨R, B, i⟩ (B ⊆ R ⊆ C) reads σ as R' = δ(R, σ) ∩ C, B' = (δ(B, σ) ∪ δ_{F_i}(R, σ)) ∩ C; when
B' = R' the level advances (i+1 mod m, B' := ∅), and the edge that completes level m−1 is
accepting (so the result has one acceptance set). The levels of C are only the marks missing
from some edge inside C (a mark on every internal edge is seen at every step; with none
missing there is one level that every edge satisfies). König's lemma gives soundness; completeness
holds because an accepting run ρ staying in C can jump at any time: if every jump failed,
jumping just after ρ's F_i-edges would give subsets R_t strictly decreasing in the jump time,
more than |C| times.

**Deterministic breakpoint with an exact check.** The same breakpoint construction started
from the initial subset, over all productive states, is a deterministic automaton D with
L(D) ⊆ L(TGBA) (König). :func:`deterministic_if_exact` returns D only when the product of the
TGBA with D has no reachable SCC that avoids D's accepting edges yet carries every TGBA mark,
i.e. when L(TGBA) ⊆ L(D) as well.
"""

from __future__ import annotations

from itertools import product as cartesian

import numpy as np

from ltlcert.automata.budget import Work
from ltlcert.automata.derivative import formula_name, implies, skey, term_implies
from ltlcert.automata.explicit import (
    Raw, accepting_sccs_edges, explore, reachable, single_sink,
)
from ltlcert.automata.ldba import check_acc_sets
from ltlcert.errors import TranslationLimitError
from ltlcert.ltl.syntax import (
    AP, TRUE, And, Const, Finally, Formula, Globally, Next, Not, Or, Release, StrongRelease, Until,
    WeakUntil, postorder,
)

__all__ = ["TGBA", "semi_deterministic", "deterministic_if_exact",
           "accepting_product_cycle"]

Alt = tuple[frozenset, frozenset]  # (next obligations N, postponed eventualities P)
_EMPTY = frozenset()


def _conjuncts(f: Formula) -> list[Formula]:
    out, stack = [], [f]
    while stack:
        g = stack.pop()
        if isinstance(g, And):
            stack += [g.left, g.right]
        elif g is not TRUE:
            out.append(g)
    return out


_PRODUCT_MAX = 200_000
"""Expanding a state into more alternatives than this raises TranslationLimitError."""


def _minimal(alts, work: Work) -> list[Alt]:
    """Drop duplicates and dominated alternatives (⟨N, P⟩ with some ⟨N', P'⟩ ⊆ it)."""
    kept: list[Alt] = []
    alts = set(alts)
    for n, p in sorted(alts, key=lambda a: (len(a[0]) + len(a[1]))):
        if not any(kn <= n and kp <= p for kn, kp in kept):
            kept.append((n, p))
    work.charge(len(alts) * (len(kept) + 1), "the tableau automaton")   # the comparisons
    return kept


def _times(xs: list[Alt], ys: list[Alt], work: Work) -> list[Alt]:
    if len(xs) * len(ys) > _PRODUCT_MAX:
        raise TranslationLimitError(
            f"a tableau state expands into more than {_PRODUCT_MAX} alternatives; the formula "
            f"is too large for this translator")
    # Each pair costs two set unions: weigh by the sets' sizes.
    size = (max((len(n) + len(p) for n, p in xs), default=0)
            + max((len(n) + len(p) for n, p in ys), default=0))
    work.charge(len(xs) * len(ys) * (1 + size // 4), "the tableau automaton")
    return _minimal(((a | c, b | d) for (a, b), (c, d) in cartesian(xs, ys)), work)


class TGBA:
    """The tableau TGBA of an NNF formula, built on the fly per letter.

    ``trans[q][σ]`` is a list of ``(q', marks)``; state 0 is the initial one; ``m`` is the
    number of F/U/M subformulas (at least 1: with none, every edge carries mark 0). Every
    alternative and edge built, and every edge the constructions below follow, is paid
    into ``work`` (:mod:`ltlcert.automata.budget`).
    """

    def __init__(self, formula: Formula, aps: tuple[str, ...], budget: int, work: Work):
        self.work = work
        self.index = {p: i for i, p in enumerate(aps)}
        self.n_letters = 1 << len(aps)
        mu = sorted({g for g in postorder(formula)
                     if isinstance(g, (Finally, Until, StrongRelease))}, key=skey)
        # One set per F/U/M subformula: refuse before any int64 mark can wrap.
        check_acc_sets(len(mu), "the tableau automaton", TranslationLimitError)
        self.mu = {g: i for i, g in enumerate(mu)}
        self.m = max(len(mu), 1)
        self._full = (1 << self.m) - 1 if mu else 1
        self._exp: dict[tuple[Formula, int], list[Alt]] = {}
        self.states: list[frozenset] = []
        self.trans: list[list[list[tuple[int, int]]]] = []
        self._build(formula, budget)

    def _expand(self, f: Formula, s: int) -> list[Alt]:
        key = (f, s)
        hit = self._exp.get(key)
        if hit is not None:
            return hit
        t, one = type(f), [(_EMPTY, _EMPTY)]
        self_next = [(frozenset([f]), frozenset([f]) if f in self.mu else _EMPTY)]
        if t is Const:
            r = one if f.value else []
        elif t is AP:
            r = one if s >> self.index[f.name] & 1 else []
        elif t is Not:
            r = [] if s >> self.index[f.arg.name] & 1 else one
        elif t is And:
            r = _times(self._expand(f.left, s), self._expand(f.right, s), self.work)
        elif t is Or:
            r = _minimal(self._expand(f.left, s) + self._expand(f.right, s), self.work)
        elif t is Next:
            r = [(frozenset([f.arg]), _EMPTY)]
        elif t is Finally:
            r = _minimal(self._expand(f.arg, s) + self_next, self.work)
        elif t is Globally:
            r = _times(self._expand(f.arg, s), self_next, self.work)
        elif t in (Until, WeakUntil):
            r = _minimal(self._expand(f.right, s) +
                         _times(self._expand(f.left, s), self_next, self.work), self.work)
        elif t in (Release, StrongRelease):
            r = _times(self._expand(f.right, s),
                       _minimal(self._expand(f.left, s) + self_next, self.work), self.work)
        else:
            raise TypeError(f"the tableau needs NNF, got {t.__name__}")
        self.work.charge(len(r) + 1, "the tableau automaton")
        self._exp[key] = r
        return r

    def _marks(self, postponed: frozenset) -> int:
        bits = self._full
        for u in postponed:
            bits &= ~(1 << self.mu[u])
        return bits

    def _build(self, formula: Formula, budget: int) -> None:
        index: dict[frozenset, int] = {}

        def intern(state: frozenset) -> int:
            state = frozenset(c for f in state for c in _conjuncts(f))
            j = index.get(state)
            if j is None:
                if len(self.states) >= budget:
                    raise TranslationLimitError(
                        f"the tableau automaton needs more than max_states={budget} states; "
                        f"raise --max-states or simplify the formula")
                j = index[state] = len(self.states)
                self.states.append(state)
            return j

        intern(frozenset([formula]))
        i = 0
        while i < len(self.states):
            row = []
            for s in range(self.n_letters):
                alts = [(_EMPTY, _EMPTY)]
                for f in sorted(self.states[i], key=skey):
                    alts = _times(alts, self._expand(f, s), self.work)
                    if not alts:
                        break
                # Interning a successor costs its size (flattening, hashing).
                self.work.charge(1 + sum(len(n) for n, _ in alts), "the tableau automaton")
                row.append([(intern(n), self._marks(p)) for n, p in
                            sorted(alts, key=lambda a: sorted(map(skey, a[0])))])
            self.trans.append(row)
            i += 1

    def name(self, q: int) -> str:
        """The state's conjunction, without conjuncts implied by another (Fb & GFb: GFb)."""
        fs = sorted(self.states[q], key=skey)
        fs = [f for i, f in enumerate(fs) if not any(
            j != i and implies(g, f) and (j < i or not implies(f, g)) for j, g in enumerate(fs))]
        if len(fs) == 1:
            return formula_name(fs[0])
        return " & ".join(f"({formula_name(f)})" if isinstance(f, Or) else formula_name(f)
                          for f in fs) or "true"

    def analysis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(SCC labels, state-in-accepting-SCC, productive) over the whole alphabet."""
        n = len(self.states)
        # The edge list (one entry per letter and alternative), never a padded table.
        src = np.array([q for q, row in enumerate(self.trans) for alts in row
                        for _ in alts], dtype=np.int64)
        dst, bits = (np.array([e[k] for row in self.trans for alts in row for e in alts],
                              dtype=np.int64) for k in (0, 1))
        comp, acc = accepting_sccs_edges(n, src, dst, bits, self.m)
        productive = reachable(n, dst, src, np.flatnonzero(acc))
        return comp, acc, productive


def _succ(tg: TGBA, states, s: int, keep, mark: int | None = None) -> frozenset:
    """δ(states, σ) ∩ keep, or only over edges carrying ``mark`` (None: all edges)."""
    rows = [tg.trans[q][s] for q in states]
    tg.work.charge(len(rows) + sum(map(len, rows)), "a subset construction")
    return frozenset(t for row in rows for t, b in row
                     if keep[t] and (mark is None or b >> mark & 1))


def _bp_step(tg: TGBA, R, B, j, s, keep, levels: tuple):
    """One breakpoint step at level j (mark ``levels[j]``; None: every edge counts).

    Returns ((R', B', j'), accepting?) or (None, False) when R' is empty.
    """
    r2 = _succ(tg, R, s, keep)
    if not r2:
        return None, False
    b2 = _succ(tg, B, s, keep) | _succ(tg, R, s, keep, levels[j])
    if b2 == r2:
        return (r2, _EMPTY, (j + 1) % len(levels)), j + 1 == len(levels)
    return (r2, b2, j), False


def _levels(tg: TGBA, members: np.ndarray) -> tuple:
    """The marks a breakpoint inside ``members`` must cycle through: those missing from some
    internal edge (a mark on every internal edge is seen at every step)."""
    everywhere = (1 << tg.m) - 1
    for q in np.flatnonzero(members):
        for alts in tg.trans[q]:
            for t, b in alts:
                if members[t]:
                    everywhere &= b
    return tuple(i for i in range(tg.m) if not everywhere >> i & 1) or (None,)


def _set_name(tg: TGBA, states) -> str:
    """A subset stands for the union of its members' languages (implied members omitted)."""
    qs = sorted(states)
    core = [q for q in qs if not any(
        p != q and term_implies(tg.states[q], tg.states[p]) and
        (p < q or not term_implies(tg.states[p], tg.states[q])) for p in qs)]
    names = [tg.name(q) for q in core]
    if len(names) == 1:
        return names[0]
    return " | ".join(f"({x})" if " & " in x else x for x in names) if names else "false"


def _bp_name(tg: TGBA, R, B, j, n_levels: int) -> str:
    """Breakpoint state: R's formula, plus B and the level when they carry information."""
    extra = []
    if B:
        extra.append(f"done: {_set_name(tg, B)}")
    if n_levels > 1:
        extra.append(f"level {j}")
    return _set_name(tg, R) + (f" [{'; '.join(extra)}]" if extra else "")


def semi_deterministic(tg: TGBA, budget: int) -> Raw:
    """The Courcoubetis–Yannakakis / Seminator LDBA of the module docstring (m = 1)."""
    comp, acc, productive = tg.analysis()
    if not productive[0]:
        return single_sink(1, tg.n_letters)
    in_comp = {c: comp == c for c in set(comp[acc].tolist())}
    levels = {c: _levels(tg, members) for c, members in in_comp.items()}
    # implied_by[p]: states whose formula implies p's (computed once, pairwise).
    live = np.flatnonzero(productive).tolist()
    tg.work.charge(len(live) ** 2, "the semi-deterministic automaton")
    implied_by = {p: frozenset(q for q in live if q != p and
                               term_implies(tg.states[q], tg.states[p])) for p in live}

    def saturate(P: frozenset) -> frozenset:
        """Add the states whose formula implies a member's: the union's language is kept."""
        return P.union(*(implied_by[p] for p in P)) if P else P

    def letter_fn(key, s):
        if key[0] == "N":
            return ("N", saturate(_succ(tg, key[1], s, productive))), 0
        if key[0] == "sink":
            return key, 0
        _, c, R, B, j = key
        nxt, ok = _bp_step(tg, R, B, j, s, in_comp[c], levels[c])
        return (("sink",), 0) if nxt is None else (("D", c, *nxt), int(ok))

    def eps_fn(key):
        if key[0] != "N":
            return ()
        return [("D", int(comp[q]), frozenset([q]), _EMPTY, 0)
                for q in sorted(key[1]) if acc[q]]

    def name_fn(key):
        if key[0] == "N":
            return _set_name(tg, key[1])
        return "false" if key[0] == "sink" else _bp_name(tg, *key[2:], len(levels[key[1]]))

    return explore(("N", saturate(frozenset([0]))), letter_fn, tg.n_letters, 1, budget,
                   name_fn=name_fn, det_fn=lambda k: k[0] != "N", eps_fn=eps_fn,
                   what="semi-deterministic automaton", work=tg.work)


def _deterministic_breakpoint(tg: TGBA, productive: np.ndarray, budget: int) -> Raw:
    levels = tuple(range(tg.m))

    def letter_fn(key, s):
        if key is None:
            return None, 0
        nxt, ok = _bp_step(tg, *key, s, productive, levels)
        return nxt, int(ok)

    def name_fn(key):
        return "false" if key is None else _bp_name(tg, *key, tg.m)

    return explore((frozenset([0]), _EMPTY, 0), letter_fn, tg.n_letters, 1, budget,
                   name_fn=name_fn, what="deterministic breakpoint automaton", work=tg.work)


def accepting_product_cycle(tg: TGBA, d_next: np.ndarray, d_initial: int,
                            allowed: np.ndarray, budget: int, *, prefix_any: bool) -> bool:
    """Whether some word has an accepting TGBA run whose D-run (deterministic ``d_next``)
    eventually uses only ``allowed`` (n_D, L) edges — from the start unless ``prefix_any``.

    Exact: a reachable SCC of TGBA × D over allowed D-edges whose internal edges carry
    every TGBA mark.
    """
    index = {(0, d_initial): 0}
    keys = [(0, d_initial)]
    src, dst, tmarks, ok_edge = [], [], [], []
    i = 0
    while i < len(keys):
        q, p = keys[i]
        for s in range(tg.n_letters):
            p2, ok = int(d_next[p, s]), bool(allowed[p, s])
            if not (ok or prefix_any):
                continue
            row = tg.trans[q][s]
            tg.work.charge(len(row) + 1, "a product check")
            for t, b in row:
                j = index.get((t, p2))
                if j is None:
                    if len(keys) >= budget:
                        raise TranslationLimitError(
                            f"a product check needs more than {budget} states")
                    j = index[(t, p2)] = len(keys)
                    keys.append((t, p2))
                src.append(i), dst.append(j), tmarks.append(b), ok_edge.append(ok)
        i += 1
    keep = np.array(ok_edge, dtype=bool)
    src, dst, tmarks = (np.array(x, dtype=np.int64)[keep] for x in (src, dst, tmarks))
    if src.size == 0:
        return False
    _, acc = accepting_sccs_edges(len(keys), src, dst, tmarks, tg.m)
    return bool(acc.any())


def deterministic_if_exact(tg: TGBA, budget: int) -> Raw | None:
    """The deterministic breakpoint automaton, if it provably has the TGBA's language."""
    _, _, productive = tg.analysis()
    if not productive[0]:
        return single_sink(1, tg.n_letters)
    d = _deterministic_breakpoint(tg, productive, budget)
    # L(D) ⊆ L(TGBA) by König; L(TGBA) ⊆ L(D) unless a TGBA-accepting run lets D avoid its
    # accepting edges forever.
    rejecting = d.bits == 0
    if accepting_product_cycle(tg, d.next, d.initial, rejecting, budget * 50, prefix_any=True):
        return None
    return d
