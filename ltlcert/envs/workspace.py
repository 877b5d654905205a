"""The workspace: bounds, named box regions, labelling L and distances (docs/design.md §2).

Conventions (documented choices):

* Regions are **closed** axis-aligned boxes: a point on a region's edge carries its label.
* The labelling of a position is the bitmask over the automaton's ``aps`` of the regions that
  contain it (bit i ⇔ ``aps[i]``). Regions whose name is not in ``aps`` are ignored; an ap
  with no region raises :class:`ConfigError` naming it.
* The **free** workspace is the part of the bounds outside every region (closed regions, so
  free points are strictly outside): it is where episodes start (docs/design.md §9) and
  where the fixed evaluation states lie.
* Distance to a cube (pos_mask, neg_mask) is the Euclidean distance in the plane to the
  intersection of the boxes of its positive literals, negative literals ignored (a lower bound
  on the distance to the set where the cube holds). A cube without positive literals gets
  distance 0 everywhere — 0 where it holds, and 0 elsewhere too under the lower-bound reading
  (ignoring its negative literals leaves the whole workspace). A cube whose positive boxes do
  not intersect holds nowhere and gets distance +inf.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np

from ltlcert.errors import ConfigError

__all__ = ["Box", "Workspace", "initial_states", "box_distance"]


@dataclass(frozen=True)
class Box:
    """The closed box [xmin, xmax] × [ymin, ymax]."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float

    def __post_init__(self) -> None:
        vals = (self.xmin, self.xmax, self.ymin, self.ymax)
        if not all(np.isfinite(v) for v in vals):
            raise ConfigError(f"box {vals} has a non-finite coordinate")
        if not (self.xmin < self.xmax and self.ymin < self.ymax):
            raise ConfigError(f"box {vals} is empty: need xmin < xmax and ymin < ymax")
        for name in ("xmin", "xmax", "ymin", "ymax"):
            object.__setattr__(self, name, float(getattr(self, name)))

    @classmethod
    def of(cls, spec: "Box | Sequence[float]") -> "Box":
        """A Box from a Box or a sequence (xmin, xmax, ymin, ymax)."""
        if isinstance(spec, Box):
            return spec
        vals = tuple(spec)
        if len(vals) != 4:
            raise ConfigError(f"a box is (xmin, xmax, ymin, ymax), got {vals}")
        return cls(*vals)

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.xmax, self.ymin, self.ymax)

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """(N,) bool: points of xy (N, 2) inside the closed box."""
        x, y = xy[:, 0], xy[:, 1]
        return (x >= self.xmin) & (x <= self.xmax) & (y >= self.ymin) & (y <= self.ymax)

    def distance(self, xy: np.ndarray) -> np.ndarray:
        """(N,) Euclidean distance from each point of xy (N, 2) to the box (0 inside)."""
        lo = np.array([[self.xmin, self.ymin]])
        hi = np.array([[self.xmax, self.ymax]])
        return box_distance(xy, lo, hi)

    def intersect(self, other: "Box") -> "Box | None":
        """The intersection box, or None when it is empty or degenerate (zero area)."""
        xmin, xmax = max(self.xmin, other.xmin), min(self.xmax, other.xmax)
        ymin, ymax = max(self.ymin, other.ymin), min(self.ymax, other.ymax)
        if xmin < xmax and ymin < ymax:
            return Box(xmin, xmax, ymin, ymax)
        return None


def box_distance(xy: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Euclidean distance from points to boxes, broadcasting.

    ``xy`` (..., 2), ``lo``/``hi`` (..., 2) lower/upper corners; returns (...,).
    """
    gap = np.maximum(np.maximum(lo - xy, xy - hi), 0.0)
    return np.sqrt(gap[..., 0] ** 2 + gap[..., 1] ** 2)


class Workspace:
    """Bounds and named regions.

    Parameters
    ----------
    bounds : Box or (xmin, xmax, ymin, ymax)
        The rectangle the car lives in (the paper: [-5, 5]²).
    regions : mapping name -> Box or (xmin, xmax, ymin, ymax)

    Example
    -------
    >>> ws = Workspace((-5, 5, -5, 5), {"a": (-3.5, -2, -3.5, -2), "b": (2, 3.5, 2, 3.5)})
    >>> ws.letters(np.array([[-3.0, -3.0], [0.0, 0.0]]), ("a", "b")).tolist()
    [1, 0]
    """

    def __init__(self, bounds: "Box | Sequence[float]",
                 regions: Mapping[str, "Box | Sequence[float]"]):
        self.bounds = Box.of(bounds)
        self.regions: dict[str, Box] = {str(k): Box.of(v) for k, v in regions.items()}
        names = list(self.regions)
        self._names = names
        self._lo = np.array([[b.xmin, b.ymin] for b in self.regions.values()]).reshape(-1, 2)
        self._hi = np.array([[b.xmax, b.ymax] for b in self.regions.values()]).reshape(-1, 2)

    @property
    def diameter(self) -> float:
        """The length of the bounds' diagonal: no two points of the workspace are farther
        apart (the potential reward's distance scale D)."""
        b = self.bounds
        return float(np.hypot(b.xmax - b.xmin, b.ymax - b.ymin))

    def __repr__(self) -> str:
        regs = ", ".join(f"{k}={v.as_tuple()}" for k, v in self.regions.items())
        return f"Workspace(bounds={self.bounds.as_tuple()}, {regs})"

    # -- labelling --------------------------------------------------------------------------
    def _ap_indices(self, aps: Sequence[str]) -> np.ndarray:
        """For each ap, the index of its region in self._names (ConfigError if missing)."""
        missing = [p for p in aps if p not in self.regions]
        if missing:
            raise ConfigError(f"atomic proposition {missing[0]!r} has no region in the "
                              f"workspace (regions: {', '.join(self._names) or 'none'}); "
                              "add it under [workspace.regions] or fix the formula")
        return np.array([self._names.index(p) for p in aps], dtype=np.int64)

    def inside(self, xy: np.ndarray, aps: Sequence[str]) -> np.ndarray:
        """(N, k) bool: whether each point lies in the region of each ap."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        idx = self._ap_indices(aps)
        lo, hi = self._lo[idx], self._hi[idx]
        p = xy[:, None, :]
        return ((p >= lo) & (p <= hi)).all(axis=2)

    def letters(self, xy: np.ndarray, aps: Sequence[str]) -> np.ndarray:
        """L(s) for positions xy (N, 2): (N,) int64 bitmasks over ``aps``."""
        ins = self.inside(xy, aps)
        weights = np.int64(1) << np.arange(len(aps), dtype=np.int64)
        return ins.astype(np.int64) @ weights

    def label_names(self, xy: Sequence[float]) -> frozenset[str]:
        """The names of the regions containing one point (all regions, not only aps)."""
        pt = np.asarray(xy, dtype=np.float64).reshape(1, 2)
        return frozenset(n for n, b in self.regions.items() if b.contains(pt)[0])

    def _probe_points(self) -> np.ndarray:
        """Points covering every face of the arrangement of box edges inside the bounds."""
        b = self.bounds
        def axis(lo_hi: Iterable[float], lo: float, hi: float) -> np.ndarray:
            cuts = np.unique(np.clip(np.array([lo, hi, *lo_hi]), lo, hi))
            mids = 0.5 * (cuts[:-1] + cuts[1:])
            return np.concatenate([cuts, mids])
        xs = axis([v for r in self.regions.values() for v in (r.xmin, r.xmax)], b.xmin, b.xmax)
        ys = axis([v for r in self.regions.values() for v in (r.ymin, r.ymax)], b.ymin, b.ymax)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        return np.stack([gx.ravel(), gy.ravel()], axis=1)

    def realizable_letters(self, aps: Sequence[str]) -> np.ndarray:
        """Σ_W: (2**k,) bool, the letters some position inside the bounds carries.

        Exact for closed boxes: the label is constant on each open cell, open edge and vertex
        of the grid of all box edges (docs/design.md §2), so testing the cell centres, the edge
        midpoints and the grid vertices finds every letter (the edges and vertices matter
        only for boxes that touch).
        """
        out = np.zeros(1 << len(aps), dtype=bool)
        out[np.unique(self.letters(self._probe_points(), aps))] = True
        return out

    # -- distances --------------------------------------------------------------------------
    def region_distance(self, xy: np.ndarray, name: str) -> np.ndarray:
        """(N,) Euclidean distance from positions to the region ``name``."""
        self._ap_indices([name])
        return self.regions[name].distance(np.asarray(xy, dtype=np.float64).reshape(-1, 2))

    def cube_box(self, cube: tuple[int, int],
                 aps: Sequence[str]) -> "tuple[float, float, float, float] | None":
        """(xmin, xmax, ymin, ymax) of the set where the cube's positive literals hold.

        The intersection of the positive literals' closed boxes and the bounds (the bounds
        alone for a cube without positive literal); it may be degenerate (a segment or a
        point, for touching boxes). None when the boxes do not meet.
        """
        pos = int(cube[0])
        idx = self._ap_indices(aps)
        lo = np.array([self.bounds.xmin, self.bounds.ymin])
        hi = np.array([self.bounds.xmax, self.bounds.ymax])
        for i in range(len(aps)):
            if pos >> i & 1:
                lo = np.maximum(lo, self._lo[idx[i]])
                hi = np.minimum(hi, self._hi[idx[i]])
        if (lo > hi).any():
            return None
        return (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))

    def cube_distance(self, xy: np.ndarray, cube: tuple[int, int],
                      aps: Sequence[str]) -> np.ndarray:
        """(N,) distance to the intersection of the cube's positive boxes (module docstring)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        box = self.cube_box(cube, aps)
        if box is None:
            return np.full(len(xy), np.inf)
        return box_distance(xy, np.array([box[0], box[2]]), np.array([box[1], box[3]]))

    def guard_distance(self, xy: np.ndarray, cubes: Sequence[tuple[int, int]],
                       aps: Sequence[str]) -> np.ndarray:
        """(N,) min over cubes of cube_distance; +inf for an empty guard."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        out = np.full(len(xy), np.inf)
        for c in cubes:
            out = np.minimum(out, self.cube_distance(xy, c, aps))
        return out

    # -- free space -------------------------------------------------------------------------
    def free_mask(self, xy: np.ndarray) -> np.ndarray:
        """(N,) bool: inside the bounds and outside every (closed) region."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        b = self.bounds
        ok = ((xy[:, 0] >= b.xmin) & (xy[:, 0] <= b.xmax)
              & (xy[:, 1] >= b.ymin) & (xy[:, 1] <= b.ymax))
        if len(self._names):
            p = xy[:, None, :]
            ok &= ~((p >= self._lo) & (p <= self._hi)).all(axis=2).any(axis=1)
        return ok

    def free_from_uniforms(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rejection sampling from given uniforms.

        ``u`` (N, J, 2) in [0, 1): J candidate points per row. Returns (xy (N, 2), ok (N,)):
        the first free candidate of each row, and whether one was found.
        """
        b = self.bounds
        cand = np.empty_like(u)
        cand[..., 0] = b.xmin + (b.xmax - b.xmin) * u[..., 0]
        cand[..., 1] = b.ymin + (b.ymax - b.ymin) * u[..., 1]
        n, j = u.shape[:2]
        free = self.free_mask(cand.reshape(-1, 2)).reshape(n, j)
        first = free.argmax(axis=1)
        return cand[np.arange(n), first], free.any(axis=1)

    def sample_free(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, 2) positions uniform in the free workspace (rejection sampling)."""
        out = np.empty((n, 2))
        todo = np.arange(n)
        for _ in range(1000):
            xy, ok = self.free_from_uniforms(rng.random((len(todo), 16, 2)))
            out[todo[ok]] = xy[ok]
            todo = todo[~ok]
            if not len(todo):
                return out
        raise ConfigError("the free workspace (outside every region) is empty or tiny; "
                          "check [workspace.regions] against the bounds")


def initial_states(workspace: Workspace, n: int = 30, seed: int = 0) -> np.ndarray:
    """The fixed evaluation set: (n, 3) states (x, y, θ), positions uniform in the free
    workspace, headings uniform in [-π, π), from ``numpy.random.default_rng(seed)``.

    The same (workspace, n, seed) gives the same states on every machine and for every method.
    """
    rng = np.random.default_rng(seed)
    xy = workspace.sample_free(rng, n)
    theta = rng.uniform(-np.pi, np.pi, size=n)
    return np.concatenate([xy, theta[:, None]], axis=1)
