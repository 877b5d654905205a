"""Property tests: translate(φ) accepts exactly the lassos on which φ holds (ltl.holds).

Random formulas use every connective (depth ≤ 5, 1–4 propositions; ltlcert.testing); each
formula is checked on 10 random lassos, 200 formulas per run: 2,000 formula × word cases.
"""

from __future__ import annotations

import hypothesis.strategies as st
import numpy as np
from hypothesis import given, settings

from ltlcert.automata import accepts, annotate, check_ldba, translate
from ltlcert.automata.ldba import letter_of
from ltlcert.ltl import Not, holds
from ltlcert.testing import ap_tuples, decode_formula, formulas, lassos

WORDS_PER_FORMULA = 10


@st.composite
def formula_with_words(draw):
    aps = draw(ap_tuples(4))
    # Two thirds of the formulas from long byte strings: hypothesis favours short ones, which
    # decode to tiny formulas.
    big = st.binary(min_size=24, max_size=64).map(lambda d: decode_formula(d, aps, 5))
    f = draw(st.one_of(formulas(aps, max_depth=5), big, big))
    words = draw(st.lists(lassos(aps), min_size=WORDS_PER_FORMULA, max_size=WORDS_PER_FORMULA))
    return f, words


@settings(max_examples=200)
@given(formula_with_words())
def test_translation_agrees_with_semantics(case):
    f, words = case
    aut = translate(f)
    check_ldba(aut)
    if aut.is_deterministic:
        assert aut.in_deterministic_part.all()
    for prefix, loop in words:
        assert accepts(aut, prefix, loop) == holds(f, prefix, loop), (str(f), prefix, loop)


@settings(max_examples=60)
@given(formula_with_words())
def test_negation_complements_and_traps_are_sound(case):
    f, words = case
    aut, neg = translate(f), translate(Not(f))
    trap_start = annotate(aut).trap[aut.initial]
    for prefix, loop in words[:5]:
        yes = accepts(aut, prefix, loop)
        assert yes != accepts(neg, prefix, loop)
        assert not (yes and trap_start)


@settings(max_examples=40)
@given(formula_with_words())
def test_translation_is_deterministic_across_calls(case):
    f, _ = case
    x, y = translate(f), translate(f)
    assert np.array_equal(x.next, y.next) and np.array_equal(x.acc, y.acc)
    assert x.eps == y.eps and x.state_names == y.state_names


def _strengthen(f):
    """A co-safety formula from an NNF one: G → F, R → M, W → U (independent of translate)."""
    from ltlcert.ltl import (
        Finally, Globally, Release, StrongRelease, Until, WeakUntil, nnf, postorder,
    )

    swap = {Globally: Finally, Release: StrongRelease, WeakUntil: Until}
    done = {}
    for g in postorder(nnf(f)):
        kids = [done[c] for c in g.children]
        done[g] = swap.get(type(g), type(g))(*kids) if kids else g
    return done[nnf(f)]


@st.composite
def fragment_with_words(draw):
    """G ψ, GF ψ (ψ co-safety), and Boolean combinations of them: the deterministic rules."""
    from ltlcert.ltl import And, Finally, Globally, Or

    aps = draw(ap_tuples(3))
    psi = [_strengthen(draw(formulas(aps, max_depth=4))) for _ in range(2)]
    parts = [Globally(psi[0]), Globally(Finally(psi[1]))]
    shape = draw(st.integers(0, 3))
    f = parts[shape] if shape < 2 else (And if shape == 2 else Or)(*parts)
    words = draw(st.lists(lassos(aps), min_size=WORDS_PER_FORMULA, max_size=WORDS_PER_FORMULA))
    return f, words


@settings(max_examples=80)
@given(fragment_with_words())
def test_deterministic_constructions_agree_with_semantics(case):
    f, words = case
    aut = translate(f)
    check_ldba(aut)
    assert aut.is_deterministic, str(f)
    for prefix, loop in words:
        assert accepts(aut, prefix, loop) == holds(f, prefix, loop), (str(f), prefix, loop)


def _enters_accepting_sink(aut, prefix, loop) -> bool:
    """The deterministic run on prefix · loop^ω passes through an accepting sink."""
    sinks, q, known = aut.accepting_sinks(), aut.initial, set(aut.aps)
    code = lambda word: [letter_of(aut.aps, x & known) for x in word]  # noqa: E731
    # n_states + 1 rounds of the loop: a run that reaches a sink at all has by then
    for letter in code(prefix) + code(loop) * (aut.n_states + 1):
        if sinks[q]:
            return True
        q = int(aut.next[q, letter])
    return bool(sinks[q])


@settings(max_examples=150)
@given(formula_with_words())
def test_accepting_sinks_and_first_acceptance_agree_with_semantics(case):
    # A run through an accepting sink satisfies φ; where every accepting edge is a sink's loop
    # (first_acceptance_satisfies), φ holds exactly on the words whose run reaches a sink.
    f, words = case
    aut = translate(f)
    if not aut.is_deterministic:
        return
    for prefix, loop in words:
        reached, sat = _enters_accepting_sink(aut, prefix, loop), holds(f, prefix, loop)
        assert sat or not reached, (str(f), prefix, loop)
        if aut.first_acceptance_satisfies:
            assert sat == reached, (str(f), prefix, loop)
