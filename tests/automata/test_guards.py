"""Guards: the cubes cover exactly the required letters (modulo don't-cares), and print right."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlcert.automata.guards import (
    cube_letters, cubes_letters, cubes_of, guard_to_hoa, guard_to_string,
)
from ltlcert.ltl import holds, parse


@st.composite
def tables(draw, max_k=6):
    k = draw(st.integers(0, max_k))
    n = 1 << k
    bits = np.arange(n)
    on_mask, dc_mask = draw(st.integers(0, (1 << n) - 1)), draw(st.integers(0, (1 << n) - 1))
    on = np.array([on_mask >> int(x) & 1 for x in bits], dtype=bool)
    dc = np.array([dc_mask >> int(x) & 1 for x in bits], dtype=bool) & ~on
    return k, on, dc


@settings(max_examples=300)
@given(tables())
def test_cubes_cover_on_and_stay_inside_on_or_dont_care(case):
    k, on, dc = case
    cubes = cubes_of(on)
    assert np.array_equal(cubes_letters(cubes, k), on)
    relaxed = cubes_of(on, dc)
    covered = cubes_letters(relaxed, k)
    assert not (on & ~covered).any()
    assert not (covered & ~(on | dc)).any()
    for pos, neg in cubes:
        assert pos & neg == 0 and (pos | neg) < (1 << k)


@settings(max_examples=150)
@given(tables(max_k=4))
def test_guard_strings_denote_the_same_letters(case):
    k, on, _ = case
    aps = ["a", "b", "F", "x y"][:k]
    cubes = cubes_of(on)
    formula = parse(guard_to_string(cubes, aps))
    for letter in range(1 << k):
        word = [{p for i, p in enumerate(aps) if letter >> i & 1}]
        assert holds(formula, [], word) == on[letter]
    assert _eval_hoa(guard_to_hoa(cubes), k) == [bool(x) for x in on]


def _eval_hoa(label, k):
    # Independent evaluation: rewrite HOA syntax into Python's and evaluate per letter.
    expr = label.replace("!", " not ").replace("&", " and ").replace("|", " or ")
    out = []
    for letter in range(1 << k):
        env = {"t": True, "f": False}
        text = expr
        for i in reversed(range(k)):
            text = text.replace(str(i), str(bool(letter >> i & 1)))
        out.append(bool(eval(text, env)))
    return out


def test_minimal_examples():
    aps = ["a", "b"]
    assert guard_to_string(cubes_of(np.array([0, 1, 0, 1], bool)), aps) == "a"
    assert guard_to_string(cubes_of(np.array([1, 0, 1, 0], bool)), aps) == "!a"
    assert guard_to_string(cubes_of(np.array([0, 1, 1, 1], bool)), aps) == "a | b"
    assert guard_to_string(cubes_of(np.array([0, 1, 1, 0], bool)), aps) == "a & !b | !a & b"
    assert guard_to_string(cubes_of(np.ones(4, bool)), aps) == "true"
    assert guard_to_string(cubes_of(np.zeros(4, bool)), aps) == "false"
    assert guard_to_hoa(cubes_of(np.array([0, 1, 1, 0], bool))) == "0&!1 | !0&1"
    assert guard_to_hoa([]) == "f" and guard_to_hoa([(0, 0)]) == "t"
    # With a and b exclusive (letter 3 unrealizable) "a & !b" shrinks to "a".
    on, dc = np.array([0, 1, 0, 0], bool), np.array([0, 0, 0, 1], bool)
    assert cubes_of(on, dc) == [(1, 0)]


def test_three_variable_cover_is_minimal():
    # Majority of a, b, c: three 2-literal primes, all essential.
    on = np.array([bin(x).count("1") >= 2 for x in range(8)])
    cubes = cubes_of(on)
    assert len(cubes) == 3 and all(bin(p).count("1") == 2 and n == 0 for p, n in cubes)
    assert guard_to_string(cubes, ["a", "b", "c"]) == "a & b | a & c | b & c"


def test_ten_propositions():
    rng = np.random.default_rng(1)
    on = rng.random(1 << 10) < 0.3
    assert np.array_equal(cubes_letters(cubes_of(on), 10), on)


def test_cube_letters():
    assert cube_letters((1, 2), 2).tolist() == [False, True, False, False]
    assert cube_letters((0, 0), 0).tolist() == [True]


def test_bad_tables():
    with pytest.raises(ValueError, match=r"2\*\*k"):
        cubes_of(np.ones(3, bool))
    with pytest.raises(ValueError, match="dont_care"):
        cubes_of(np.ones(4, bool), np.ones(2, bool))


@pytest.mark.parametrize("k", [7, 8, 10])
def test_isop_covers_exactly_within_the_dont_cares(k):
    # From ISOP_APS propositions on cubes_of uses Minato–Morreale's ISOP (Quine–McCluskey's
    # 3**k implicants took seconds a guard); the cover must stay exact and irredundant.
    from ltlcert.automata.guards import ISOP_APS, cubes_letters, cubes_of

    assert k >= ISOP_APS
    rng = np.random.default_rng(k)
    for _ in range(40 if k < 10 else 12):
        on = rng.random(1 << k) < rng.random()
        dc = (rng.random(1 << k) < 0.3) & ~on
        cubes = cubes_of(on, dc)
        cover = cubes_letters(cubes, k)
        assert (cover >= on).all() and not (cover & ~(on | dc)).any()
        for i in range(len(cubes)):       # irredundant: no cube can be dropped
            rest = cubes_letters(cubes[:i] + cubes[i + 1:], k)
            assert not (rest >= on).all()
    assert cubes_of(np.ones(1 << k, bool)) == [(0, 0)]
    one = np.zeros(1 << k, bool)
    one[5] = True
    assert cubes_of(one) == [(5, ((1 << k) - 1) & ~5)]
