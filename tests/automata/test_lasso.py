"""accepts(): lasso acceptance on hand-made LDBAs (ε-edges, m = 2) and a simulation witness."""

from __future__ import annotations

import numpy as np
import pytest

from ltlcert.automata import LDBA, accepts, check_ldba
from ltlcert.errors import AutomatonError


def make(aps, nxt, acc, eps=None, det=None, initial=0) -> LDBA:
    nxt = np.array(nxt, dtype=np.int64)
    acc = np.array(acc, dtype=bool).reshape(-1, *nxt.shape)
    n = nxt.shape[0]
    aut = LDBA(tuple(aps), initial, nxt, acc, tuple(eps or [()] * n),
               np.ones(n, dtype=bool) if det is None else np.array(det, dtype=bool))
    check_ldba(aut)
    return aut


def gf_a_and_gf_b() -> LDBA:
    # One state; letter bits (a = 1, b = 2); F_0 on letters with a, F_1 on letters with b.
    return make("ab", [[0, 0, 0, 0]], [[[0, 1, 0, 1]], [[0, 0, 1, 1]]])


def fg_a() -> LDBA:
    # 0 ∈ Q_N loops; ε → 1 ∈ Q_D: a loops accepting, !a → 2 (sink).
    return make("a", [[0, 0], [2, 1], [2, 2]], [[[0, 0], [0, 1], [0, 0]]],
                eps=[(1,), (), ()], det=[False, True, True])


def test_generalized_acceptance_needs_every_set():
    aut = gf_a_and_gf_b()
    assert accepts(aut, [], [{"a"}, {"b"}])
    assert accepts(aut, [{"a"}], [{"a", "b"}])
    assert not accepts(aut, [{"b"}], [{"a"}])
    assert not accepts(aut, [{"a"}, {"b"}], [set()])


def test_epsilon_jump_at_the_right_time():
    aut = fg_a()
    assert accepts(aut, [set(), {"a"}, set()], [{"a"}])
    assert not accepts(aut, [], [{"a"}, set()])
    assert not accepts(aut, [{"a"}], [set()])


def test_epsilon_is_taken_before_reading_a_letter():
    # G a where the only way into Q_D is an ε-edge out of the initial state: the jump must be
    # possible before the first letter is read.
    aut = make("a", [[3, 3], [2, 1], [2, 2], [3, 3]], [[[0, 0], [0, 1], [0, 0], [0, 0]]],
               eps=[(1,), (), (), ()], det=[False, True, True, False])
    assert accepts(aut, [], [{"a"}])
    assert not accepts(aut, [{"a"}, set()], [{"a"}])


def test_transient_accepting_edge_does_not_accept():
    aut = make("a", [[1, 1], [1, 1]], [[[1, 1], [0, 0]]])
    assert not accepts(aut, [], [{"a"}])
    assert not accepts(aut, [{"a"}], [set()])


def test_bad_words():
    with pytest.raises(AutomatonError, match="non-empty loop"):
        accepts(fg_a(), [{"a"}], [])
    # Propositions the automaton does not read are projected away.
    assert accepts(fg_a(), [{"z"}], [{"a", "z"}])


def _simulate(aut: LDBA, word: list[int], p: int) -> bool:
    """Deterministic automata only: run until (state, loop position) repeats."""
    q, i, seen, marks = aut.initial, 0, {}, []
    while (q, i) not in seen:
        seen[(q, i)] = len(marks)
        marks.append(aut.acc_bits()[q, word[i]])
        q = int(aut.next[q, word[i]])
        i = i + 1 if i + 1 < len(word) else p
    cycle = np.bitwise_or.reduce(np.array(marks[seen[(q, i)]:], dtype=np.int64))
    return int(cycle) == (1 << aut.n_acc) - 1


def test_matches_simulation_on_random_deterministic_automata():
    rng = np.random.default_rng(7)
    for _ in range(300):
        n, m, k = int(rng.integers(1, 6)), int(rng.integers(1, 3)), int(rng.integers(1, 3))
        nxt = rng.integers(0, n, (n, 1 << k))
        acc = rng.random((m, n, 1 << k)) < 0.3
        aut = make("ab"[:k], nxt, acc)
        length = int(rng.integers(1, 7))
        word = rng.integers(0, 1 << k, length).tolist()
        p = int(rng.integers(0, length))
        sets = [{x for j, x in enumerate("ab"[:k]) if s >> j & 1} for s in word]
        assert accepts(aut, sets[:p], sets[p:]) == _simulate(aut, word, p)


def test_a_str_letter_is_refused_as_by_holds():
    from ltlcert.automata import translate
    from ltlcert.ltl import holds, parse

    # "ab" used to be read as the set {"a", "b"} of characters.
    for check in (lambda: accepts(translate("G ab"), [], ["ab"]),
                  lambda: holds(parse("G ab"), [], ["ab"])):
        with pytest.raises(TypeError, match=r"loop\[0\] is the str 'ab'"):
            check()
    with pytest.raises(TypeError, match=r"prefix\[1\]"):
        accepts(fg_a(), [{"a"}, "a"], [{"a"}])


def test_more_than_62_acceptance_sets_are_refused():
    with pytest.raises(AutomatonError, match="63 acceptance sets; at most 62"):
        make("a", [[0, 0]], [[[1, 1]]] * 63)
    unchecked = LDBA(("a",), 0, np.zeros((1, 2), np.int64), np.ones((64, 1, 2), bool), ((),),
                     np.ones(1, bool))
    with pytest.raises(AutomatonError, match="64 acceptance sets"):
        accepts(unchecked, [], [{"a"}])  # int64 masks would wrap: refuse, never guess
    assert accepts(make("a", [[0, 0]], [[[1, 1]]] * 62), [], [set()])
