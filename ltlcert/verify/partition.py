"""The boxes of the abstraction: leaves of a refined grid over the car's state space.

X = [xmin, xmax] × [ymin, ymax] × [−π, π] starts as an nx × ny × nt grid of *base cells*;
refinement halves a leaf along its widest dimension (measured in base-cell units, so that a
cell is split where it is coarsest relative to the grid). Leaves are closed boxes, so a state
on a shared face belongs to every leaf it touches; :meth:`Partition.meets` returns, for a box,
every leaf whose closed box meets it — the successors of a transition — with θ compared
modulo 2π (successor boxes carry an unwrapped θ interval, see
:mod:`ltlcert.verify.successors`). Everything is vectorised over boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ltlcert.errors import ConfigError

__all__ = ["Partition"]

_TWO_PI = 2.0 * np.pi
_SLACK = 1e-9      # base-cell ranges are a superset; the exact test is on the leaves


@dataclass
class Partition:
    """Leaves ``lo``/``hi`` (L, 3) with the base cell ``base`` (L,) each lies in.

    Build with :meth:`grid`; refine with :meth:`split`.
    """

    bounds: tuple[float, float, float, float]
    shape: tuple[int, int, int]
    lo: np.ndarray
    hi: np.ndarray
    base: np.ndarray

    @classmethod
    def grid(cls, bounds, shape: tuple[int, int, int]) -> "Partition":
        """The nx × ny × nt grid over ``bounds`` × [−π, π]."""
        nx, ny, nt = (int(n) for n in shape)
        if min(nx, ny, nt) < 1:
            raise ConfigError(f"grid must be ≥ 1 cell in every dimension, got {shape}")
        xmin, xmax, ymin, ymax = (float(b) for b in bounds)
        ix, iy, it = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nt), indexing="ij")
        idx = np.stack([ix.ravel(), iy.ravel(), it.ravel()], axis=1)
        origin = np.array([xmin, ymin, -np.pi])
        size = np.array([(xmax - xmin) / nx, (ymax - ymin) / ny, _TWO_PI / nt])
        lo, hi = origin + idx * size, origin + (idx + 1) * size
        hi[idx[:, 0] == nx - 1, 0], hi[idx[:, 1] == ny - 1, 1] = xmax, ymax
        hi[idx[:, 2] == nt - 1, 2] = np.pi
        base = (idx[:, 0] * ny + idx[:, 1]) * nt + idx[:, 2]
        return cls((xmin, xmax, ymin, ymax), (nx, ny, nt), lo, hi, base)

    @property
    def n_leaves(self) -> int:
        return len(self.lo)

    @property
    def cell_size(self) -> np.ndarray:
        """(3,) the base cell's widths."""
        xmin, xmax, ymin, ymax = self.bounds
        nx, ny, nt = self.shape
        return np.array([(xmax - xmin) / nx, (ymax - ymin) / ny, _TWO_PI / nt])

    def split(self, leaves: np.ndarray) -> tuple["Partition", np.ndarray]:
        """Halve the given leaves along their widest dimension (in base-cell units).

        Returns the new partition and, for each of its leaves, the index of the old leaf it
        is (kept leaves) or −1 (new children), so results of kept leaves can be reused.
        """
        leaves = np.unique(np.asarray(leaves, dtype=np.int64))
        keep = np.ones(self.n_leaves, dtype=bool)
        keep[leaves] = False
        lo, hi = self.lo[leaves], self.hi[leaves]
        dim = np.argmax((hi - lo) / self.cell_size, axis=1)
        rows = np.arange(len(leaves))
        mid = 0.5 * (lo[rows, dim] + hi[rows, dim])
        hi1, lo2 = hi.copy(), lo.copy()
        hi1[rows, dim], lo2[rows, dim] = mid, mid
        kept = np.flatnonzero(keep)
        part = Partition(self.bounds, self.shape,
                         np.concatenate([self.lo[kept], lo, lo2]),
                         np.concatenate([self.hi[kept], hi1, hi]),
                         np.concatenate([self.base[kept], self.base[leaves], self.base[leaves]]))
        origin = np.concatenate([kept, np.full(2 * len(leaves), -1)])
        return part, origin

    def _leaves_of_base(self) -> tuple[np.ndarray, np.ndarray]:
        """CSR: leaves of each base cell (ptr (B+1,), ids)."""
        order = np.argsort(self.base, kind="stable")
        counts = np.bincount(self.base, minlength=int(np.prod(self.shape)))
        return np.concatenate([[0], np.cumsum(counts)]), order

    def _base_ranges(self, lo: np.ndarray, hi: np.ndarray):
        """Per box: first index and count of base cells per dimension (θ unwrapped)."""
        xmin, _, ymin, _ = self.bounds
        size = self.cell_size
        origin = np.array([xmin, ymin, -np.pi])
        first = np.floor((lo - origin) / size - _SLACK).astype(np.int64)
        last = np.floor((hi - origin) / size + _SLACK).astype(np.int64)
        n = np.array(self.shape)
        first[:, :2] = np.clip(first[:, :2], 0, n[:2] - 1)
        last[:, :2] = np.clip(last[:, :2], 0, n[:2] - 1)
        count = np.maximum(last - first + 1, 1)
        full = count[:, 2] >= n[2]        # the whole circle: every θ cell, no duplicates
        first[full, 2], count[full, 2] = 0, n[2]
        return first, count, full

    def meets(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every (box, leaf) pair whose closed boxes meet, θ modulo 2π.

        Parameters
        ----------
        lo, hi : (N, 3) boxes (θ unwrapped, width < 2π or the whole circle).

        Returns
        -------
        box (P,), leaf (P,) int64 — sorted by box, without duplicates (a box spanning the
        whole θ circle meets every θ cell).
        """
        first, count, full = self._base_ranges(lo, hi)
        per = count.prod(axis=1)
        box = np.repeat(np.arange(len(lo)), per)
        local = np.arange(per.sum()) - np.repeat(np.cumsum(per) - per, per)
        c = count[box]
        it, rest = local % c[:, 2], local // c[:, 2]
        iy, ix = rest % c[:, 1], rest // c[:, 1]
        ny, nt = self.shape[1], self.shape[2]
        jt = first[box, 2] + it
        turn = np.floor_divide(jt, nt)                 # which copy of the circle
        base = ((first[box, 0] + ix) * ny + first[box, 1] + iy) * nt + jt - turn * nt
        ptr, ids = self._leaves_of_base()
        n_leaf = ptr[base + 1] - ptr[base]
        pair = np.repeat(np.arange(len(base)), n_leaf)
        k = np.arange(n_leaf.sum()) - np.repeat(np.cumsum(n_leaf) - n_leaf, n_leaf)
        leaf = ids[ptr[base[pair]] + k]
        b = box[pair]
        shift = turn[pair] * _TWO_PI
        ok = ((self.lo[leaf, :2] <= hi[b, :2]) & (self.hi[leaf, :2] >= lo[b, :2])).all(axis=1)
        ok &= full[b] | ((self.lo[leaf, 2] + shift <= hi[b, 2])
                         & (self.hi[leaf, 2] + shift >= lo[b, 2]))
        return b[ok], leaf[ok]

    def locate(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every (state, leaf) pair with the state in the closed leaf: ``meets`` of points."""
        s = np.asarray(states, dtype=np.float64)
        return self.meets(s, s)

    def volume(self) -> np.ndarray:
        """(L,) the volume of each leaf."""
        return (self.hi - self.lo).prod(axis=1)
