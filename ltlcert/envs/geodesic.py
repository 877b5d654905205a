"""Geodesic distances d(x, E(q, V)) that go around the automaton's traps (``reward.distance =
"geodesic"``).

R_p's guidance ``r_n d(x, E)`` and the potential reward's Φ use the Euclidean distance to E.
Where a trap lies between the car and E (the patrol's obstacle c between a and b), the
Euclidean distance falls toward the trap and the dense reward pulls the car into it
(proofs/findings.md F8). The geodesic distance is the length of the shortest path to E that
does not pass through a position whose label takes q into a trap; it equals the Euclidean one
wherever the straight segment to E is clear.

Construction, once per task, for every (q, V) with a non-empty E and a trap reachable by one
letter from q (elsewhere the Euclidean distance is used unchanged, so configs without traps
compute exactly what they did):

* nodes on a grid over the workspace bounds, spacing ``spacing``; a node is *blocked* if its
  letter takes q to a trap;
* every free node whose straight segment to its nearest point of E is clear (sampled every
  spacing/2 on the segment) gets the exact Euclidean distance;
* Dijkstra from those seeds (scipy.sparse.csgraph) over the free nodes with 16 neighbours
  (king and knight moves; a move is allowed only if the nodes it passes are free), so an
  occluded node's distance is the length of a polyline around the trap: at most
  1/cos(π/16)·… ≈ 2.7% longer than the true geodesic, never shorter than the Euclidean one;
* blocked nodes next to the free space get their neighbour's distance plus the move (so the
  field rises into a trap instead of falling), deeper ones the largest value of the field;
  free nodes from which E cannot be reached without a trap keep the Euclidean distance.

Queries interpolate the node values bilinearly (vectorised over positions).
"""

from __future__ import annotations

import numpy as np

__all__ = ["GeodesicDistance", "DEFAULT_SPACING"]

DEFAULT_SPACING = 0.1
#: Moves of the 16-neighbour stencil (half of them; the graph adds the reverses) and, for
#: each, the nodes the straight move passes next to, which must be free.
_MOVES = [((1, 0), ()), ((0, 1), ()), ((1, 1), ((1, 0), (0, 1))),
          ((1, -1), ((1, 0), (0, -1))), ((2, 1), ((1, 0), (1, 1))),
          ((1, 2), ((0, 1), (1, 1))), ((2, -1), ((1, 0), (1, -1))),
          ((1, -2), ((0, -1), (1, -1)))]


class GeodesicDistance:
    """d(x, E(q, V)) around the traps of a task's automaton (module docstring).

    Parameters
    ----------
    task : Task (its workspace, LDBA and annotation).
    spacing : grid spacing of the nodes (default 0.1, in workspace units).
    """

    def __init__(self, task, spacing: float = DEFAULT_SPACING) -> None:
        from ltlcert.errors import ConfigError

        if not spacing > 0:
            raise ConfigError(f"geodesic distance: spacing must be > 0, got {spacing}")
        self.task, self.spacing = task, float(spacing)
        ws, ldba, ann = task.workspace, task.ldba, task.annotated
        b = ws.bounds
        self.nx = int(round((b.xmax - b.xmin) / spacing)) + 1
        self.ny = int(round((b.ymax - b.ymin) / spacing)) + 1
        self._x0, self._y0 = b.xmin, b.ymin
        self._hx = (b.xmax - b.xmin) / (self.nx - 1)
        self._hy = (b.ymax - b.ymin) / (self.ny - 1)
        gx, gy = np.meshgrid(np.linspace(b.xmin, b.xmax, self.nx),
                             np.linspace(b.ymin, b.ymax, self.ny), indexing="ij")
        self.nodes = np.stack([gx.ravel(), gy.ravel()], axis=1)
        self._next = np.asarray(ldba.next, dtype=np.int64)
        self._trap = np.asarray(ann.trap, dtype=bool)
        letters = ws.letters(self.nodes, ldba.aps)
        n_v, n_q = 1 << ldba.n_acc, ldba.n_states
        self.field_index = np.full((n_v, n_q), -1, dtype=np.int64)   # −1: Euclidean
        fields = []
        for q in range(n_q):
            blocked = self._trap[self._next[q, letters]]
            if self._trap[q] or not blocked.any():
                continue
            for v in range(1, n_v):
                boxes = self._e_boxes(q, v)
                if boxes:
                    self.field_index[v, q] = len(fields)
                    fields.append(self._field(q, boxes, blocked))
        self.fields = np.array(fields).reshape(len(fields), self.nx, self.ny)

    # -- construction ------------------------------------------------------------------
    def _e_boxes(self, q: int, v: int) -> list[tuple[np.ndarray, np.ndarray]]:
        ws, aps = self.task.workspace, self.task.ldba.aps
        out = []
        for cube in self.task.annotated.e_cubes(q, v):
            box = ws.cube_box(cube, aps)
            if box is not None:
                out.append((np.array([box[0], box[2]]), np.array([box[1], box[3]])))
        return out

    def _blocked_at(self, q: int, xy: np.ndarray) -> np.ndarray:
        letters = self.task.workspace.letters(xy, self.task.ldba.aps)
        return self._trap[self._next[q, letters]]

    def _field(self, q: int, boxes, blocked: np.ndarray) -> np.ndarray:
        """Node distances (nx·ny,) to the union of ``boxes`` around q's blocked nodes."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        near, euclid = _nearest_points(self.nodes, boxes)
        free = ~blocked
        seeds = free.copy()
        seeds[free] = self._clear(q, self.nodes[free], near[free])
        n = len(self.nodes)
        rows, cols, weights = [], [], []
        idx = np.arange(n).reshape(self.nx, self.ny)
        for (dx, dy), passed in _MOVES:
            for sign in (1, -1):
                sx, sy = sign * dx, sign * dy
                a, c = _move(idx, sx, sy)                  # node a → node c = a + (sx, sy)
                ok = free[a].copy()                        # moves leave free nodes only
                for px, py in passed:
                    ok &= free[_move(idx, sx, sy, sign * px, sign * py)[1]]
                if passed:                                 # into a trap: axis moves only
                    ok &= free[c]
                rows.append(a[ok])
                cols.append(c[ok])
                weights.append(np.full(ok.sum(), np.hypot(sx * self._hx, sy * self._hy)))
        src = np.flatnonzero(seeds)
        rows.append(np.full(len(src), n))                 # virtual source → seeds
        cols.append(src)
        weights.append(euclid[src] + 1e-300)              # csgraph drops explicit zeros
        g = coo_matrix((np.concatenate(weights), (np.concatenate(rows),
                                                  np.concatenate(cols))), shape=(n + 1, n + 1))
        d = dijkstra(g.tocsr(), directed=True, indices=n)[:n]
        d = np.where(seeds, euclid, d)                    # exact where E is in sight
        unreachable = free & ~np.isfinite(d)
        d[unreachable] = euclid[unreachable]
        finite = np.isfinite(d)
        d[~finite] = d[finite].max() if finite.any() else 0.0
        return d

    def _clear(self, q: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(n,) bool: the segments a[i] → b[i] pass no blocked position (sampled every
        spacing/2; the end on E itself is not tested: E may touch a trap)."""
        step = 0.5 * min(self._hx, self._hy)
        length = np.linalg.norm(b - a, axis=1)
        k = int(np.ceil(length.max(initial=0.0) / step)) + 1
        out = np.ones(len(a), dtype=bool)
        t = np.linspace(0.0, 1.0, k + 1)[:-1]             # [0, 1): not the point on E
        for lo in range(0, len(a), 4096):                  # bounded memory
            sl = slice(lo, lo + 4096)
            pts = a[sl, None, :] + t[None, :, None] * (b[sl] - a[sl])[:, None, :]
            hit = self._blocked_at(q, pts.reshape(-1, 2)).reshape(len(pts), -1)
            out[sl] = ~hit.any(axis=1)
        return out

    # -- queries -----------------------------------------------------------------------
    def distance(self, xy: np.ndarray, q: np.ndarray, v: np.ndarray,
                 euclidean: np.ndarray) -> np.ndarray:
        """d(x, E(q, V)) for each row of ``xy`` (N, 2): the interpolated field where (q, V)
        has one, ``euclidean`` (N,) — the Euclidean distance the caller computed — elsewhere."""
        f = self.field_index[v, q]
        has = f >= 0
        if not has.any():
            return euclidean
        out = np.array(euclidean, dtype=np.float64, copy=True)
        out[has] = self._interpolate(np.asarray(xy, np.float64)[has], f[has])
        return out

    def table(self, xy: np.ndarray, euclidean: np.ndarray) -> np.ndarray:
        """d(x, E(q, V)) of every (V, q) at the positions ``xy`` (n, 2): ``euclidean``
        (2**m, n_q, n), the Euclidean table, with the rows that have a field replaced."""
        out = np.array(euclidean, dtype=np.float64, copy=True)
        for v, q in zip(*np.nonzero(self.field_index >= 0)):
            out[v, q] = self._interpolate(np.asarray(xy, np.float64),
                                          np.full(len(xy), self.field_index[v, q]))
        return out

    def _interpolate(self, xy: np.ndarray, f: np.ndarray) -> np.ndarray:
        u = np.clip((xy[:, 0] - self._x0) / self._hx, 0.0, self.nx - 1.0)
        w = np.clip((xy[:, 1] - self._y0) / self._hy, 0.0, self.ny - 1.0)
        i = np.minimum(np.floor(u).astype(np.int64), self.nx - 2)
        j = np.minimum(np.floor(w).astype(np.int64), self.ny - 2)
        fu, fw = u - i, w - j
        F = self.fields
        return ((1 - fu) * (1 - fw) * F[f, i, j] + fu * (1 - fw) * F[f, i + 1, j]
                + (1 - fu) * fw * F[f, i, j + 1] + fu * fw * F[f, i + 1, j + 1])


def _nearest_points(xy: np.ndarray, boxes) -> tuple[np.ndarray, np.ndarray]:
    """For each point, the nearest point of the union of boxes and its distance."""
    best = np.full(len(xy), np.inf)
    near = np.array(xy, dtype=np.float64, copy=True)
    for lo, hi in boxes:
        p = np.clip(xy, lo, hi)
        d = np.linalg.norm(xy - p, axis=1)
        better = d < best
        best[better], near[better] = d[better], p[better]
    return near, best


def _move(idx: np.ndarray, sx: int, sy: int, px: int | None = None,
          py: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The nodes a whose grid move by (sx, sy) stays on the grid, and the nodes a + (px, py)
    (default: a + (sx, sy), the move's end; else a node the move passes)."""
    nx, ny = idx.shape
    ax = slice(max(0, -sx), nx - max(0, sx))
    ay = slice(max(0, -sy), ny - max(0, sy))
    px, py = (sx, sy) if px is None else (px, py)
    return (idx[ax, ay].ravel(),
            idx[ax.start + px: ax.stop + px, ay.start + py: ay.stop + py].ravel())
