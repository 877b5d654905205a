"""End components and Prob0/Prob1 sets, against Storm's graph algorithms and numbers."""

import numpy as np
import stormpy
import stormpy.analysis
from hypothesis import given, settings, strategies as st

from ltlcert.mdp import (FiniteMDP, accepting_end_components, maximal_end_components,
                         prob0_max, prob0_min, prob1_max, prob1_min, random_mdp)
from ltlcert.mdp.storm import storm_check, to_stormpy

random_models = st.builds(
    lambda n, seed, absorbing: random_mdp(n, choices=(1, 3), successors=2, aps=("t", "f"),
                                          label_prob=[0.15, 0.3], absorbing=absorbing, seed=seed),
    st.integers(1, 60), st.integers(0, 10**6), st.sampled_from([0.0, 0.2, 0.5]))


def as_sets(ec, mdp):
    comps = {}
    for s in np.flatnonzero(ec.state_component >= 0):
        comps.setdefault(int(ec.state_component[s]), set()).add(int(s))
    choices = {frozenset(c) for c in comps.values()}
    return choices, set(np.flatnonzero(ec.choices).tolist())


@settings(max_examples=40)
@given(random_models)
def test_mecs_match_storm(mdp):
    ours, our_choices = as_sets(maximal_end_components(mdp), mdp)
    storm_states, storm_choices = set(), set()
    for mec in stormpy.analysis.get_maximal_end_components(to_stormpy(mdp)):
        pairs = [(s, list(c)) for s, c in mec]
        storm_states.add(frozenset(s for s, _ in pairs))
        storm_choices |= {c for _, cs in pairs for c in cs}
    assert ours == storm_states
    assert our_choices == storm_choices


@settings(max_examples=40)
@given(random_models)
def test_prob01_sets_match_storm_values(mdp):
    target = mdp.labels["t"]
    sm = to_stormpy(mdp)
    hi = storm_check(sm, 'Pmax=? [ F "t" ]', precision=1e-12)
    lo = storm_check(sm, 'Pmin=? [ F "t" ]', precision=1e-12)
    assert np.array_equal(prob0_max(mdp, target), hi == 0)
    assert np.array_equal(prob1_max(mdp, target), hi >= 1 - 1e-9)
    assert np.array_equal(prob0_min(mdp, target), lo == 0)
    assert np.array_equal(prob1_min(mdp, target), lo >= 1 - 1e-9)


@settings(max_examples=30)
@given(random_models)
def test_prob1_max_policy_reaches_target_surely(mdp):
    target = mdp.labels["t"]
    ones, policy = prob1_max(mdp, target, return_policy=True)
    chain = mdp.restrict(np.isin(np.arange(mdp.n_choices), policy))
    values = storm_check(chain, 'Pmax=? [ F "t" ]', precision=1e-12)
    assert (values[ones] >= 1 - 1e-9).all()


def test_generalized_buchi_needs_every_set_in_one_mec():
    # States 0 and 1 are separate absorbing MECs, each with one of the two marks; state 2 loops
    # through both choices (its MEC has marks 1 and 2 on different choices).
    import scipy.sparse as sp
    t = sp.csr_matrix(np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0, 0, 1.0]]))
    mdp = FiniteMDP(t, [0, 1, 2, 4])
    acc, mecs = accepting_end_components(mdp, np.array([1, 2, 1, 2]), 2)
    assert mecs.count == 3
    assert acc.tolist() == [False, False, True]
    acc1, _ = accepting_end_components(mdp, np.array([1, 2, 1, 2]), 1)
    assert acc1.tolist() == [True, False, True]


@settings(max_examples=30)
@given(random_models, st.booleans(), st.sampled_from([0, 1, 12]))
def test_backward_reachability_sweeps_and_bfs_agree(mdp, restrict, max_sweeps):
    import ltlcert.mdp.qualitative as q

    target = mdp.labels["t"]
    choices = (np.arange(mdp.n_choices) % 2 == 0) if restrict else None
    saved = q.MAX_SWEEPS
    try:
        q.MAX_SWEEPS = 0
        ref, _ = q.backward_reachable(mdp, target, choices)
        q.MAX_SWEEPS = max_sweeps
        got, toward = q.backward_reachable(mdp, target, choices)
    finally:
        q.MAX_SWEEPS = saved
    assert np.array_equal(got, ref)
    allowed = np.ones(mdp.n_choices, bool) if choices is None else choices
    graph = mdp.state_graph(allowed).toarray() > 0
    for s in np.flatnonzero(got & ~target):      # pointers lead to the target
        path, x = 0, s
        while not target[x]:
            assert graph[x, toward[x]]
            x, path = toward[x], path + 1
            assert path <= mdp.n_states


@settings(max_examples=50)
@given(st.lists(st.integers(0, 4), min_size=1, max_size=30))
def test_segment_ids_and_ranges_match_numpy(lengths):
    from ltlcert.mdp.model import _segment_ids
    from ltlcert.mdp.qualitative import _ranges

    ptr = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    want = np.repeat(np.arange(len(lengths)), lengths)
    assert np.array_equal(_segment_ids(ptr, int(ptr[-1])), want)
    lo = np.cumsum([0] + lengths[:-1]) * 3 + 1          # ranges at arbitrary offsets
    keep = np.array(lengths) > 0
    got = _ranges(lo[keep], np.array(lengths)[keep], int(sum(lengths))) if keep.any() else []
    assert list(got) == [x for a, b in zip(lo, lengths) for x in range(a, a + b)]


@settings(max_examples=30)
@given(random_models)
def test_prob1_reuses_prob0s_search_only_when_it_is_the_same(mdp):
    # max_first_hit hands Prob0's search to Prob1; the answer and policy must not change.
    from ltlcert.mdp.qualitative import _search

    target = mdp.labels["t"]
    inner = ~target
    search = _search(mdp, target, inner[mdp.choice_state])
    within = inner & search[0]
    plain = prob1_max(mdp, target, within=within, return_policy=True)
    hinted = prob1_max(mdp, target, within=within, return_policy=True, search=search)
    assert np.array_equal(plain[0], hinted[0]) and np.array_equal(plain[1], hinted[1])
