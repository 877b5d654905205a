"""annotate(): one test per rule of docs/design.md §4–§7 (Algorithm 1, traps, V vector, b(e), E)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ltlcert.automata import LDBA, annotate, check_ldba, exclusive_letters, translate
from ltlcert.automata.guards import cubes_letters
from ltlcert.errors import AutomatonError
from ltlcert.testing import formulas


def make(nxt, acc, eps=None, det=None, k=1) -> LDBA:
    nxt = np.array(nxt, dtype=np.int64)
    acc = np.array(acc, dtype=bool).reshape(-1, *nxt.shape)
    n = nxt.shape[0]
    aut = LDBA(tuple("abcd"[:k]), 0, nxt, acc, tuple(eps or [()] * n),
               np.ones(n, dtype=bool) if det is None else np.array(det, dtype=bool))
    check_ldba(aut)
    return aut


def chain() -> LDBA:
    """0 -a-> 1 -a-> 2 (accepting loop on every letter); !a loops; 3 is a sink."""
    return make([[0, 1], [1, 2], [2, 2], [3, 3]], [[[0, 0], [0, 0], [1, 1], [0, 0]]])


# Example 1 of the paper --------------------------------------------------------------------

def test_example_1_edge_on_a_is_marked_only_over_realizable_letters():
    aut = translate("F(a & F b)")
    a, b, ab = 0b01, 0b10, 0b11
    q0, q1 = aut.initial, int(aut.next[aut.initial, a])
    over_w = annotate(aut, exclusive_letters(aut.aps, [["a", "b"]]))
    assert over_w.b[0, q0, a] and over_w.b[0, q1, b]
    assert not over_w.b[0, q0, ab]  # unrealizable letters are never marked
    assert over_w.sweep[0, q0] == 2 and over_w.e_cubes(q0, 1) == [(a, 0)]
    full = annotate(aut)
    assert full.b[0, q0, ab] and not full.b[0, q0, a]  # "one step from acceptance"
    assert full.sweep[0, q0] == 1


# Algorithm 1 ---------------------------------------------------------------------------------

def test_states_with_accepting_edges_start_with_g_one_and_mark_only_those():
    ann = annotate(chain())
    assert ann.sweep[0].tolist() == [2, 1, 0, -1]
    assert ann.b[0, 2].all()  # the F_0 edges themselves
    # State 1 marks its edge into sweep 0; its self-loop (not accepting) stays unmarked.
    assert ann.b[0, 1].tolist() == [False, True]
    assert ann.b[0, 0].tolist() == [False, True]
    assert not ann.b[0, 3].any()


def test_marks_use_g_at_the_start_of_the_sweep():
    # 0 -x-> 1 and 0 -y-> 4; 1 -> 2 (accepting); 4 -> 3 -> 2. Sweeps: 2:0, 1:1, 3:1, 0:2, 4:2.
    # At the start of sweep 2, g(4) = 0, so 0's edge into 4 (same sweep) is not marked.
    nxt = [[1, 4], [2, 1], [2, 2], [2, 3], [3, 4]]
    acc = np.zeros((1, 5, 2), dtype=bool)
    acc[0, 2] = True
    ann = annotate(make(nxt, acc))
    assert ann.sweep[0].tolist() == [2, 1, 0, 1, 2]
    assert ann.b[0, 0].tolist() == [True, False]
    assert ann.b[0, 4].tolist() == [True, False]


def _shuffled(aut: LDBA, perm: np.ndarray) -> LDBA:
    inv = np.argsort(perm)  # new state j is old state perm[j]
    eps = [tuple(int(inv[t]) for t in aut.eps[perm[j]]) for j in range(aut.n_states)]
    return LDBA(aut.aps, int(inv[aut.initial]), inv[aut.next[perm]], aut.acc[:, perm], eps,
                aut.in_deterministic_part[perm])


def _random_ldba(rng, n=6, k=2, m=2) -> LDBA:
    """Q_N = first half, Q_D = second half; random ε-edges from Q_N into Q_D."""
    h = n // 2
    nxt = np.concatenate([rng.integers(0, h, (h, 1 << k)), rng.integers(h, n, (n - h, 1 << k))])
    acc = rng.random((m, n, 1 << k)) < 0.15
    acc[:, :h] = False
    eps = [tuple(sorted(set(rng.integers(h, n, 2).tolist()))) if q < h and rng.random() < 0.5
           else () for q in range(n)]
    return make(nxt, acc, eps, [False] * h + [True] * (n - h), k)


def test_result_does_not_depend_on_state_order():
    rng = np.random.default_rng(3)
    for _ in range(40):
        aut = _random_ldba(rng)
        perm = rng.permutation(aut.n_states)
        x, y = annotate(aut), annotate(_shuffled(aut, perm))
        inv = np.argsort(perm)
        assert np.array_equal(x.sweep[:, perm], y.sweep)
        assert np.array_equal(x.b[:, perm], y.b)
        assert np.array_equal(x.trap[perm], y.trap)
        # ε-edges: compare as sets of (source, target, marks).
        ex = {(int(inv[s]), int(inv[t]), tuple(x.b_eps[:, j])) for j, (s, t) in
              enumerate(aut.eps_edges())}
        ey = {(int(s), int(t), tuple(y.b_eps[:, j])) for j, (s, t) in
              enumerate(y.ldba.eps_edges())}
        assert ex == ey


def test_sweeps_are_backward_distances_and_marks_follow_them():
    """Independent witness: BFS distances in the reversed graph (networkx)."""
    rng = np.random.default_rng(4)
    for _ in range(40):
        aut = _random_ldba(rng)
        w = rng.random(aut.n_letters) < 0.8
        ann = annotate(aut, w)
        for i in range(aut.n_acc):
            g = nx.DiGraph()
            g.add_nodes_from(range(aut.n_states))
            g.add_node("goal")
            for q in range(aut.n_states):
                for s in np.flatnonzero(w):
                    g.add_edge(int(aut.next[q, s]), q)
                for t in aut.eps[q]:
                    g.add_edge(t, q)
                if (aut.acc[i, q] & w).any():
                    g.add_edge("goal", q)
            dist = nx.single_source_shortest_path_length(g, "goal")
            want = [dist[q] - 1 if q in dist else -1 for q in range(aut.n_states)]
            assert ann.sweep[i].tolist() == want
            sw = ann.sweep[i]
            for q in range(aut.n_states):
                for s in range(aut.n_letters):
                    t = aut.next[q, s]
                    expect = w[s] and (aut.acc[i, q, s] or
                                       (sw[q] > 0 and sw[t] == sw[q] - 1))
                    assert ann.b[i, q, s] == expect
            for j, (q, t) in enumerate(aut.eps_edges()):
                assert ann.b_eps[i, j] == (sw[q] > 0 and sw[t] == sw[q] - 1)


def test_self_loops_are_marked_only_when_accepting():
    rng = np.random.default_rng(5)
    for _ in range(40):
        aut = _random_ldba(rng)
        ann = annotate(aut)
        loop = aut.next == np.arange(aut.n_states)[:, None]
        assert not (ann.b & loop[None] & ~aut.acc).any()


def test_epsilon_edges_are_marked_by_the_same_rule():
    # 0 ∈ Q_N loops; ε → 1 ∈ Q_D with an accepting loop on a; !a → 2 (sink).
    aut = make([[0, 0], [2, 1], [2, 2]], [[[0, 0], [0, 1], [0, 0]]],
               eps=[(1, 2), (), ()], det=[False, True, True])
    ann = annotate(aut)
    assert ann.sweep[0].tolist() == [1, 0, -1]
    assert ann.b_eps[0].tolist() == [True, False]  # into sweep 0 yes, into the sink no
    assert not ann.b[0, 0].any()  # the Q_N self-loops are not marked


# Traps ---------------------------------------------------------------------------------------

def test_traps_are_exact_over_realizable_letters():
    # 0 -a-> 1 (accepting loop on a); over letters without a, 0 can never accept.
    aut = make([[0, 1], [1, 1]], [[[0, 0], [1, 1]]])
    assert annotate(aut).trap.tolist() == [False, False]
    no_a = np.array([True, False])
    ann = annotate(aut, no_a)
    assert ann.trap.tolist() == [True, False]
    assert ann.syntactic_trap.tolist() == [True, False]
    assert not ann.b[0, :, 1].any()


def test_syntactic_and_exact_traps_disagree_on_transient_accepting_edges():
    # 0 -acc-> 1 (sink): g(0) = 1 (an F_0 edge) yet no accepting run starts in 0.
    aut = make([[1, 1], [1, 1]], [[[1, 1], [0, 0]]])
    ann = annotate(aut)
    assert ann.trap.tolist() == [True, True]
    assert ann.syntactic_trap.tolist() == [False, True]


def test_a_state_needs_every_set_on_one_cycle_to_escape_trap():
    # Two loops in different SCCs, each with one of the two sets: every state is a trap,
    # but state 0 reaches both sets, so Algorithm 1 calls it a non-trap.
    aut = make([[0, 1], [1, 1]], [[[1, 0], [0, 0]], [[0, 0], [1, 1]]])
    ann = annotate(aut)
    assert ann.trap.all() and ann.syntactic_trap.tolist() == [False, True]


def test_exact_traps_contain_syntactic_traps():
    rng = np.random.default_rng(6)
    for _ in range(60):
        aut = _random_ldba(rng)
        ann = annotate(aut, rng.random(aut.n_letters) < 0.7)
        assert not (ann.syntactic_trap & ~ann.trap).any()


# V vector, b(e), E ---------------------------------------------------------------------------

def test_v_vector_tables_for_two_sets():
    aut = translate("GF a & GF b")
    ann = annotate(aut)
    a, b, ab, none = 0b01, 0b10, 0b11, 0b00
    marked, nv = ann.marked(), ann.next_v()
    assert ann.full == 3 and marked.shape == (4, 1, 4)
    assert not marked[0].any()  # V = 0 marks nothing
    assert marked[3, 0].tolist() == [False, True, True, True]
    assert marked[1, 0].tolist() == [False, True, False, True]  # only F_0 still to visit
    assert marked[2, 0].tolist() == [False, False, True, True]
    # Clearing bits, and the reset when all are zero.
    assert nv[3, 0, a] == 2 and nv[3, 0, b] == 1 and nv[3, 0, none] == 3
    assert nv[2, 0, b] == 3 and nv[1, 0, a] == 3 and nv[3, 0, ab] == 3
    assert nv[1, 0, b] == 1


def test_b_of_edge_uses_v_before_the_update():
    ann = annotate(translate("GF a & GF b"))
    # From V = {F_1} (bit 1 only), the edge on b is marked and then resets V.
    assert ann.marked()[2, 0, 0b10] and ann.next_v()[2, 0, 0b10] == 3


def test_e_sets_are_realizable_marked_letters_with_dont_cares():
    aut = translate("F(a & F b)")
    w = exclusive_letters(aut.aps, [["a", "b"]])
    ann = annotate(aut, w)
    for v in range(1, 2):
        for q in range(aut.n_states):
            on = ann.e_letters()[v, q]
            assert np.array_equal(on, ann.marked()[v, q] & w)
            covered = cubes_letters(ann.e_cubes(q, v), len(aut.aps))
            assert np.array_equal(covered & w, on)  # exact on Σ_W
    assert ann.e_cubes(2, 1) == [(0, 0)]  # accepting sink: every letter ("true")


def test_e_of_a_state_whose_progress_is_an_epsilon_jump_is_its_targets_e():
    # 0 ∈ Q_N loops on every letter; its only marked edge is ε → 1, whose accepting loop is
    # on a. Letter edges alone would give E(0) = ∅ (r_n · 0 everywhere: no pull towards a).
    aut = make([[0, 0], [2, 1], [2, 2]], [[[0, 0], [0, 1], [0, 0]]],
               eps=[(1, 2), (), ()], det=[False, True, True])
    ann = annotate(aut)
    assert ann.e_letters()[1, 0].tolist() == [False, True] == ann.e_letters()[1, 1].tolist()
    assert ann.e_cubes(0, 1) == ann.e_cubes(1, 1)
    assert not ann.e_letters()[1, 2].any()        # the sink (a trap) has none


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(formulas(("a", "b"), 4), st.integers(0, 2**16 - 1))
def test_e_is_empty_only_at_traps(f, mask):
    # Every non-trap state has a marked way on for every pending set (letter or ε-edge), so
    # R_p's distance term always has a target off the traps; without ε-closure this fails
    # (e.g. F(a R !b)).
    aut = translate(f)
    w = (mask >> np.arange(aut.n_letters)) & 1 == 1
    w[0] |= not w.any()
    ann = annotate(aut, w)
    empty = ~ann.e_letters()[1:].any(axis=2)        # (V ≥ 1, q)
    assert not (empty & ~ann.trap[None]).any()
    direct = ann.marked() & w
    assert (ann.e_letters() >= direct).all()        # ε-closure only adds letters


def test_exclusive_letters_semantics():
    w = exclusive_letters(("a", "b", "c"), [["a", "b"], ["z"]])
    assert w.tolist() == [True, True, True, False, True, True, True, False]
    assert exclusive_letters(("a",), []).all()


def test_letters_shape_is_checked():
    with pytest.raises(AutomatonError, match="shape"):
        annotate(chain(), np.ones(3, dtype=bool))


def test_translated_semi_deterministic_automaton_marks_its_jumps():
    aut = translate("FG a | GF b")
    ann = annotate(aut)
    eps = aut.eps_edges()
    assert len(eps) == 2 and not aut.in_deterministic_part[aut.initial]
    # Both jumps lead into states with accepting edges: marked in sweep 1.
    assert ann.b_eps[0].all() and ann.sweep[0, aut.initial] == 1
    assert not ann.trap[aut.initial] and ann.trap.sum() == 1  # only the sink
    assert ann.marked_eps().shape == (2, 2) and ann.marked_eps()[1].all()


def test_annotation_caps_the_number_of_acceptance_sets():
    from ltlcert.automata.annotate import MAX_ANNOTATED_ACC_SETS

    # The V-vector tables have 2**m rows: m = 17 is refused, m = 16 still works.
    with pytest.raises(AutomatonError, match="17 acceptance sets; annotation supports at "
                                             "most 16"):
        annotate(make([[0, 0]], [[[1, 1]]] * (MAX_ANNOTATED_ACC_SETS + 1)))
    ann = annotate(make([[0, 0]], [[[1, 1]]] * MAX_ANNOTATED_ACC_SETS))
    assert ann.next_v().shape == (1 << 16, 1, 2) and (ann.next_v() == ann.full).all()
