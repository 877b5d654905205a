"""Grid abstraction of the car into a finite MDP (docs/design.md §12).

The state space X = [xmin, xmax] × [ymin, ymax] × [-π, π) is cut into ``nx × ny × nθ`` cells;
cell (i, j, l) is state ``(i * ny + j) * nθ + l``. Documented choices:

* **Actions.** A finite set of constant controls (v, φ) ∈ U = [-1, 1]², held for ``hold``
  steps of Δt (zero-order hold, so that one abstract step moves the car across about one
  cell). Default: v ∈ {-1, 1} × φ ∈ {-1, 0, 1} plus the stop action (0, 0) — 7 actions; the
  stop action lets a policy stay in a cell, which the continuous car can do (v = 0).
* **Successors.** K sample points per cell, deterministic for a seed (stratified: the same K
  uniform offsets in every cell, drawn from ``numpy.random.default_rng(seed)``). Each sample
  is simulated with :func:`ltlcert.envs.car.car_step` (clipping at the walls, θ wrapped);
  the successor distribution of (cell, action) is the empirical frequency of the cells the
  K successors fall in.
* **Labels.** A cell carries the label of its centre (``Workspace.letters``). The automaton
  therefore reads one letter per abstract step (every ``hold`` continuous steps): regions
  narrower than a move can be skipped, as with any sampled trace.
* **Geometry.** ``centres`` (n, 3) keeps the cell centres; distances d(s, E) of the reward
  are measured from the centre's (x, y) (see ``ltlcert.certify.reward``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import scipy.sparse as sp

from ltlcert.envs.car import DT, car_step
from ltlcert.envs.workspace import Workspace
from ltlcert.errors import ConfigError
from ltlcert.mdp.model import FiniteMDP

__all__ = ["Grid", "Abstraction", "DEFAULT_ACTIONS", "abstract_car", "parse_grid"]

#: v ∈ {-1, 1} × φ ∈ {-1, 0, 1}, then the stop action (0, 0).
DEFAULT_ACTIONS = np.array([[v, p] for v in (-1.0, 1.0) for p in (-1.0, 0.0, 1.0)]
                           + [[0.0, 0.0]])


@dataclass(frozen=True)
class Grid:
    """A regular grid over (x, y, θ): ``nx × ny × nt`` cells over ``bounds`` × [-π, π)."""

    nx: int
    ny: int
    nt: int
    bounds: tuple[float, float, float, float] = (-5.0, 5.0, -5.0, 5.0)

    def __post_init__(self) -> None:
        for name in ("nx", "ny", "nt"):
            if int(getattr(self, name)) < 1:
                raise ConfigError(f"grid.{name} must be ≥ 1, got {getattr(self, name)}")

    @property
    def n_cells(self) -> int:
        return self.nx * self.ny * self.nt

    @property
    def steps(self) -> np.ndarray:
        """(3,) cell sizes (dx, dy, dθ)."""
        xmin, xmax, ymin, ymax = self.bounds
        return np.array([(xmax - xmin) / self.nx, (ymax - ymin) / self.ny, 2 * np.pi / self.nt])

    def cell_of(self, states: np.ndarray) -> np.ndarray:
        """(N,) int64 cell index of states (N, 3); points on the far walls go to the last cell."""
        xmin, _, ymin, _ = self.bounds
        lo = np.array([xmin, ymin, -np.pi])
        idx = np.floor((np.asarray(states, dtype=np.float64) - lo) / self.steps).astype(np.int64)
        dims = np.array([self.nx, self.ny, self.nt])
        idx[:, 2] %= self.nt
        idx = np.clip(idx, 0, dims - 1)
        return (idx[:, 0] * self.ny + idx[:, 1]) * self.nt + idx[:, 2]

    def centres(self) -> np.ndarray:
        """(n_cells, 3) cell centres, in state order."""
        xmin, _, ymin, _ = self.bounds
        d = self.steps
        i, j, l = np.meshgrid(np.arange(self.nx), np.arange(self.ny), np.arange(self.nt),
                              indexing="ij")
        return np.stack([xmin + (i.ravel() + 0.5) * d[0], ymin + (j.ravel() + 0.5) * d[1],
                         -np.pi + (l.ravel() + 0.5) * d[2]], axis=1)


def parse_grid(text: str, bounds=(-5.0, 5.0, -5.0, 5.0)) -> Grid:
    """``"40x40x24"`` → Grid(40, 40, 24); ConfigError naming the text otherwise."""
    parts = text.lower().replace("×", "x").split("x")
    try:
        nx, ny, nt = (int(p) for p in parts)
    except ValueError:
        raise ConfigError(f"--grid must look like NXxNYxNT (for example 40x40x24), "
                          f"got {text!r}") from None
    return Grid(nx, ny, nt, tuple(bounds))


@dataclass(frozen=True, eq=False)
class Abstraction:
    """A grid abstraction: the finite MDP and what it was built from.

    ``mdp.actions[c]`` is the index into ``actions`` of choice c; every cell has all actions,
    so choice c of state s is row ``s * n_actions + a``.
    """

    mdp: FiniteMDP
    grid: Grid
    actions: np.ndarray          # (n_actions, 2)
    centres: np.ndarray          # (n_cells, 3)
    letters: np.ndarray          # (n_cells,) int64 label bitmask over aps
    aps: tuple[str, ...]
    workspace: Workspace
    hold: int
    samples: int
    dt: float
    integrator: str
    seed: int
    info: dict = field(default_factory=dict)

    def policy_action(self, states: np.ndarray, policy: np.ndarray) -> np.ndarray:
        """(N, 2) controls of a per-cell policy (n_cells,) action indices at states (N, 3)."""
        return self.actions[np.asarray(policy)[self.grid.cell_of(states)]]


def _sample_offsets(k: int, seed: int) -> np.ndarray:
    """(k, 3) offsets in [0, 1)³: stratified in x, random in y and θ (deterministic)."""
    rng = np.random.default_rng(seed)
    u = rng.random((k, 3))
    u[:, 0] = (np.arange(k) + u[:, 0]) / k  # spread the samples over the cell in x
    return u


def _check_inputs(acts: np.ndarray, samples: int, hold: int, seed: int) -> None:
    if acts.ndim != 2 or acts.shape[1] != 2 or len(acts) == 0:
        raise ConfigError(f"abstraction actions must have shape (n, 2), got {acts.shape}")
    if samples < 1 or hold < 1:
        raise ConfigError(f"abstraction needs samples ≥ 1 and hold ≥ 1, got {samples}, {hold}")
    # Checked here, not left to numpy (a raw ValueError for a negative seed); < 2**63 keeps
    # it a signed 64-bit value as written to results, the bound training seeds have too.
    if not (isinstance(seed, (int, np.integer)) and 0 <= seed < 2 ** 63):
        raise ConfigError(f"abstraction seed must be an integer with 0 ≤ seed < 2**63, "
                          f"got {seed!r}")


def abstract_car(workspace: Workspace, aps: Sequence[str], grid: Grid = Grid(40, 40, 24), *,
                 actions: np.ndarray | None = None, samples: int = 8, hold: int = 3,
                 dt: float = DT, integrator: str = "rk4", seed: int = 0,
                 chunk: int = 2_000_000) -> Abstraction:
    """Build the grid abstraction of the car (docs/design.md §12).

    Parameters
    ----------
    workspace : Workspace — regions (labels) and bounds (clipping).
    aps : sequence of str — the atomic propositions labelled (the automaton's ``aps``).
    grid : Grid — cells; its bounds should be the workspace bounds.
    actions : ndarray (n_actions, 2), optional — default :data:`DEFAULT_ACTIONS`.
    samples : int — K sample points per cell.
    hold : int — Δt steps per abstract step.
    chunk : int — simulations per vectorised batch (memory bound).

    Returns
    -------
    Abstraction whose ``mdp`` has ``n_cells`` states, ``n_cells * n_actions`` choices, one
    boolean label per ap (from cell centres) and all cells as initial states.
    """
    acts = DEFAULT_ACTIONS if actions is None else np.asarray(actions, dtype=np.float64)
    _check_inputs(acts, samples, hold, seed)
    n, n_a, k = grid.n_cells, len(acts), int(samples)
    centres = grid.centres()
    offsets = (_sample_offsets(k, seed) - 0.5) * grid.steps           # (k, 3)
    n_sim = n * n_a * k
    succ = np.empty(n_sim, dtype=np.int64)
    # Simulation j: cell j // (n_a k), action (j // k) % n_a, sample j % k.
    for start in range(0, n_sim, chunk):
        j = np.arange(start, min(start + chunk, n_sim))
        x = centres[j // (n_a * k)] + offsets[j % k]
        u = acts[(j // k) % n_a]
        for _ in range(hold):
            x = car_step(x, u, dt=dt, integrator=integrator, bounds=workspace.bounds)
        succ[j] = grid.cell_of(x)
    row = np.arange(n_sim) // k
    key, count = np.unique(row * n + succ, return_counts=True)
    trans = sp.csr_matrix((count / k, (key // n, key % n)), shape=(n * n_a, n))
    letters = workspace.letters(centres[:, :2], aps) if aps else np.zeros(n, np.int64)
    labels = {p: (letters >> i & 1).astype(bool) for i, p in enumerate(aps)}
    mdp = FiniteMDP(trans, np.arange(n + 1, dtype=np.int64) * n_a, labels,
                    initial=np.arange(n), actions=np.tile(np.arange(n_a), n))
    return Abstraction(mdp, grid, acts, centres, letters, tuple(aps), workspace, int(hold), k,
                       float(dt), integrator, int(seed),
                       {"self_loop_fraction": float((key // n // n_a == key % n).sum() / len(key))})
