"""The finite MDP: a sparse matrix with one row per choice, rows grouped by state.

This is the representation Storm uses (``SparseMdp``): choice ``c`` of state ``s`` is row
``c`` with ``row_groups[s] <= c < row_groups[s + 1]``; ``transitions[c, s']`` is the probability
of moving to ``s'``. Labels are named state sets; rewards are per choice (state-action).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ltlcert.errors import ModelError

__all__ = ["FiniteMDP", "ROW_SUM_TOLERANCE"]

#: Rows of the transition matrix must sum to one within this tolerance.
ROW_SUM_TOLERANCE = 1e-9


@dataclass(frozen=True, eq=False)
class FiniteMDP:
    """A finite MDP with state labels and state-action rewards; validated on construction.

    Parameters
    ----------
    transitions : scipy.sparse matrix, shape (n_choices, n_states)
        Row c is the successor distribution of choice c (stored as CSR, float64, no zeros).
    row_groups : ndarray, shape (n_states + 1,), int64
        Choices of state s are rows ``row_groups[s]:row_groups[s + 1]`` (at least one).
    labels : dict str → ndarray (n_states,) bool
        ``labels[p][s]`` ⇔ atomic proposition p holds in s.
    rewards : dict str → ndarray (n_choices,) float
        Named state-action reward vectors.
    initial : ndarray (k,) int
        Initial states (default: state 0).
    actions : ndarray (n_choices,) int, optional
        An action identifier per choice (for example the index of the action in its state).

    Raises
    ------
    ModelError
        On a shape mismatch, a row that is not a probability distribution, a state without a
        choice, or a label, reward or initial state out of range.
    """

    transitions: sp.csr_matrix
    row_groups: np.ndarray
    labels: Mapping[str, np.ndarray] = field(default_factory=dict)
    rewards: Mapping[str, np.ndarray] = field(default_factory=dict)
    initial: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    actions: np.ndarray | None = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not sp.issparse(self.transitions):
            raise ModelError("transitions must be a scipy.sparse matrix (n_choices, n_states)")
        t = self.transitions
        if not (sp.isspmatrix_csr(t) and t.dtype == np.float64 and t.has_canonical_format
                and (t.data != 0).all()):
            # Copy before normalising: the caller's matrix is never modified.
            t = sp.csr_matrix(t, dtype=np.float64, copy=True)
            t.sum_duplicates()
            t.eliminate_zeros()
            t.sort_indices()
        object.__setattr__(self, "transitions", t)
        object.__setattr__(self, "row_groups", _int_array(self.row_groups, "row_groups"))
        object.__setattr__(self, "initial", _int_array(self.initial, "initial"))
        if self.actions is not None:
            object.__setattr__(self, "actions", _int_array(self.actions, "actions"))
        object.__setattr__(self, "labels", {str(k): np.asarray(v) for k, v in self.labels.items()})
        object.__setattr__(self, "rewards",
                           {str(k): np.asarray(v, dtype=np.float64) for k, v in self.rewards.items()})
        self.validate()

    # ------------------------------------------------------------------ structure
    @property
    def n_states(self) -> int:
        return int(self.row_groups.shape[0] - 1)

    @property
    def n_choices(self) -> int:
        return int(self.transitions.shape[0])

    @property
    def n_transitions(self) -> int:
        return int(self.transitions.nnz)

    @property
    def choice_state(self) -> np.ndarray:
        """(n_choices,) int64: the state each choice belongs to."""
        if "choice_state" not in self._cache:
            counts = np.diff(self.row_groups)
            self._cache["choice_state"] = np.repeat(np.arange(self.n_states), counts)
        return self._cache["choice_state"]

    @property
    def choice_counts(self) -> np.ndarray:
        """(n_states,) int64: number of choices per state."""
        return np.diff(self.row_groups)

    def entry_rows(self) -> np.ndarray:
        """(n_transitions,) int64: the choice (row) of each stored transition entry."""
        if "entry_rows" not in self._cache:
            self._cache["entry_rows"] = _segment_ids(self.transitions.indptr,
                                                     self.n_transitions)
        return self._cache["entry_rows"]

    def entry_states(self) -> np.ndarray:
        """(n_transitions,) int64: the state of each stored transition entry's choice."""
        if "entry_states" not in self._cache:
            # A cumulative count of state starts: np.repeat with counts is ~10× slower.
            self._cache["entry_states"] = _segment_ids(self.transitions.indptr[self.row_groups],
                                                       self.n_transitions)
        return self._cache["entry_states"]

    def state_graph(self, choices: np.ndarray | None = None) -> sp.csr_matrix:
        """The state graph (n_states, n_states) of the given choices (bool mask, default all).

        Entry (s, s') is nonzero iff some allowed choice of s reaches s'.
        """
        t = self.transitions
        if choices is None:
            indptr = t.indptr[self.row_groups]
            indices = t.indices
        else:
            # Entries are sorted by choice and choices by state, so filtering keeps CSR order.
            lengths = np.where(choices, np.diff(t.indptr), 0)
            per_state = np.add.reduceat(lengths, self.row_groups[:-1]) if lengths.size else lengths
            indptr = np.concatenate([[0], np.cumsum(per_state)])
            indices = t.indices[np.repeat(choices, np.diff(t.indptr))]
        data = np.ones(indices.shape[0], dtype=np.int8)
        return sp.csr_matrix((data, indices, indptr), shape=(self.n_states,) * 2)

    # ------------------------------------------------------------------ helpers
    def label_letters(self, aps: Sequence[str]) -> np.ndarray:
        """(n_states,) int64: the letter L(s) over ``aps`` (bit i ⇔ aps[i] holds in s).

        Raises ModelError naming an atomic proposition the MDP has no label for.
        """
        letters = np.zeros(self.n_states, dtype=np.int64)
        for i, p in enumerate(aps):
            if p not in self.labels:
                known = ", ".join(sorted(self.labels)) or "none"
                raise ModelError(f"the formula uses label {p!r}, which the MDP does not have; "
                                 f"known labels: {known}")
            letters |= self.labels[p].astype(np.int64) << i
        return letters

    def reward_vector(self, reward: str | np.ndarray) -> np.ndarray:
        """(n_choices,) float64: a named reward model or an explicit vector, checked."""
        if isinstance(reward, str):
            if reward not in self.rewards:
                known = ", ".join(sorted(self.rewards)) or "none"
                raise ModelError(f"unknown reward model {reward!r}; known reward models: {known}")
            return self.rewards[reward]
        r = np.asarray(reward, dtype=np.float64)
        if r.shape != (self.n_choices,):
            raise ModelError(f"reward vector has shape {r.shape}, expected ({self.n_choices},)"
                             " (one value per choice)")
        if not np.isfinite(r).all():
            raise ModelError("reward vector contains NaN or infinite values")
        return r

    def restrict(self, choices: np.ndarray) -> FiniteMDP:
        """The MDP keeping only the choices in the bool mask (n_choices,); every state keeps one.

        Rewards and actions are restricted alike; labels and initial states are unchanged.
        """
        choices = np.asarray(choices, dtype=bool)
        counts = np.bincount(self.choice_state[choices], minlength=self.n_states)
        if (counts == 0).any():
            raise ModelError(f"restriction leaves state {int(np.argmin(counts))} without a choice")
        groups = np.concatenate([[0], np.cumsum(counts)])
        return FiniteMDP(self.transitions[choices], groups, self.labels,
                         {k: v[choices] for k, v in self.rewards.items()}, self.initial,
                         None if self.actions is None else self.actions[choices])

    # ------------------------------------------------------------------ validation
    def validate(self) -> None:
        """Check shapes, distributions and ranges; raise :class:`ModelError` naming the problem."""
        t, g = self.transitions, self.row_groups
        n_c, n_s = t.shape
        if g.ndim != 1 or g.shape[0] < 2:
            raise ModelError("row_groups must be a 1-d array of length n_states + 1 ≥ 2")
        if g[0] != 0 or g[-1] != n_c:
            raise ModelError(f"row_groups must start at 0 and end at n_choices = {n_c}, "
                             f"got {int(g[0])} … {int(g[-1])}")
        if g.shape[0] - 1 != n_s:
            raise ModelError(f"row_groups describes {g.shape[0] - 1} states but the transition "
                             f"matrix has {n_s} columns")
        empty = np.flatnonzero(np.diff(g) <= 0)
        if empty.size:
            raise ModelError(f"state {int(empty[0])} has no choice ({empty.size} such states); "
                             "add a self-loop to make it absorbing")
        if t.nnz and (not np.isfinite(t.data).all() or t.data.min() < 0):
            raise ModelError("transition probabilities must be finite and nonnegative")
        sums = np.asarray(t.sum(axis=1)).ravel()
        bad = np.flatnonzero(np.abs(sums - 1.0) > ROW_SUM_TOLERANCE)
        if bad.size:
            c = int(bad[0])
            s = int(np.searchsorted(g, c, side="right") - 1)
            raise ModelError(f"choice {c} (state {s}) is not a probability distribution: its row "
                             f"sums to {float(sums[c])!r} ({bad.size} such rows)")
        for name, lab in self.labels.items():
            if lab.shape != (n_s,) or lab.dtype != bool:
                raise ModelError(f"label {name!r} must be a bool array of shape ({n_s},), "
                                 f"got {lab.dtype} {lab.shape}")
        for name, rew in self.rewards.items():
            if rew.shape != (n_c,):
                raise ModelError(f"reward model {name!r} has shape {rew.shape}, expected ({n_c},)")
            if not np.isfinite(rew).all():
                raise ModelError(f"reward model {name!r} contains NaN or infinite values")
        if self.initial.ndim != 1 or self.initial.size == 0:
            raise ModelError("initial must be a non-empty 1-d array of states")
        if self.initial.min() < 0 or self.initial.max() >= n_s:
            raise ModelError(f"initial state out of range 0..{n_s - 1}: {self.initial.tolist()}")
        if self.actions is not None and self.actions.shape != (n_c,):
            raise ModelError(f"actions has shape {self.actions.shape}, expected ({n_c},)")


def _segment_ids(ptr: np.ndarray, size: int) -> np.ndarray:
    """(size,) int64: i on positions ptr[i]..ptr[i+1]-1 (what ``np.repeat(arange, diff(ptr))``
    gives, ~10× faster: a cumulative count of segment starts). Empty segments allowed."""
    return np.cumsum(np.bincount(ptr[1:-1], minlength=size + 1)[:size])


def _int_array(values, name: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        if not np.issubdtype(arr.dtype, np.floating) or not np.all(arr == np.round(arr)):
            raise ModelError(f"{name} must contain integers")
    return np.ascontiguousarray(arr, dtype=np.int64).ravel()
