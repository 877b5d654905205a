"""The product M × A of a finite MDP with an LDBA, carrying the V vector (docs/design.md §6).

A product state is (s, q, v). The automaton reads the label of the *current* state, as in the
paper's product definition: choice a of s in (s, q, v) moves to (s', q', v') with probability
P(s, a, s'), where q' = δ(q, L(s)) and v' is V after the edge (q, L(s), q') — each F_i the edge
belongs to clears bit i, and an all-zero V is reset to all ones. So every successor of one
product choice shares q' and v', and the edge's acceptance marks belong to the product choice.
Each ε-edge q → q' of the LDBA adds the choice (s, q, v) → (s, q', v) with probability 1.

V is tracked only when m > 1 (with one acceptance set V is constantly 1 = "full").
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ltlcert.automata.ldba import LDBA
from ltlcert.mdp.model import FiniteMDP

__all__ = ["ProductMDP", "product", "reachable_states"]


@dataclass(frozen=True, eq=False, kw_only=True)
class ProductMDP(FiniteMDP):
    """A :class:`FiniteMDP` over product states (s, q, v) with maps back to M and A.

    Extra fields (n = product states, c = product choices):

    * ``state_s, state_q, state_v`` (n,) int64 — the MDP state, automaton state and V bitmask;
    * ``choice_mdp`` (c,) int64 — the MDP choice a product choice copies, or -1 for an ε-choice;
    * ``choice_letter`` (c,) int64 — the letter L(s) the automaton reads (also on ε-choices);
    * ``choice_q_next`` (c,) int64 — the automaton state after the choice;
    * ``choice_acc`` (c,) int64 — acceptance marks of the automaton edge (bit i ⇔ F_i; 0 on ε);
    * ``roots`` (r,) int64 — product index of (s, q_0, full) for each ``root_states[i]``;
    * ``mdp``, ``ldba`` — the factors; ``tracks_v`` — whether V is part of the state.
    """

    state_s: np.ndarray
    state_q: np.ndarray
    state_v: np.ndarray
    choice_mdp: np.ndarray
    choice_letter: np.ndarray
    choice_q_next: np.ndarray
    choice_acc: np.ndarray
    roots: np.ndarray
    root_states: np.ndarray
    mdp: FiniteMDP
    ldba: LDBA
    tracks_v: bool
    _keys: np.ndarray = field(repr=False)

    @property
    def n_acc(self) -> int:
        return self.ldba.n_acc

    @property
    def full_v(self) -> int:
        return (1 << self.ldba.n_acc) - 1

    @property
    def is_epsilon(self) -> np.ndarray:
        """(n_choices,) bool: ε-choices."""
        return self.choice_mdp < 0

    @property
    def choice_v_next(self) -> np.ndarray:
        """(n_choices,) int64: V after each choice (reset rule of docs/design.md §6)."""
        v = self.state_v[self.choice_state]
        return _next_v(v, self.choice_acc, self.full_v) if self.tracks_v else v

    @property
    def choice_reset(self) -> np.ndarray:
        """(n_choices,) bool: choices after which V is reset — with V tracked, the runs that
        take such choices infinitely often are exactly the accepting ones (one Büchi set)."""
        v = self.state_v[self.choice_state] if self.tracks_v else self.full_v
        return (self.choice_acc != 0) & ((v & ~self.choice_acc) == 0)

    def index(self, s, q, v=None) -> np.ndarray:
        """Product indices of (s, q, v) (arrays broadcast; v defaults to full); -1 if absent."""
        v = self.full_v if v is None or not self.tracks_v else v
        n_v = self.full_v if self.tracks_v else 1
        vi = (np.asarray(v) - 1) if self.tracks_v else 0
        key = (np.asarray(s, dtype=np.int64) * self.ldba.n_states + np.asarray(q)) * n_v + vi
        pos = np.searchsorted(self._keys, key)
        pos = np.minimum(pos, self._keys.shape[0] - 1)
        return np.where(self._keys[pos] == key, pos, -1)


def _next_v(v: np.ndarray, marks: np.ndarray, full: int) -> np.ndarray:
    """V after an edge with acceptance ``marks``: clear marked bits, reset all-zero to full."""
    w = v & ~marks
    return np.where(w == 0, full, w)


def _csr(data, indices, indptr, shape) -> sp.csr_matrix:
    """A CSR matrix with int32 index arrays when they fit (half the memory traffic)."""
    dtype = np.int32 if max(indptr[-1], shape[1]) < 2**31 - 1 else np.int64
    return sp.csr_matrix((data, indices.astype(dtype, copy=False), indptr.astype(dtype, copy=False)),
                         shape=shape)


def _ragged(lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For concatenated ranges of the given lengths: (owner index, offset) of each element."""
    lengths = np.asarray(lengths, dtype=np.int64)
    owner = np.repeat(np.arange(lengths.size), lengths)
    starts = np.cumsum(lengths) - lengths
    return owner, np.arange(owner.size) - starts[owner]


def reachable_states(graph: sp.csr_matrix, roots: np.ndarray) -> np.ndarray:
    """(n,) bool: states reachable in the directed ``graph`` (csr, n × n) from any root."""
    n = graph.shape[0]
    roots = np.unique(np.asarray(roots, dtype=np.int64))
    # A virtual super-root with an edge to every root: one BFS instead of one per root.
    indptr = np.concatenate([graph.indptr, [graph.indptr[-1] + roots.size]])
    indices = np.concatenate([graph.indices, roots]).astype(np.int32)
    g = sp.csr_matrix((np.ones(indices.size, dtype=np.int8), indices, indptr), shape=(n + 1, n + 1))
    order = csgraph.breadth_first_order(g, n, directed=True, return_predecessors=False)
    mask = np.zeros(n + 1, dtype=bool)
    mask[order] = True
    return mask[:n]


def _letter_rows(mdp, state_s, j_k, sigma, nxt, marks, j_next, new_id, n_qv, prune):
    """Rows of an ε-free product: product state (s, j) copies the MDP rows of s, and all of
    them move the automaton the same way (it reads L(s)), so whole entry ranges are copied."""
    t, g = mdp.transitions, mdp.row_groups
    kept_counts = mdp.choice_counts[state_s]
    row_owner, local = _ragged(kept_counts)
    choice_mdp = g[state_s][row_owner] + local
    jn = j_next[j_k, sigma]
    choice_q_next = nxt[j_k, sigma][row_owner]
    choice_acc = marks[j_k, sigma][row_owner]
    del row_owner, local
    e_start = t.indptr[g[state_s]]
    ent_owner, off = _ragged(t.indptr[g[state_s + 1]] - e_start)
    src = e_start[ent_owner] + off
    del off
    key = t.indices[src].astype(np.int64) * n_qv + jn[ent_owner]
    del ent_owner
    cols = new_id[key] if prune else key
    indptr = np.concatenate([[0], np.cumsum(np.diff(t.indptr)[choice_mdp])])
    trans = _csr(t.data[src], cols, indptr, (choice_mdp.size, state_s.size))
    return trans, choice_mdp, choice_q_next, choice_acc, kept_counts


def _all_rows(mdp, state_s, j_k, letters, nxt, marks, j_next, new_id, n_qv, n_v, eps, start_q,
              eps_count, q_of_j, v_of_j, track_v, n_keep):
    """Rows of a product with ε-choices: MDP choices of s, then the ε-edges of q."""
    kept_counts = mdp.choice_counts[state_s] + eps_count[j_k]
    row_owner, local = _ragged(kept_counts)
    s_r, j_r = state_s[row_owner], j_k[row_owner]
    c_r = mdp.choice_counts[s_r]
    is_letter = local < c_r
    sigma_r = letters[s_r]
    choice_mdp = np.where(is_letter, mdp.row_groups[s_r] + local, -1)
    e_r = np.where(is_letter, 0, start_q[q_of_j[j_r]] + local - c_r)
    v_r = (v_of_j[j_r] - 1) if track_v else 0
    eps_t = eps[e_r, 1] if eps.size else np.zeros_like(e_r)
    j_next_r = np.where(is_letter, j_next[j_r, sigma_r], eps_t * n_v + v_r)
    choice_q_next = np.where(is_letter, nxt[j_r, sigma_r], eps_t)
    choice_acc = np.where(is_letter, marks[j_r, sigma_r], 0)
    del row_owner, local, c_r, e_r, v_r, eps_t

    # Entries: copies of the MDP rows (column s' → (s', j')), or the one ε-entry.
    t = mdp.transitions
    a_safe = np.maximum(choice_mdp, 0)
    lens = np.where(is_letter, t.indptr[a_safe + 1] - t.indptr[a_safe], 1)
    ent_owner, off = _ragged(lens)
    letter_e = is_letter[ent_owner]
    src = np.where(letter_e, t.indptr[a_safe[ent_owner]] + off, 0)
    col_state = np.where(letter_e, t.indices[src], s_r[ent_owner])
    cols = new_id[col_state * n_qv + j_next_r[ent_owner]]
    data = np.where(letter_e, t.data[src], 1.0)
    del ent_owner, off, letter_e, src, col_state
    trans = _csr(data, cols, np.concatenate([[0], np.cumsum(lens)]), (lens.size, n_keep))
    return trans, choice_mdp, choice_q_next, choice_acc, kept_counts


def _reachable_product(mdp, letters, j_next, eps, start_q, eps_count, q_of_j, v_of_j, n_v,
                       track_v, roots_all) -> np.ndarray:
    """(n_s · n_qv,) bool: product states reachable from the roots (state-level BFS)."""
    n_qv = j_next.shape[0]
    g = mdp.state_graph()
    n_all = mdp.n_states * n_qv
    out_deg = np.diff(g.indptr)
    owner, off = _ragged((out_deg[:, None] + eps_count[None, :]).ravel())
    s_e, j_e = np.divmod(owner, n_qv)
    letter_edge = off < out_deg[s_e]
    pos = np.where(letter_edge, g.indptr[s_e] + off, 0)
    e_idx = np.where(letter_edge, 0, start_q[q_of_j[j_e]] + off - out_deg[s_e])
    v_part = (v_of_j[j_e] - 1) if track_v else 0
    target = np.where(letter_edge, g.indices[pos].astype(np.int64) * n_qv
                      + j_next[j_e, letters[s_e]],
                      s_e * n_qv + (eps[e_idx, 1] * n_v + v_part if eps.size else 0))
    del owner, off, s_e, j_e, letter_edge, pos, e_idx, v_part
    counts_all = (out_deg[:, None] + eps_count[None, :]).ravel()
    graph = sp.csr_matrix((np.ones(target.size, np.int8), target,
                           np.concatenate([[0], np.cumsum(counts_all)])), shape=(n_all, n_all))
    keep = reachable_states(graph, roots_all)
    del graph, target
    return keep


def product(mdp: FiniteMDP, ldba: LDBA, *, states=None, track_v: bool | None = None,
            prune: bool = True) -> ProductMDP:
    """The product M × A restricted to the states reachable from (s, q_0, full), s ∈ ``states``.

    Parameters
    ----------
    mdp : FiniteMDP
        Must label every atomic proposition of ``ldba`` (else ModelError naming the label).
    ldba : LDBA
    states : array of int, optional
        MDP states to start from (default ``mdp.initial``); ``ProductMDP.roots[i]`` (also its
        ``initial``) is the product state (states[i], q_0, full).
    track_v : bool, optional
        Carry V in the state; default: when m > 1.
    prune : bool
        Keep only reachable states (default). ``prune=False`` keeps every (s, q, v): values
        of the reachable states are the same, and the BFS is saved (``pmax`` from all states).

    Vectorised (no Python loop over states): the reachable product states are found by one
    ``scipy.sparse.csgraph`` BFS on the state-level graph of all (s, q, v), then the choices
    and entries of the reachable states are gathered from the MDP's CSR arrays. Product
    states are ordered by (s, q, v), product choices by state, MDP choices before ε-choices.
    """
    letters = mdp.label_letters(ldba.aps)
    n_s, n_q, m = mdp.n_states, ldba.n_states, ldba.n_acc
    full = (1 << m) - 1
    track_v = m > 1 if track_v is None else bool(track_v)
    vs = np.arange(1, full + 1, dtype=np.int64) if track_v else np.array([full], dtype=np.int64)
    n_v = vs.size
    n_qv = n_q * n_v
    q_of_j = np.repeat(np.arange(n_q, dtype=np.int64), n_v)
    v_of_j = np.tile(vs, n_q)

    # Automaton part of a letter step from pair j on letter σ: target pair and marks.
    nxt = ldba.next.astype(np.int64)[q_of_j]                       # (n_qv, 2**k)
    marks = ldba.acc_bits()[q_of_j]                                # (n_qv, 2**k)
    v_next = _next_v(v_of_j[:, None], marks, full) if track_v else np.full_like(nxt, full)
    j_next = nxt * n_v + (v_next - 1 if track_v else 0)

    eps = ldba.eps_edges()                                          # (n_eps, 2) rows [q, q']
    eps_count_q = np.bincount(eps[:, 0], minlength=n_q) if eps.size else np.zeros(n_q, np.int64)
    eps_count = eps_count_q[q_of_j]                                 # (n_qv,)

    start_q = np.concatenate([[0], np.cumsum(eps_count_q)])

    # 1. Reachable product states, on the state-level graph (s, j) → (s', j'(j, L(s))).
    root_states = mdp.initial if states is None else np.asarray(states, dtype=np.int64).ravel()
    j0 = ldba.initial * n_v + (n_v - 1)
    roots_all = root_states * n_qv + j0
    n_all = n_s * n_qv
    if prune:
        keep = _reachable_product(mdp, letters, j_next, eps, start_q, eps_count, q_of_j, v_of_j,
                                  n_v, track_v, roots_all)
    else:
        keep = np.ones(n_all, dtype=bool)
    keys = np.flatnonzero(keep)
    new_id = np.cumsum(keep) - 1

    # 2. The choices and entries of the kept states.
    state_s, j_k = np.divmod(keys, n_qv)
    if not eps.size:
        trans, choice_mdp, choice_q_next, choice_acc, kept_counts = _letter_rows(
            mdp, state_s, j_k, letters[state_s], nxt, marks, j_next, new_id, n_qv, prune)
    else:
        trans, choice_mdp, choice_q_next, choice_acc, kept_counts = _all_rows(
            mdp, state_s, j_k, letters, nxt, marks, j_next, new_id, n_qv, n_v, eps, start_q,
            eps_count, q_of_j, v_of_j, track_v, keys.size)
    lift = np.maximum(choice_mdp, 0)
    choice_state_s = np.repeat(state_s, kept_counts)
    return ProductMDP(
        transitions=trans,
        row_groups=np.concatenate([[0], np.cumsum(kept_counts)]),
        labels={p: lab[state_s] for p, lab in mdp.labels.items()},
        rewards={k: np.where(choice_mdp >= 0, r[lift], 0.0) for k, r in mdp.rewards.items()},
        initial=new_id[roots_all],
        actions=None,
        state_s=state_s, state_q=q_of_j[j_k], state_v=v_of_j[j_k],
        choice_mdp=choice_mdp, choice_letter=letters[choice_state_s],
        choice_q_next=choice_q_next, choice_acc=choice_acc,
        roots=new_id[roots_all], root_states=root_states,
        mdp=mdp, ldba=ldba, tracks_v=track_v, _keys=keys,
    )
