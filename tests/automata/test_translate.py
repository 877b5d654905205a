"""translate(): sizes, determinism, literature formulas, limits, post-processing helpers."""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ltlcert.automata import accepts, check_ldba, translate
from ltlcert.automata.catalog import LITERATURE
from ltlcert.automata.derivative import implies
from ltlcert.automata.explicit import Raw, postprocess, strong_components
from ltlcert.errors import LTLSyntaxError, TranslationLimitError
from ltlcert.ltl import AP, Finally, Next, holds, nnf, parse

PAPER_BOUNDS = [
    ("F(a & F b)", 3),
    ("F(a & F(b & F(c & F d)))", 5),
    ("F(a & F d) | F(b & (!c U d))", 4),
]


@pytest.mark.parametrize("formula, bound", PAPER_BOUNDS)
def test_paper_formulas_are_small_and_deterministic(formula, bound):
    aut = translate(formula)
    check_ldba(aut)
    assert aut.is_deterministic and aut.in_deterministic_part.all()
    assert aut.n_states <= bound
    assert aut.n_acc == 1


def test_example_1_states_are_named_by_their_formulas():
    aut = translate("F(a & F b)")
    assert aut.state_names == ("F(Fb & a)", "Fb", "true")
    # Only the accepting sink's loop is accepting.
    assert aut.acc[0].sum() == 4 and aut.acc[0, 2].all()


def test_generalized_recurrence_keeps_two_sets_on_one_state():
    aut = translate("GF a & GF b")
    assert (aut.n_states, aut.n_acc, aut.is_deterministic) == (1, 2, True)
    a, b = 0b01, 0b10
    assert aut.acc[0, 0, a] and not aut.acc[0, 0, b]
    assert aut.acc[1, 0, b] and not aut.acc[1, 0, a]


def test_persistence_needs_epsilon():
    aut = translate("FG a")
    check_ldba(aut)
    assert aut.has_epsilon and not aut.in_deterministic_part[aut.initial]
    assert accepts(aut, [set(), set()], [{"a"}])
    assert not accepts(aut, [], [{"a"}, set()])


@pytest.mark.parametrize("entry", LITERATURE, ids=[e.name for e in LITERATURE])
def test_literature_formula_is_fast_valid_and_correct(entry):
    f = parse(entry.formula)
    start = time.perf_counter()
    aut = translate(f)
    elapsed = time.perf_counter() - start
    check_ldba(aut)
    assert elapsed < 0.5, f"{entry.formula} took {elapsed:.2f} s"
    assert aut.state_names is not None and len(aut.state_names) == aut.n_states
    rng = np.random.default_rng(len(entry.formula))
    aps = sorted(f.aps)
    for _ in range(20):
        word = [{p for p in aps if rng.random() < 0.5} for _ in range(rng.integers(1, 7))]
        cut = int(rng.integers(0, len(word)))
        assert accepts(aut, word[:cut], word[cut:]) == holds(f, word[:cut], word[cut:])


def test_constants_and_propositions():
    for text, n in (("true", 1), ("false", 1), ("a", 3), ("!a", 3), ("a & !a", 1)):
        aut = translate(text)
        check_ldba(aut)
        assert aut.n_states == n, text
    assert accepts(translate("true"), [], [set()])
    assert not accepts(translate("false"), [], [set()])
    assert translate("a & !a").aps == ("a",)  # the letters keep the formula's propositions


def test_formula_object_and_string_agree():
    a, b = AP("a"), AP("b")
    f = Finally(a & Finally(b))
    x, y = translate(f), translate("F(a & F b)")
    assert np.array_equal(x.next, y.next) and np.array_equal(x.acc, y.acc)


def test_every_operator_translates():
    for text in ("a W b", "a M b", "a R b", "a U b", "a xor b", "a <-> X b", "a -> b", "X a",
                 "G(a M b) | F(a W !b)", "(a R b) xor F c"):
        aut = translate(text)
        check_ldba(aut)


def test_syntax_error_is_reported():
    with pytest.raises(LTLSyntaxError):
        translate("F(a &")


def test_max_states_raises_translation_limit_error():
    with pytest.raises(TranslationLimitError, match="max_states=3"):
        translate("F(a & F(b & F(c & F d)))", max_states=3)
    with pytest.raises(TranslationLimitError, match="max_states"):
        translate("GF a -> GF b", max_states=2)


def test_too_many_propositions_and_too_deep():
    many = " & ".join(f"F p{i}" for i in range(13))
    with pytest.raises(TranslationLimitError, match="atomic propositions"):
        translate(many)
    deep = AP("a")
    for _ in range(10_000):
        deep = Next(deep)
    with pytest.raises(TranslationLimitError, match="nested"):
        translate(deep)


def test_deep_negations_simplify_away():
    f = AP("a")
    for _ in range(10_000):
        f = ~f
    aut = translate(f)  # !!…!a = a: no RecursionError, a tiny automaton
    assert aut.n_states == 3


def test_syntactic_implication_is_sound_on_lassos():
    from ltlcert.testing import decode_formula

    rng = np.random.default_rng(0)
    shown = 0
    for _ in range(400):
        f, g = (nnf(decode_formula(rng.bytes(24), ("a", "b"), 3)) for _ in range(2))
        if not implies(f, g):
            continue
        shown += 1
        for _ in range(8):
            word = [{p for p in "ab" if rng.random() < 0.5} for _ in range(rng.integers(1, 5))]
            if holds(f, word[:1], word[1:] or word):
                assert holds(g, word[:1], word[1:] or word), (f, g, word)
    assert shown > 20


def test_strong_components_matches_scipy():
    rng = np.random.default_rng(1)
    for _ in range(50):
        n = int(rng.integers(1, 40))
        e = int(rng.integers(0, 3 * n))
        src, dst = rng.integers(0, n, e), rng.integers(0, n, e)
        ours = strong_components(n, src, dst)
        graph = csr_matrix((np.ones(e), (src, dst)), shape=(n, n))
        _, theirs = connected_components(graph, directed=True, connection="strong")
        # Same partition: the label pairs correspond one to one.
        assert len(set(zip(ours, theirs))) == len(set(ours)) == len(set(theirs))


def test_postprocess_merges_empty_states_and_bisimilar_states():
    # 0 -a-> 1 (acc loop), 0 -!a-> 2 (acc loop, bisimilar to 1); 3 unreachable; 4, 5 dead.
    nxt = np.array([[2, 1], [1, 1], [2, 2], [3, 3], [5, 5], [4, 4]])
    bits = np.array([[0, 0], [1, 1], [1, 1], [1, 1], [0, 0], [0, 0]])
    raw = Raw(nxt, bits, [()] * 6, np.ones(6, dtype=bool), [str(i) for i in range(6)], 1)
    out = postprocess(raw)
    assert out.n == 2 and out.bits[0].sum() == 0 and (out.bits[1] == 1).all()
    # Dead states reachable from both parts: one sink per part, ε-edges to them dropped.
    nxt = np.array([[0, 1], [1, 1], [2, 3], [3, 3]])
    bits = np.array([[0, 0], [0, 0], [1, 0], [0, 0]])
    det = np.array([False, False, True, True])
    raw = Raw(nxt, bits, [(2, 3), (), (), ()], det, list("wxyz"), 1)
    out = postprocess(raw)
    assert out.n == 4 and out.names.count("false") == 2
    assert sorted(out.det.tolist()) == [False, False, True, True]
    assert all(len(e) <= 1 for e in out.eps)


def test_docstring_examples_run():
    import doctest
    import importlib

    # importlib: the package re-exports functions under the same names as the modules.
    for name in ("translate", "lasso", "annotate"):
        module = importlib.import_module(f"ltlcert.automata.{name}")
        failed, tried = doctest.testmod(module)
        assert tried > 0 and failed == 0, module.__name__


def test_shared_subtrees_do_not_blow_up():
    # NNF of nested <-> shares subtrees: the tree is exponential, the DAG linear.
    text = "a"
    for i in range(16):
        text = f"({'abcd'[i % 4]} <-> X({text}))"
    start = time.perf_counter()
    aut = translate(text)
    assert time.perf_counter() - start < 3.0
    check_ldba(aut)
    assert aut.is_deterministic


# Sizes reached when the table in README.md was made: a regression bound, not a target.
SIZE_BOUNDS = {
    "G((q & !r & F r) -> (!p U r))": 4, "!p W (p W (!p W (p W G !p)))": 6,
    "G !q | F(q & (!p W s))": 8, "G((q & !r & F r) -> (p -> (!r U (s & !r))) U r)": 4,
    "G(p -> F(s & X F t))": 4, "G(p -> F(s & !z & X(!z U t)))": 4, "FG a": 3,
    "FG a | GF b": 4, "GF a -> GF b": 4, "(GF a -> GF b) & (GF c -> GF d)": 7,
    "FG(a | X b)": 4, "GF a & GF b & GF c": 1,
}
NOT_DETERMINISTIC = {"G !q | F(q & (!p W s))", "FG a", "FG a | GF b", "GF a -> GF b",
                     "FG a & GF b", "(GF a -> GF b) & (GF c -> GF d)", "FG(a | X b)"}


@pytest.mark.parametrize("entry", LITERATURE, ids=[e.name for e in LITERATURE])
def test_literature_sizes_and_owl(entry):
    from ltlcert.automata import annotate

    aut = translate(entry.formula)
    assert aut.is_deterministic == (entry.formula not in NOT_DETERMINISTIC)
    assert aut.n_states <= SIZE_BOUNDS.get(entry.formula, 5)
    if entry.owl is not None:  # Owl's sizes leave out the rejecting sink
        assert aut.n_states - int(annotate(aut).trap.sum()) <= entry.owl


def test_output_does_not_depend_on_the_hash_seed():
    import os
    import subprocess
    import sys

    script = (
        "import hashlib\n"
        "from ltlcert.automata import translate\n"
        "from ltlcert.automata.catalog import LITERATURE\n"
        "h = hashlib.sha256()\n"
        "for e in LITERATURE:\n"
        "    A = translate(e.formula)\n"
        "    h.update(A.next.tobytes() + A.acc.tobytes() + repr(A.eps).encode())\n"
        "    h.update('|'.join(A.state_names).encode())\n"
        "print(h.hexdigest())\n")
    digests = set()
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             env=env, timeout=120, check=True)
        digests.add(out.stdout.strip())
    assert len(digests) == 1


def _cubes(count):
    """``count`` distinct cubes over a, b, c, d (partial ones too: 80 exist)."""
    import itertools

    out = []
    for signs in itertools.product((None, False, True), repeat=4):
        lits = [p if v else f"!{p}" for p, v in zip("abcd", signs) if v is not None]
        out += [" & ".join(lits)] if lits else []
    return out[:count]


def test_more_than_62_acceptance_sets_raise_translation_limit_error():
    # Marks are int64 masks: 64 sets used to give an automaton accepting nothing.
    every_letter = [{p for i, p in enumerate("abcd") if s >> i & 1} for s in range(16)]
    ok = translate(" & ".join(f"GF({c})" for c in _cubes(62)))
    assert ok.n_acc == 62 and accepts(ok, [], every_letter)
    for count in (63, 64):
        with pytest.raises(TranslationLimitError, match="acceptance sets; at most 62"):
            translate(" & ".join(f"GF({c})" for c in _cubes(count)))
    # The tableau has one set per U subformula (and the F): 64 used to raise OverflowError.
    with pytest.raises(TranslationLimitError, match="tableau automaton needs 64 acceptance"):
        translate("F G (" + "a U (" * 63 + "b" + ")" * 63 + ")")


@pytest.mark.parametrize("formula,expected", [
    ("F a", True), ("F(a & F b)", True), ("!c U b", True), ("F(a & X b)", True),
    ("G a", False), ("GF a", False), ("GF a & GF b & G !c", False), ("FG a", False),
    ("G(a -> F b)", False)])
def test_first_acceptance_satisfies_exactly_on_cosafety_shapes(formula, expected):
    aut = translate(formula)
    assert aut.first_acceptance_satisfies is expected
    # co-safety translations have exactly one accepting sink; these recurrences none
    assert aut.accepting_sinks().sum() == (1 if expected else 0) or formula == "G a"
