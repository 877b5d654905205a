"""LTL → LDBA (Definition 2 of the paper) for every LTL formula.

The formula is put in negation normal form and simplified (:func:`ltlcert.ltl.nnf`,
:func:`ltlcert.ltl.simplify`), then translated by the first construction that applies:

1. **Deterministic, by derivatives** — co-safety and safety formulas (syntactic fragments):
   the "after"-function automaton of Esparza, Křetínský and Sickert ("A unified translation
   of linear temporal logic to ω-automata", J. ACM 2020), whose states are formulas modulo
   propositional equivalence (:mod:`ltlcert.automata.derivative`). Co-safety: the sink
   ``true`` carries the only accepting loop. Safety: every edge avoiding ``false`` is
   accepting. ``G F ψ`` with co-safety ψ: the derivative of ``F ψ`` restarted each time it
   reaches ``true`` (that edge is accepting) — a deterministic Büchi automaton. ``G ψ`` with
   co-safety ψ: the Miyano–Hayashi breakpoint over generations of obligations af(ψ, ·)
   (S. Miyano, T. Hayashi, "Alternating finite automata on ω-words", TCS 32, 1984).
2. **Deterministic, compositionally** — a conjunction of deterministic parts is their product
   with the acceptance sets side by side (generalized Büchi: ``GF a & GF b`` has one state
   and m = 2); a disjunction is the product of their (degeneralized) Büchi automata.
   Otherwise the derivative automaton with safety or co-safety acceptance, or the tableau
   TGBA's deterministic breakpoint automaton, is used when an exact language-inclusion check
   (a product with the tableau TGBA) proves it equivalent (:mod:`ltlcert.automata.tgba`).
3. **Limit-deterministic in general** — the tableau TGBA (Couvreur 1999) semi-determinised by
   the breakpoint construction (Courcoubetis and Yannakakis 1988, as in Seminator:
   Blahoudek et al., LPAR 2017): subset construction for Q_N, ε-jumps into breakpoint states.

Every result is post-processed (:func:`ltlcert.automata.explicit.postprocess`): unreachable
states removed, empty-language states merged into a rejecting sink (one per part that needs
it), useless acceptance marks dropped, bisimilar states merged. States are named by the
formula they stand for where there is one.
"""

from __future__ import annotations

import numpy as np

from ltlcert.automata.budget import MAX_SECONDS, MAX_WORK, Work, current
from ltlcert.automata.derivative import (
    P_FALSE, P_TRUE, AfContext, canonical, formula_name, is_cosafety, is_safety,
    prop_to_formula, to_prop,
)
from ltlcert.automata.explicit import (
    Raw, compose, degeneralize, explore, postprocess, product, to_ldba,
)
from ltlcert.automata.ldba import LDBA
from ltlcert.automata.tgba import (
    TGBA, accepting_product_cycle, deterministic_if_exact, semi_deterministic,
)
from ltlcert.errors import TranslationLimitError
from ltlcert.ltl.syntax import And, Finally, Formula, Globally, Or

__all__ = ["translate", "MAX_APS", "MAX_DEPTH", "MAX_WORK", "MAX_SECONDS"]

MAX_APS = 12
"""More atomic propositions would make the dense letter tables (2**k columns) too large."""
DET_ATTEMPT_STATES = 200
"""State bound for the deterministic-breakpoint attempt (TGBA and result each)."""
DET_ATTEMPT_WORK = 300_000
"""Step bound (:mod:`ltlcert.automata.budget`) for each such attempt: a failed one must stay
cheap next to the construction that follows it."""
MAX_DEPTH = 250
"""Deeper formulas (after simplification) are refused rather than risking a RecursionError."""



class _Ctx:
    def __init__(self, aps: tuple[str, ...], budget: int, work: Work,
                 af: AfContext | None = None):
        self.aps = aps
        self.work = work
        self.n_letters = 1 << len(aps)
        self.budget = budget
        self.af = af or AfContext(aps)
        self.tgbas: dict[Formula, TGBA] = {}
        self.dets: dict[Formula, Raw | None] = {}
        self.ldbas: dict[Formula, Raw] = {}
        self.subs: dict[tuple[str, ...], _Ctx] = {}

    def sub(self, aps: tuple[str, ...]) -> "_Ctx":
        """The context of a subformula over its own propositions (same budgets)."""
        if aps not in self.subs:
            self.subs[aps] = _Ctx(aps, self.budget, self.work)
        return self.subs[aps]

    def own(self, f: Formula, build, cache: dict):
        """``build(f, ctx')`` in the context of f's own propositions, lifted to ours and
        memoised: a conjunct over 2 of 10 propositions is built on 4 letters, not 1,024."""
        if f not in cache:
            aps = tuple(sorted(f.aps))
            if aps == self.aps:
                cache[f] = build(f, self)
            else:
                raw = build(f, self.sub(aps))
                cache[f] = None if raw is None else _lift(raw, aps, self.aps, self.work)
        return cache[f]

    def tgba(self, f: Formula) -> TGBA:
        """The tableau of ``f`` (built once per translation; a complete one fits any budget)."""
        hit = self.tgbas.get(f)
        if hit is None:
            hit = self.tgbas[f] = TGBA(f, self.aps, self.budget, self.work)
        elif len(hit.states) > self.budget:
            raise TranslationLimitError(
                f"the tableau automaton needs more than max_states={self.budget} states")
        hit.work = self.work      # what follows is paid by this context, not by an attempt's
        return hit


def _lift(raw: Raw, sub_aps: tuple[str, ...], aps: tuple[str, ...], work: Work) -> Raw:
    """``raw`` over ``sub_aps`` read over the letters of ``aps`` ⊇ ``sub_aps``."""
    letters = np.arange(1 << len(aps))
    proj = np.zeros_like(letters)
    for j, p in enumerate(sub_aps):
        proj |= ((letters >> aps.index(p)) & 1) << j
    work.charge(raw.n * letters.size, "lifting a part to all propositions")
    return Raw(raw.next[:, proj], raw.bits[:, proj], raw.eps, raw.det, raw.names, raw.m,
               raw.initial)


def _name(p) -> str:
    return formula_name(prop_to_formula(p))


def _derivative(f: Formula, ctx: _Ctx, kind: str) -> Raw:
    """Derivative DFA of a co-safety (``kind="cosafety"``) or safety formula, m = 1."""
    def letter_fn(p, s):
        p2 = ctx.af.step(p, s)
        if kind == "cosafety":
            return p2, int(p == P_TRUE)
        return p2, int(p != P_FALSE and p2 != P_FALSE)

    return explore(to_prop(f), letter_fn, ctx.n_letters, 1, ctx.budget, name_fn=_name,
                   what="derivative automaton", work=ctx.work)


def _recurrence(psi: Formula, ctx: _Ctx) -> Raw:
    """DBA of ``G F ψ`` for co-safety ψ: track ``F ψ``, restart when it becomes true."""
    start = to_prop(Finally(psi) if not isinstance(psi, Finally) else psi)

    def letter_fn(p, s):
        p2 = ctx.af.step(p, s)
        return (start, 1) if p2 == P_TRUE else (p2, 0)

    gf = formula_name(Globally(Finally(psi)) if not isinstance(psi, Finally) else Globally(psi))
    return explore(start, letter_fn, ctx.n_letters, 1, ctx.budget,
                   name_fn=lambda p: gf if p == start else f"{gf} & ({_name(p)})",
                   what="recurrence automaton", work=ctx.work)


def _invariance(psi: Formula, ctx: _Ctx) -> Raw:
    """DBA of ``G ψ`` for co-safety ψ: a breakpoint over obligations (Miyano–Hayashi).

    A state (O, N) holds the conjunction O of the pending obligations of one generation of
    positions and N of those of later positions; reading σ adds af(ψ, σ), the obligation of
    the current position, to N. When O becomes true the edge is accepting and N becomes the
    next generation. Every position's obligation is discharged (Gψ holds) iff this happens
    infinitely often; an obligation that becomes false sends the automaton to ``false``.
    """
    from ltlcert.automata.derivative import p_and

    def letter_fn(key, s):
        o, n = key
        o2, n2 = ctx.af.step(o, s), p_and(ctx.af.step(n, s), ctx.af.af(psi, s))
        if o2 == P_FALSE or n2 == P_FALSE:
            return (P_FALSE, P_FALSE), 0
        return ((n2, P_TRUE), 1) if o2 == P_TRUE else ((o2, n2), 0)

    g = formula_name(Globally(psi))

    def name_fn(key):
        o, n = key
        if o == P_FALSE:
            return "false"
        parts = [g] + [f"({_name(x)})" for x in (o, n) if x != P_TRUE]
        return " & ".join(parts)

    return explore((P_TRUE, P_TRUE), letter_fn, ctx.n_letters, 1, ctx.budget,
                   name_fn=name_fn, what="invariance automaton", work=ctx.work)


def _deterministic(f: Formula, ctx: _Ctx) -> Raw | None:
    """A deterministic automaton for ``f`` when one of the cheap rules applies, else None."""
    return ctx.own(f, _deterministic_rules, ctx.dets)


def _deterministic_rules(f: Formula, ctx: _Ctx) -> Raw | None:
    if is_cosafety(f):
        return postprocess(_derivative(f, ctx, "cosafety"))
    if is_safety(f):
        return postprocess(_derivative(f, ctx, "safety"))
    if isinstance(f, Globally) and isinstance(f.arg, Finally) and is_cosafety(f.arg.arg):
        return postprocess(_recurrence(f.arg.arg, ctx))
    if isinstance(f, Globally) and is_cosafety(f.arg):
        return postprocess(_invariance(f.arg, ctx))
    if isinstance(f, (And, Or)):
        left = _deterministic(f.left, ctx)
        right = _deterministic(f.right, ctx) if left is not None else None
        if right is not None:
            if isinstance(f, And):
                return postprocess(product(left, right, "and", ctx.budget, ctx.work))
            left, right = (postprocess(degeneralize(x, ctx.budget, ctx.work))
                           for x in (left, right))
            return postprocess(product(left, right, "or", ctx.budget, ctx.work))
        if f.left.aps.isdisjoint(f.right.aps):
            # A deterministic automaton of the whole would give one of each part (fix a
            # lasso word for the other part's propositions); the parts' attempts failed.
            return None
    try:  # cheap attempts only: a failed one costs time the fallback needs
        budget = min(ctx.budget, DET_ATTEMPT_STATES)
        small = _Ctx(ctx.aps, budget, Work(DET_ATTEMPT_WORK, ctx.work), ctx.af)
        small.tgbas, small.dets = ctx.tgbas, ctx.dets
        d = _semantic_fragment(f, small)
        if d is None:
            d = deterministic_if_exact(small.tgba(f), budget)
    except TranslationLimitError:
        return None
    return postprocess(d) if d is not None else None


def _ldba(f: Formula, ctx: _Ctx) -> Raw:
    """Step 3 of the module docstring, compositional over ``&`` and ``|``.

    A conjunction (disjunction) with a part that has no deterministic automaton is the
    :func:`~ltlcert.automata.explicit.compose` of its parts' LDBAs, each built over its own
    propositions: the tableau of the whole formula expands a product of the parts'
    alternatives on every letter of all propositions (243 per letter on 1,024 letters for
    five strong-fairness pairs), the composition only reads the parts' automata.
    """
    return ctx.own(f, _ldba_rules, ctx.ldbas)


def _ldba_rules(f: Formula, ctx: _Ctx) -> Raw:
    d = _deterministic(f, ctx)
    if d is not None:
        return d
    if isinstance(f, (And, Or)):
        kind, parts, stack = type(f), [], [f]
        while stack:
            g = stack.pop()
            if isinstance(g, kind):
                stack += [g.right, g.left]
            else:
                parts.append(g)
        mode = "and" if kind is And else "or"
        return postprocess(compose([_ldba(g, ctx) for g in parts], mode, ctx.budget,
                                   ctx.work))
    return postprocess(semi_deterministic(ctx.tgba(f), ctx.budget))


def _semantic_fragment(f: Formula, ctx: _Ctx) -> Raw | None:
    """The derivative automaton with safety or co-safety acceptance, if provably exact.

    Always L(φ) ⊆ L(D_safety) (an af that is false cannot be satisfied) and
    L(D_cosafety) ⊆ L(φ). The converse inclusions are decided exactly by a product with the
    tableau TGBA of ¬φ (resp. φ): no accepting run whose D-run avoids ``false`` (resp.
    ``true``) forever. This catches safety and co-safety properties written outside the
    syntactic fragments, such as Dwyer's "between q and r" patterns.
    """
    from ltlcert.ltl import Not, nnf, postorder, simplify

    # GF/FG subformulas almost never sit in a safety or co-safety property: skip the checks.
    if any(isinstance(g, Globally) and isinstance(g.arg, Finally) or
           isinstance(g, Finally) and isinstance(g.arg, Globally) for g in postorder(f)):
        return None
    d = _derivative(f, ctx, "safety")
    neg = canonical(simplify(nnf(Not(f))))
    budget = ctx.budget * 50
    if not accepting_product_cycle(ctx.tgba(neg), d.next, d.initial,
                                   d.bits != 0, budget, prefix_any=False):
        return d
    d = _derivative(f, ctx, "cosafety")
    if not accepting_product_cycle(ctx.tgba(f), d.next, d.initial,
                                   d.bits == 0, budget, prefix_any=False):
        return d
    return None


def translate(formula: Formula | str, *, max_states: int = 10_000,
              max_work: int = MAX_WORK, max_seconds: float | None = MAX_SECONDS) -> LDBA:
    """Translate an LTL formula into an equivalent LDBA (see the module docstring).

    Parameters
    ----------
    formula : Formula or str
        The formula (Spot syntax when a string).
    max_states : int
        Bound on the states of every intermediate automaton.
    max_work : int
        Bound on the steps of the whole translation (edges built or visited, see
        :mod:`ltlcert.automata.budget`): what keeps its time and memory bounded when states
        are few but have many letters or alternatives.
    max_seconds : float or None
        Wall-clock backstop (None: none), read every few thousand steps and after parsing
        and simplifying.

    Returns
    -------
    LDBA
        Complete, satisfying :func:`ltlcert.automata.check_ldba`; deterministic (no ε-edges)
        whenever a rule of step 1 or 2 applies. Its ``aps`` are the formula's propositions,
        sorted.

    Raises
    ------
    LTLSyntaxError
        If ``formula`` is a string that does not parse.
    TranslationLimitError
        If an intermediate automaton would exceed ``max_states``, the translation would take
        more than ``max_work`` steps or ``max_seconds`` (parsing and simplification
        included), the formula has more than :data:`MAX_APS` propositions, or it is nested
        deeper than :data:`MAX_DEPTH` after simplification.

    Example
    -------
    >>> aut = translate("F(a & F b)")
    >>> aut.n_states, aut.is_deterministic
    (3, True)
    """
    if max_states < 1:
        raise TranslationLimitError(f"max_states must be positive, got {max_states}")
    work = Work(max_work, seconds=max_seconds)   # the budget covers parsing and simplifying
    with current(work):
        g, aps = _prepare(formula, work)
        ctx = _Ctx(aps, max_states, work)
        return to_ldba(_ldba(g, ctx), aps)


def _prepare(formula: Formula | str, work: Work) -> tuple[Formula, tuple[str, ...]]:
    """The simplified formula to translate and its propositions, paid from ``work``: one
    step per character parsed (paid before parsing) and per distinct node simplified (both
    linear); the depth is bounded before :func:`canonical`, whose cost grows with size ×
    depth and is paid as such (a formula 5,000 deep took 40 s there before it was refused)."""
    from ltlcert.ltl import nnf, parse, simplify

    if isinstance(formula, str):
        work.charge(len(formula), "parsing the formula")
        f = parse(formula)
        work.check_clock("parsing the formula")
    else:
        f = formula
    aps = tuple(sorted(f.aps))
    if len(aps) > MAX_APS:
        raise TranslationLimitError(
            f"the formula has {len(aps)} atomic propositions; at most {MAX_APS} are supported "
            f"(the letter tables have 2**k columns)")
    from ltlcert.ltl import postorder

    work.charge(sum(1 for _ in postorder(f)), "simplifying the formula")   # distinct nodes
    g = simplify(nnf(simplify(f)))
    work.check_clock("simplifying the formula")
    if g.depth > MAX_DEPTH:     # before canonical, which keeps the depth
        raise TranslationLimitError(
            f"the formula is nested {g.depth} deep after simplification; at most {MAX_DEPTH} "
            f"levels are supported")
    return canonical(g), aps
