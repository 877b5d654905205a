"""Formulas as states: the "after" function af of Esparza, Křetínský and Sickert.

The translator works on formulas in negation normal form (NNF: Const, AP, Not(AP), And, Or,
X, F, G, U, R, W, M). A *state formula* is a Boolean combination of *atoms* — literals and
formulas whose root is temporal — kept in a canonical monotone DNF (:data:`Prop`): a frozenset
of terms, each term a frozenset of atoms, with absorption applied (no term contains another)
and terms holding a literal and its complement dropped. For monotone Boolean functions this
form is unique, so two state formulas are merged exactly when they are propositionally
equivalent over their atoms (``a & !a`` aside, which is caught by the complement rule).

``af(φ, σ)`` (J. Esparza, J. Křetínský, S. Sickert, "A unified translation of linear temporal
logic to ω-automata", J. ACM 67(6), 2020, §3: the "after" function) is the formula that
the rest of the word must satisfy after reading σ:

    af(a, σ) = [a ∈ σ]         af(X φ, σ) = φ
    af(F φ, σ) = af(φ, σ) ∨ F φ        af(G φ, σ) = af(φ, σ) ∧ G φ
    af(φ U ψ, σ) = af(ψ, σ) ∨ (af(φ, σ) ∧ φ U ψ)      (the same for W)
    af(φ R ψ, σ) = af(ψ, σ) ∧ (af(φ, σ) ∨ φ R ψ)      (the same for M)

so that ``σw ⊨ φ ⇔ w ⊨ af(φ, σ)``.
"""

from __future__ import annotations

import hashlib
import weakref
from typing import FrozenSet

from ltlcert.automata import budget
from ltlcert.errors import TranslationLimitError
from ltlcert.ltl.syntax import (
    AP, FALSE, TRUE, And, Const, Finally, Formula, Globally, Next, Not, Or, Release,
    StrongRelease, Until, WeakUntil, postorder,
)

__all__ = [
    "Prop", "P_TRUE", "P_FALSE", "skey", "canonical", "is_cosafety", "is_safety",
    "p_atom", "p_and", "p_or", "implies", "term_implies", "formula_name", "to_prop",
    "prop_to_formula", "AfContext",
]

Prop = FrozenSet[FrozenSet[Formula]]
P_TRUE: Prop = frozenset([frozenset()])
P_FALSE: Prop = frozenset()

_SKEY: "weakref.WeakKeyDictionary[Formula, str]" = weakref.WeakKeyDictionary()
_COSAFE = (Const, AP, Not, And, Or, Next, Finally, Until, StrongRelease)
_SAFE = (Const, AP, Not, And, Or, Next, Globally, Release, WeakUntil)


def skey(f: Formula) -> str:
    """A deterministic sort key (prefix notation); Python's hash of str is salted per run."""
    key = _SKEY.get(f)
    if key is not None:
        return key
    for g in postorder(f):
        if g in _SKEY:
            continue
        if isinstance(g, Const):
            k = "1" if g.value else "0"
        elif isinstance(g, AP):
            k = "p" + g.name
        else:
            k = type(g).__name__[:2] + "(" + ",".join(_SKEY[c] for c in g.children) + ")"
        if len(k) > 64:  # keep keys short: shared subtrees would make them exponential
            k = "#" + hashlib.blake2b(k.encode(), digest_size=12).hexdigest()
        _SKEY[g] = k
    return _SKEY[f]


def _ordered(cls, l: Formula, r: Formula) -> Formula:
    return cls(l, r) if skey(l) <= skey(r) else cls(r, l)


def canonical(f: Formula) -> Formula:
    """Order the operands of every ``&``/``|`` by :func:`skey` (so ``F(a&b)`` is ``F(b&a)``)."""
    done: dict[Formula, Formula] = {}
    for g in postorder(f):
        budget.charge(g.depth, "ordering the formula's operands")   # its cost is ~ size × depth
        if not g.children:
            done[g] = g
            continue
        kids = [done[c] for c in g.children]
        done[g] = _ordered(type(g), *kids) if isinstance(g, (And, Or)) else type(g)(*kids)
    return done[f]


def is_cosafety(f: Formula) -> bool:
    """Syntactic co-safety (NNF built from literals, &, |, X, F, U, M)."""
    return all(isinstance(g, _COSAFE) for g in postorder(f))


def is_safety(f: Formula) -> bool:
    """Syntactic safety (NNF built from literals, &, |, X, G, R, W)."""
    return all(isinstance(g, _SAFE) for g in postorder(f))


def p_atom(f: Formula) -> Prop:
    if isinstance(f, Const):
        return P_TRUE if f.value else P_FALSE
    return frozenset([frozenset([f])])


def _consistent(term: frozenset) -> bool:
    return not any(isinstance(a, Not) and a.arg in term for a in term)


_IMPLIES: dict[tuple[Formula, Formula], bool] = {}


def implies(f: Formula, g: Formula) -> bool:
    """Sound syntactic implication f ⇒ g (a subset of the rules of Somenzi and Bloem,
    "Efficient Büchi automata from LTL formulae", CAV 2000); False means "not shown"."""
    if f is g or g is TRUE or f is FALSE:
        return True
    key = (f, g)
    hit = _IMPLIES.get(key)
    if hit is None:
        if len(_IMPLIES) > 200_000:
            _IMPLIES.clear()
        hit = _IMPLIES[key] = _implies(f, g)
    return hit


def _implies(f: Formula, g: Formula) -> bool:
    tf, tg = type(f), type(g)
    if tg is Or and (implies(f, g.left) or implies(f, g.right)):
        return True
    if tg is And:
        return implies(f, g.left) and implies(f, g.right)
    if tf is Or:
        return implies(f.left, g) and implies(f.right, g)
    if tf is And and (implies(f.left, g) or implies(f.right, g)):
        return True
    if tf is Globally and implies(f.arg, g):  # G f1 ⇒ f1
        return True
    if tf in (Until, StrongRelease) and implies(f.left, g) and implies(f.right, g):
        return True  # f1 U f2 ⇒ f1 | f2, f1 M f2 ⇒ f2
    if tg is Finally:
        if implies(f, g.arg):
            return True
        if tf is Finally and implies(f.arg, g):  # F f1 ⇒ F g1 when f1 ⇒ F g1
            return True
        if tf is Until and implies(f.right, g):  # f1 U f2 ⇒ F f2
            return True
    if tg is Globally and tf is Globally and implies(f.arg, g.arg):
        return True
    if tg is Next and tf is Next and implies(f.arg, g.arg):
        return True
    if tg in (Until, WeakUntil) and implies(f, g.right):
        return True
    if tg in (Release, WeakUntil) and tf is Globally and implies(f.arg, g.right if tg is
                                                                   Release else g.left):
        return True  # G f1 ⇒ g1 R g2 when f1 ⇒ g2; G f1 ⇒ g1 W g2 when f1 ⇒ g1
    if tf is tg and tf in (Until, WeakUntil, Release, StrongRelease):
        return implies(f.left, g.left) and implies(f.right, g.right)
    return False


def term_implies(t1: frozenset, t2: frozenset) -> bool:
    """∧t1 ⇒ ∧t2: every atom of t2 is implied by some atom of t1."""
    return all(b in t1 or any(implies(a, b) for a in t1) for b in t2)


def _reduce_term(t: frozenset) -> frozenset:
    """Drop atoms implied by another atom of the same conjunction (G a & a = G a)."""
    if len(t) < 2 or len(t) > _REDUCE_MAX:  # an optimisation only: skip it when costly
        return t
    drop = {b for b in t for a in t if a is not b and implies(a, b) and
            not (implies(b, a) and skey(b) < skey(a))}
    return t - drop if drop else t


_PRODUCT_MAX = 200_000
"""Bound on the terms of one DNF product (raises TranslationLimitError beyond)."""
_REDUCE_MAX = 8
"""Implication-based simplification is skipped for larger terms / DNFs (4× this many terms):
it only merges equivalent states early and names them better, at quadratic cost."""


def _absorb(terms) -> Prop:
    terms = {_reduce_term(t) for t in terms}
    deep = len(terms) <= 4 * _REDUCE_MAX
    kept: list[frozenset] = []
    for t in sorted(terms, key=lambda t: (len(t), sorted(map(skey, t)))):
        # The comparisons below (each a subset or implication check over the atoms).
        budget.charge(1 + len(kept) * (1 + (len(t) if deep else 0)), "a state formula")
        if not any(k <= t or (deep and term_implies(t, k)) for k in kept):
            if deep:
                kept = [k for k in kept if not term_implies(k, t)]
            kept.append(t)
    return frozenset(kept)


def p_or(a: Prop, b: Prop) -> Prop:
    if a == P_TRUE or b == P_TRUE:
        return P_TRUE
    if not a:
        return b
    if not b:
        return a
    return _absorb(a | b)


def p_and(a: Prop, b: Prop) -> Prop:
    if not a or not b:
        return P_FALSE
    if a == P_TRUE:
        return b
    if b == P_TRUE:
        return a
    if len(a) * len(b) > _PRODUCT_MAX:
        raise TranslationLimitError(
            f"a state formula's DNF would exceed {_PRODUCT_MAX} terms; the formula is too "
            f"large for this translator")
    budget.charge(len(a) * len(b), "a state formula")
    return _absorb(t for x in a for y in b if _consistent(t := x | y))


_PROP: "weakref.WeakKeyDictionary[Formula, Prop]" = weakref.WeakKeyDictionary()


def to_prop(f: Formula) -> Prop:
    """The canonical DNF of an NNF formula over its atoms (Boolean structure only)."""
    hit = _PROP.get(f)
    if hit is not None:
        return hit
    if isinstance(f, And):
        r = p_and(to_prop(f.left), to_prop(f.right))
    elif isinstance(f, Or):
        r = p_or(to_prop(f.left), to_prop(f.right))
    else:
        r = p_atom(f)
    _PROP[f] = r
    return r


NAME_NODES = 400
"""Formulas with more nodes (shared subtrees counted each time) are not printed in names."""


def formula_name(f: Formula) -> str:
    """``str(f)``, or a placeholder when printing would be huge (shared subtrees)."""
    return str(f) if f.size <= NAME_NODES else f"<formula of {f.size} nodes>"


def prop_to_formula(p: Prop) -> Formula:
    """A formula for a state (terms and atoms in :func:`skey` order)."""
    if not p:
        return FALSE
    result = None
    for term in sorted(p, key=lambda t: sorted(skey(a) for a in t)):
        conj = None
        for atom in sorted(term, key=skey):
            conj = atom if conj is None else And(conj, atom)
        conj = TRUE if conj is None else conj
        result = conj if result is None else Or(result, conj)
    return result


class AfContext:
    """Memoised ``af`` over letters (bitmasks over ``aps``) for one translation."""

    def __init__(self, aps: tuple[str, ...]):
        self.index = {p: i for i, p in enumerate(aps)}
        self._af: dict[tuple[Formula, int], Prop] = {}
        self._step: dict[tuple[Prop, int], Prop] = {}

    def af(self, f: Formula, s: int) -> Prop:
        key = (f, s)
        hit = self._af.get(key)
        if hit is not None:
            return hit
        t = type(f)
        if t is Const:
            r = P_TRUE if f.value else P_FALSE
        elif t is AP:
            r = P_TRUE if s >> self.index[f.name] & 1 else P_FALSE
        elif t is Not:
            r = P_FALSE if s >> self.index[f.arg.name] & 1 else P_TRUE
        elif t is And:
            r = p_and(self.af(f.left, s), self.af(f.right, s))
        elif t is Or:
            r = p_or(self.af(f.left, s), self.af(f.right, s))
        elif t is Next:
            r = to_prop(f.arg)
        elif t is Finally:
            r = p_or(self.af(f.arg, s), p_atom(f))
        elif t is Globally:
            r = p_and(self.af(f.arg, s), p_atom(f))
        elif t in (Until, WeakUntil):
            r = p_or(self.af(f.right, s), p_and(self.af(f.left, s), p_atom(f)))
        elif t in (Release, StrongRelease):
            r = p_and(self.af(f.right, s), p_or(self.af(f.left, s), p_atom(f)))
        else:
            raise TypeError(f"af needs a formula in negation normal form, got {t.__name__}")
        self._af[key] = r
        return r

    def step(self, p: Prop, s: int) -> Prop:
        """``af`` of a state formula: the successor state of the derivative automaton."""
        key = (p, s)
        hit = self._step.get(key)
        if hit is not None:
            return hit
        result = P_FALSE
        for term in p:
            t = P_TRUE
            for atom in term:
                t = p_and(t, self.af(atom, s))
                if not t:
                    break
            result = p_or(result, t)
            if result == P_TRUE:
                break
        self._step[key] = result
        return result
