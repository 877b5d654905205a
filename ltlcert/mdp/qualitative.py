"""Qualitative analysis of finite MDPs: end components and the Prob0/Prob1 sets.

The graph algorithms of probabilistic model checking (Baier & Katoen, *Principles of Model
Checking*, §10.6): maximal end components by iterated SCC refinement, accepting end components
of a transition-based generalized Büchi condition, and the states with reachability probability
0 or 1 under the best (max) or worst (min) scheduler. SCCs and reachability use
``scipy.sparse.csgraph``; all per-state work is vectorised.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ltlcert.mdp.model import FiniteMDP

__all__ = [
    "EndComponents",
    "maximal_end_components",
    "accepting_end_components",
    "backward_reachable",
    "attractor_policy",
    "prob0_max",
    "prob1_max",
    "prob0_min",
    "prob1_min",
]


class EndComponents(NamedTuple):
    """A set of disjoint end components.

    ``state_component[s]`` is the component of s (-1 if none); ``choices[c]`` marks the choices
    that stay inside their state's component; ``count`` is the number of components.
    """

    state_component: np.ndarray
    choices: np.ndarray
    count: int


def _choices_leaving(mdp: FiniteMDP, inside: np.ndarray, comp: np.ndarray | None = None) -> np.ndarray:
    """(n_choices,) bool: choices with a successor outside ``inside`` or in another component."""
    dst = mdp.transitions.indices
    bad = ~inside[dst]
    if comp is not None:
        bad |= comp[dst] != comp[mdp.entry_states()]
    # Every choice has an entry (FiniteMDP validates it): no empty segment.
    return np.logical_or.reduceat(bad, mdp.transitions.indptr[:-1])


def maximal_end_components(mdp: FiniteMDP, choices: np.ndarray | None = None) -> EndComponents:
    """The MECs of ``mdp`` using only the allowed ``choices`` (bool (n_choices,), default all).

    Standard refinement: take the SCCs of the graph of allowed choices, drop every choice
    that can leave its SCC, drop states left without a choice, repeat until stable.
    """
    allowed = np.ones(mdp.n_choices, dtype=bool) if choices is None else np.array(choices, bool)
    cs = mdp.choice_state
    while True:
        alive = np.bincount(cs[allowed], minlength=mdp.n_states) > 0
        _, comp = csgraph.connected_components(mdp.state_graph(allowed), directed=True,
                                               connection="strong")
        refined = allowed & ~_choices_leaving(mdp, alive, comp)
        if np.array_equal(refined, allowed):
            break
        allowed = refined
    alive = np.bincount(cs[allowed], minlength=mdp.n_states) > 0
    ids, state_component = np.unique(np.where(alive, comp, -1), return_inverse=True)
    state_component = state_component.astype(np.int64) - (1 if ids.size and ids[0] == -1 else 0)
    count = int(ids.size - (1 if ids.size and ids[0] == -1 else 0))
    return EndComponents(np.where(alive, state_component, -1), allowed, count)


def accepting_end_components(mdp: FiniteMDP, marks: np.ndarray, n_sets: int,
                             mecs: EndComponents | None = None) -> tuple[np.ndarray, EndComponents]:
    """States of the MECs that contain, for every i < ``n_sets``, a choice marked F_i.

    ``marks`` (n_choices,) int is a bitmask per choice (bit i ⇔ F_i). A MEC in which every
    acceptance set has an internal choice is accepting: a scheduler that picks each of its
    choices infinitely often stays inside and visits every F_i, and every accepting run ends in
    such a MEC (transition-based generalized Büchi on MDPs). Returns ``(states (n,) bool, mecs)``.
    """
    mecs = maximal_end_components(mdp) if mecs is None else mecs
    comp_of_choice = mecs.state_component[mdp.choice_state]
    ok = np.ones(mecs.count, dtype=bool)
    for i in range(n_sets):
        inside = mecs.choices & ((marks >> i) & 1).astype(bool)
        ok &= np.bincount(comp_of_choice[inside], minlength=mecs.count) > 0
    comp = mecs.state_component
    return (comp >= 0) & ok[np.maximum(comp, 0)], mecs


def _reverse(mdp: FiniteMDP) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cached reverse adjacency: (indptr by target state, source state, choice) per entry."""
    if "reverse" not in mdp._cache:
        t, n = mdp.transitions, mdp.n_states
        id_type = np.int32 if t.nnz < 2**31 else np.int64
        ids = sp.csr_matrix((np.arange(t.nnz, dtype=id_type), t.indices,
                             t.indptr[mdp.row_groups]), shape=(n, n))
        rev = ids.tocsc()                                    # one counting sort by target
        choice = mdp.entry_rows()[rev.data]
        mdp._cache["reverse"] = (rev.indptr.astype(np.int64), rev.indices,
                                 choice.astype(np.int32 if mdp.n_choices < 2**31 else np.int64))
    return mdp._cache["reverse"]


#: Forward sweeps tried before transposing the graph for a BFS (shallow graphs finish first).
MAX_SWEEPS = 12


def _sweep_backward(mdp: FiniteMDP, target: np.ndarray, choices: np.ndarray | None):
    """Backward reachability by forward sweeps R ← R ∪ {s : an allowed choice may enter R},
    without the transposed graph: ``(reached, layer)``, or None if it needs more than
    MAX_SWEEPS sweeps.

    A sweep is one gather over the transition entries and two ``reduceat`` (entries →
    choices → states): every choice has an entry and every state a choice (FiniteMDP
    validates both), so no segment is empty. Once most states are reached, a sweep looks
    only at the entries of the states not yet reached.
    """
    t = mdp.transitions
    layer = np.where(target, 0, -1).astype(np.int32)
    reached = target.copy()
    starts, groups = t.indptr[:-1], mdp.row_groups[:-1]
    for k in range(1, MAX_SWEEPS + 1):
        todo = np.flatnonzero(~reached)
        if todo.size == 0:
            break
        if 4 * todo.size < mdp.n_states:
            new = todo[_any_choice_enters(mdp, todo, reached, choices)]
        else:
            hit = np.logical_or.reduceat(reached[t.indices], starts)      # per choice
            if choices is not None:
                hit &= choices
            new = np.flatnonzero(np.logical_or.reduceat(hit, groups) & ~reached)
        if new.size == 0:
            break
        layer[new] = k
        reached[new] = True
    else:
        return None
    return reached, layer


def _any_choice_enters(mdp: FiniteMDP, states: np.ndarray, reached: np.ndarray,
                       choices: np.ndarray | None) -> np.ndarray:
    """(len(states),) bool: whether an allowed choice of each state has a successor in
    ``reached``; reads only those states' entries."""
    t, g = mdp.transitions, mdp.row_groups
    n_ch = g[states + 1] - g[states]
    choice_ptr = np.concatenate([[0], np.cumsum(n_ch)])
    ch = _ranges(g[states], n_ch, int(choice_ptr[-1]))
    length = t.indptr[ch + 1] - t.indptr[ch]
    entry_ptr = np.concatenate([[0], np.cumsum(length)])
    hit = np.logical_or.reduceat(reached[t.indices[_ranges(t.indptr[ch], length,
                                                           int(entry_ptr[-1]))]],
                                 entry_ptr[:-1])                           # per choice
    if choices is not None:
        hit &= choices[ch]
    return np.logical_or.reduceat(hit, choice_ptr[:-1])


def _ranges(lo: np.ndarray, length: np.ndarray, total: int) -> np.ndarray:
    """The concatenation of arange(lo[i], lo[i] + length[i]) (lengths > 0)."""
    step = np.ones(total, dtype=np.int64)
    ends = np.cumsum(length)
    step[0] = lo[0]
    step[ends[:-1]] = lo[1:] - (lo[:-1] + length[:-1] - 1)
    return np.cumsum(step)


def _toward(mdp: FiniteMDP, target: np.ndarray, reached: np.ndarray, layer: np.ndarray,
            choices: np.ndarray | None) -> np.ndarray:
    """toward[s]: a successor one sweep layer closer to the target, through an allowed
    choice (-1 on targets and unreached states)."""
    t = mdp.transitions
    lay = layer[t.indices]
    good = (lay >= 0) & (lay == layer[mdp.entry_states()] - 1)
    if choices is not None:
        good &= choices[mdp.entry_rows()]
    first = np.where(good, np.arange(good.size), good.size)
    pick = np.minimum.reduceat(first, t.indptr[mdp.row_groups[:-1]])
    toward = np.where(pick < good.size, t.indices[np.minimum(pick, good.size - 1)], -1)
    toward = toward.astype(np.int64)
    toward[target | ~reached] = -1
    return toward


def _layer_policy(mdp: FiniteMDP, target: np.ndarray, reached: np.ndarray,
                  layer: np.ndarray, choices: np.ndarray | None) -> np.ndarray:
    """:func:`attractor_policy` toward the target from sweep layers, without ``toward``:
    per state the first allowed choice with a successor one layer closer (a choice's
    smallest successor layer is never below its state's minus one), elsewhere the first
    allowed choice (or the state's first)."""
    t = mdp.transitions
    lay = layer[t.indices]
    nearest = np.minimum.reduceat(np.where(lay >= 0, lay, np.iinfo(np.int32).max),
                                  t.indptr[:-1])
    progress = nearest == layer[mdp.choice_state] - 1
    if choices is not None:
        progress &= choices
    progress &= (reached & ~target)[mdp.choice_state]
    big = np.iinfo(np.int64).max
    policy = _first_choice(mdp, progress, big)
    fallback = _first_choice(mdp, np.ones(mdp.n_choices, bool) if choices is None else choices,
                             big)
    policy = np.where(policy != big, policy, fallback)
    return np.where(policy != big, policy, mdp.row_groups[:-1])


def _allowed(mdp: FiniteMDP, choices: np.ndarray | None, within: np.ndarray | None):
    if within is None:
        return choices
    inside = within[mdp.choice_state]                     # only edges leaving allowed states
    return inside if choices is None else choices & inside


def _search(mdp: FiniteMDP, target: np.ndarray, choices: np.ndarray | None):
    """(reached, layer, toward): sweeps give the layers (toward None until asked for), a
    BFS on the transposed graph the toward array (layer None)."""
    swept = _sweep_backward(mdp, target, choices)
    if swept is not None:
        return swept[0], swept[1], None
    n = mdp.n_states
    indptr, src, choice = _reverse(mdp)
    if choices is None:
        indices, ptr = src, indptr
    else:
        keep = choices[choice]
        indices = src[keep]
        ptr = np.concatenate([[0], np.cumsum(keep)])[indptr]
    roots = np.flatnonzero(target).astype(indices.dtype)
    # A virtual super-root n with an edge to every target: one BFS for all of them.
    big = sp.csr_matrix((np.ones(indices.size + roots.size), np.concatenate([indices, roots]),
                         np.concatenate([ptr, [ptr[-1] + roots.size]])), shape=(n + 1, n + 1))
    order, pred = csgraph.breadth_first_order(big, n, directed=True, return_predecessors=True)
    mask = np.zeros(n + 1, dtype=bool)
    mask[order] = True
    toward = pred[:n].astype(np.int64)
    toward[(toward == n) | (toward < 0)] = -1
    return mask[:n], None, toward


def backward_reachable(mdp: FiniteMDP, target: np.ndarray, choices: np.ndarray | None = None,
                       within: np.ndarray | None = None, *, want_toward: bool = True
                       ) -> tuple[np.ndarray, np.ndarray | None]:
    """States that reach ``target`` with positive probability using allowed ``choices`` and
    passing only through ``within`` (default all). Returns ``(mask (n,), toward (n,))``:
    ``toward[s]`` is a successor of s one BFS layer closer to the target (-1 on targets);
    None unless ``want_toward`` (on shallow graphs it costs more than the mask).
    """
    target = np.asarray(target, dtype=bool)
    choices = _allowed(mdp, choices, within)
    reached, layer, toward = _search(mdp, target, choices)
    if want_toward and toward is None:
        toward = _toward(mdp, target, reached, layer, choices)
    return reached, toward if want_toward else None


def attractor_policy(mdp: FiniteMDP, toward: np.ndarray, choices: np.ndarray | None = None,
                     goal_choices: np.ndarray | None = None) -> np.ndarray:
    """(n_states,) int: per state an allowed choice having ``toward[s]`` as a successor.

    States with a goal choice take it (the lowest-numbered, allowed or not); states with ``toward == -1`` and
    no goal choice take their first allowed choice (or row_groups[s] if none). Inside a set
    closed under the allowed choices this reaches the targets almost surely.
    """
    allowed = np.ones(mdp.n_choices, bool) if choices is None else choices
    cs, er = mdp.choice_state, mdp.entry_rows()
    big = np.iinfo(np.int64).max
    hit = allowed[er] & (mdp.transitions.indices == toward[mdp.entry_states()])
    policy = _first_choice(mdp, np.bincount(er[hit], minlength=mdp.n_choices) > 0, big)
    fallback = _first_choice(mdp, allowed, big)
    if goal_choices is not None:
        goal = _first_choice(mdp, goal_choices, big)      # a goal may leave the allowed set
        policy = np.where(goal != big, goal, policy)
    policy = np.where(policy != big, policy, fallback)
    return np.where(policy != big, policy, mdp.row_groups[:-1])


def _first_choice(mdp: FiniteMDP, mask: np.ndarray, big: int) -> np.ndarray:
    """(n_states,) int: the first choice of each state in ``mask`` (``big`` if none)."""
    idx = np.where(mask, np.arange(mdp.n_choices), big)
    return np.minimum.reduceat(idx, mdp.row_groups[:-1])


def prob0_max(mdp: FiniteMDP, target: np.ndarray) -> np.ndarray:
    """(n,) bool: states with Pmax(◇ target) = 0 (no path to the target)."""
    return ~backward_reachable(mdp, target)[0]


def prob1_max(mdp: FiniteMDP, target: np.ndarray, *, within: np.ndarray | None = None,
              return_policy: bool = False, search=None):
    """(n,) bool: states with Pmax(◇ target) = 1; optionally also a policy (n,) achieving it.

    Greatest fixpoint U of "reach the target inside U, using choices that stay in U"; the
    inner least fixpoint is one backward search over the choices that stay in U. With
    ``within`` the paths may only pass through those states (Pmax(within U target) = 1).
    ``search``: the ``(reached, layer, toward)`` of a backward search from ``target`` with
    every choice of the ``within`` states (Prob0's), reused as the first iteration when no
    choice of U leaves U (the searches then coincide: Prob0's never enters a state outside
    U, from which the target is unreachable).
    """
    target = np.asarray(target, dtype=bool)
    u = np.ones(mdp.n_states, dtype=bool) if within is None else within | target
    while True:
        safe = ~_choices_leaving(mdp, u)
        choices = _allowed(mdp, safe, u)
        if search is not None and safe[u[mdp.choice_state]].all():
            found = search
        else:
            found = _search(mdp, target, choices)
        search = None
        r = found[0] & u
        if np.array_equal(r, u):
            break
        u = r
    if not return_policy:
        return u
    reached, layer, toward = found
    if toward is None:
        return u, _layer_policy(mdp, target, reached, layer, safe)
    policy = attractor_policy(mdp, np.where(target, -1, toward), safe)
    return u, policy


def prob0_min(mdp: FiniteMDP, target: np.ndarray) -> np.ndarray:
    """(n,) bool: states with Pmin(◇ target) = 0 (some scheduler avoids the target forever).

    Complement of the least fixpoint R = target ∪ {s : every choice of s may enter R}.
    """
    r = np.array(target, dtype=bool)
    er, dst, cs = mdp.entry_rows(), mdp.transitions.indices, mdp.choice_state
    while True:
        hits = np.logical_or.reduceat(r[dst], mdp.transitions.indptr[:-1])
        all_hit = np.bincount(cs[~hits], minlength=mdp.n_states) == 0
        new = r | all_hit
        if np.array_equal(new, r):
            return ~r
        r = new


def prob1_min(mdp: FiniteMDP, target: np.ndarray) -> np.ndarray:
    """(n,) bool: states with Pmin(◇ target) = 1 (every scheduler reaches the target a.s.).

    A state has Pmin < 1 iff some scheduler reaches, outside the target, a state from which
    the target can be avoided forever (Baier & Katoen, Alg. 46).
    """
    avoid = prob0_min(mdp, target)
    reach_avoid, _ = backward_reachable(mdp, avoid, within=~target)
    return ~reach_avoid
