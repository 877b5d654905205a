"""The product M × A: against a direct, loop-based construction of docs/design.md §6's definition."""

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings, strategies as st

from ltlcert.errors import ModelError
from ltlcert.mdp import FiniteMDP, product, random_mdp

from mdp_automata import FORMULAS, hand_ldba


def reference(mdp, ldba, roots, track_v):
    """Reachable product states and choices, built one state at a time from the definition."""
    letters = mdp.label_letters(ldba.aps)
    full = (1 << ldba.n_acc) - 1
    start = [(int(s), ldba.initial, full) for s in roots]
    seen, todo, choices = set(start), list(start), {}
    t = mdp.transitions
    while todo:
        s, q, v = node = todo.pop()
        out = []
        for c in range(mdp.row_groups[s], mdp.row_groups[s + 1]):
            sigma = letters[s]
            q2 = int(ldba.next[q, sigma])
            marks = int(ldba.acc_bits()[q, sigma])
            v2 = (v & ~marks) or full if track_v else full
            dist = {(int(j), q2, v2): p for j, p in zip(t.indices[t.indptr[c]:t.indptr[c + 1]],
                                                     t.data[t.indptr[c]:t.indptr[c + 1]])}
            out.append((c, sigma, q2, marks, dist))
        for q2 in ldba.eps[q]:
            out.append((-1, letters[s], q2, 0, {(s, q2, v): 1.0}))
        choices[node] = out
        for *_, dist in out:
            for succ in dist:
                if succ not in seen:
                    seen.add(succ)
                    todo.append(succ)
    return choices


def check_against_reference(mdp, ldba, roots, track_v=None):
    p = product(mdp, ldba, states=roots, track_v=track_v)
    track = p.tracks_v
    ref = reference(mdp, ldba, roots, track)
    names = list(zip(p.state_s.tolist(), p.state_q.tolist(), p.state_v.tolist()))
    assert sorted(names) == names, "product states are ordered by (s, q, v)"
    assert set(names) == set(ref)
    t = p.transitions
    for i, node in enumerate(names):
        got = []
        for c in range(p.row_groups[i], p.row_groups[i + 1]):
            row = slice(t.indptr[c], t.indptr[c + 1])
            dist = {names[j]: pr for j, pr in zip(t.indices[row], t.data[row])}
            got.append((int(p.choice_mdp[c]), int(p.choice_letter[c]), int(p.choice_q_next[c]),
                        int(p.choice_acc[c]), dist))
        assert got == ref[node], node
    assert [names[r] for r in p.roots] == [(int(s), ldba.initial, p.full_v) for s in roots]
    assert np.array_equal(p.index(p.state_s, p.state_q, p.state_v), np.arange(p.n_states))
    return p


@settings(max_examples=30)
@given(st.sampled_from(FORMULAS), st.integers(1, 25), st.integers(0, 10**6), st.booleans())
def test_product_matches_definition(formula, n, seed, all_roots):
    mdp = random_mdp(n, aps=("a", "b", "c", "d"), label_prob=0.4, seed=seed)
    roots = np.arange(n) if all_roots else np.array([0])
    check_against_reference(mdp, hand_ldba(formula), roots)


def test_v_vector_clears_bits_and_resets():
    # Two states alternating a, b forever; GF a & GF b has m = 2 acceptance sets.
    swap = sp.csr_matrix(np.array([[0.0, 1.0], [1.0, 0.0]]))
    mdp = FiniteMDP(swap, [0, 1, 2], {"a": np.array([True, False]), "b": np.array([False, True])})
    p = check_against_reference(mdp, hand_ldba("GF a & GF b"), np.array([0]))
    # (0, full=3) reads a: bit 0 cleared → (1, v=2); reads b there: all clear → reset to 3.
    assert list(zip(p.state_s.tolist(), p.state_v.tolist())) == [(0, 3), (1, 2)]
    assert p.choice_v_next.tolist() == [2, 3] and p.choice_reset.tolist() == [False, True]
    assert p.choice_acc.tolist() == [1, 2]


def test_epsilon_choices_come_after_mdp_choices():
    mdp = random_mdp(3, choices=2, aps=("a",), seed=1)
    p = check_against_reference(mdp, hand_ldba("FG a"), np.array([0]))
    q0 = np.flatnonzero((p.state_q == 0))
    for i in q0:
        rows = np.arange(p.row_groups[i], p.row_groups[i + 1])
        assert p.choice_mdp[rows].tolist() == [*range(mdp.row_groups[p.state_s[i]],
                                                      mdp.row_groups[p.state_s[i] + 1]), -1]
        assert p.choice_q_next[rows[-1]] == 1


def test_track_v_can_be_forced_off():
    mdp = random_mdp(8, aps=("a", "b"), seed=2)
    p = check_against_reference(mdp, hand_ldba("GF a & GF b"), np.array([0]), track_v=False)
    assert (p.state_v == 3).all() and not p.tracks_v


def test_unknown_label_is_named():
    mdp = random_mdp(4, aps=("a",), seed=0)
    with pytest.raises(ModelError, match=r"label 'b'.*known labels: a"):
        product(mdp, hand_ldba("GF a & GF b"))


@settings(max_examples=15)
@given(st.sampled_from(FORMULAS), st.integers(1, 25), st.integers(0, 10**6))
def test_unpruned_product_contains_the_pruned_one(formula, n, seed):
    mdp = random_mdp(n, aps=("a", "b", "c", "d"), label_prob=0.4, seed=seed)
    ldba = hand_ldba(formula)
    pruned = product(mdp, ldba, states=np.arange(n))
    full = product(mdp, ldba, states=np.arange(n), prune=False)
    assert full.n_states == n * ldba.n_states * (full.full_v if full.tracks_v else 1)
    idx = full.index(pruned.state_s, pruned.state_q, pruned.state_v)
    assert (idx >= 0).all()
    # Same rows, with columns renamed.
    rows_full = np.concatenate([np.arange(full.row_groups[i], full.row_groups[i + 1]) for i in idx])
    sub = full.transitions[rows_full][:, idx]
    assert abs(sub - pruned.transitions).max() == 0
    assert np.array_equal(full.choice_acc[rows_full], pruned.choice_acc)
    assert np.array_equal(full.choice_mdp[rows_full], pruned.choice_mdp)
