"""Guidance of DDPG by the exact solution of the car's grid abstraction (docs/guidance.md).

The config's task is solved exactly on a grid abstraction of the car (``[guidance] grid``,
``hold``): the product with the annotated LDBA over *every* (cell, q, V) — not only those
reachable from q₀, since the paper's method starts episodes in any automaton state — and
the objective that training optimises (``ltlcert.certify.episodes.trained_objective``: the
config's reward kind, its episode rules, γ of one abstract step = γ_DDPG ** hold). Policy
iteration gives the optimal values v* and an optimal policy. :class:`Guidance` keeps both as
dense tables indexed [V, q, cell] and serves the three levers:

* :meth:`Guidance.potential` — Φ(s, q, V): v* interpolated trilinearly over the cell centres
  in (x, y, θ), periodic in θ and constant beyond the outer centres; 0 at traps. Training adds
  ``shaping`` · (Γ Φ(x′) − Φ(x)) to the reward, with Φ(x′) = 0 on a terminating step
  (``ltlcert.envs.product_env``; proofs/theorem.md §6 proves what it preserves);
* :meth:`Guidance.action` — the abstraction controller: the control of the optimal choice
  of the cell that holds the car (an ε-choice is resolved to the optimal choice after the
  jump), used for demonstrations and guided exploration (``ltlcert.rl.train``).

A table takes seconds to solve; it is cached on disk by its key (the SHA-256 of everything
it depends on), under ``$LTLCERT_CACHE`` or ``~/.cache/ltlcert``, and in memory.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ltlcert.abstraction.grid import Grid
from ltlcert.errors import ConfigError

__all__ = ["Guidance", "build_guidance", "guidance_key", "cache_dir", "scaled_potential",
           "TABLE_VERSION"]

#: Bumped when the way a table is computed changes (cached tables of older versions are
#: then recomputed, not reused).
TABLE_VERSION = 1
#: Samples per cell and sampling seed of the abstraction (``abstract_car``'s defaults).
_SAMPLES, _SEED = 8, 0
_MEMORY: dict[str, "Guidance"] = {}


@dataclass(frozen=True, eq=False)
class Guidance:
    """The solved abstraction as tables: ``values`` (2**m, n_q, nx, ny, nθ) float64 (row
    V = 0 unused; 0 at traps), ``actions`` (2**m, n_q, n_cells) int64 indices into
    ``controls`` (n_actions, 2), over ``grid``; ``key`` names what it was solved from."""

    grid: Grid
    values: np.ndarray
    actions: np.ndarray
    controls: np.ndarray
    key: str

    def potential(self, state: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Φ(s, q, V), (N,): v* trilinear in (x, y, θ) between cell centres, periodic in θ,
        clamped to the outer centres in x and y."""
        g = self.grid
        state = np.asarray(state, dtype=np.float64)
        xmin, _, ymin, _ = g.bounds
        d = g.steps
        fx = np.clip((state[:, 0] - xmin) / d[0] - 0.5, 0.0, g.nx - 1.0)
        fy = np.clip((state[:, 1] - ymin) / d[1] - 0.5, 0.0, g.ny - 1.0)
        ft = (state[:, 2] + np.pi) / d[2] - 0.5
        i0 = np.minimum(np.floor(fx).astype(np.int64), g.nx - 2) if g.nx > 1 else 0 * fx
        j0 = np.minimum(np.floor(fy).astype(np.int64), g.ny - 2) if g.ny > 1 else 0 * fy
        l0 = np.floor(ft).astype(np.int64)
        wx, wy, wt = fx - i0, fy - j0, ft - l0
        # flat indices into values: no (N, nx, ny, nθ) copy of the tables per call
        flat = self.values.reshape(-1)
        base = (np.asarray(v) * self.values.shape[1] + np.asarray(q)) * g.nx
        out = np.zeros(len(state))
        for di, ax in ((0, 1 - wx), (1, wx)):
            for dj, ay in ((0, 1 - wy), (1, wy)):
                row = ((base + np.minimum(i0 + di, g.nx - 1)) * g.ny
                       + np.minimum(j0 + dj, g.ny - 1)) * g.nt
                for dl, at in ((0, 1 - wt), (1, wt)):
                    out += ax * ay * at * flat[row + (l0 + dl) % g.nt]
        return out

    def action(self, state: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The abstraction controller's controls (N, 2) at product states (s, q, V)."""
        cell = self.grid.cell_of(np.asarray(state, dtype=np.float64))
        return self.controls[self.actions[np.asarray(v), np.asarray(q), cell]]


def cache_dir() -> Path:
    """Where solved tables are kept: ``$LTLCERT_CACHE/guidance`` or ``~/.cache/ltlcert``."""
    root = os.environ.get("LTLCERT_CACHE") or Path.home() / ".cache" / "ltlcert"
    return Path(root) / "guidance"


def guidance_key(cfg, gamma: float) -> str:
    """SHA-256 of everything a table depends on: task, workspace, reward, dynamics, episode
    rules, the guidance grid and hold, γ, the sampling and :data:`TABLE_VERSION`."""
    d = cfg.to_dict()
    what = {k: d[k] for k in ("task", "workspace", "reward", "dynamics")}
    ep = cfg.episode
    what["episode"] = {"end_on_acceptance": ep.end_on_acceptance, "on_regress": ep.on_regress}
    what["grid"], what["hold"] = list(cfg.guidance.grid), cfg.guidance.hold
    what.update(gamma=float(gamma), samples=_SAMPLES, seed=_SEED, version=TABLE_VERSION)
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()


def build_guidance(cfg, gamma: float, *, cache: bool = True) -> Guidance:
    """The solved guidance table of an ``ExperimentConfig`` for the DDPG discount ``gamma``
    (from the memory or disk cache when ``cache``)."""
    if not 0.0 < float(gamma) < 1.0:
        raise ConfigError(f"guidance needs ddpg.gamma in (0, 1), got {gamma!r}")
    key = guidance_key(cfg, gamma)
    if cache and key in _MEMORY:
        return _MEMORY[key]
    path = cache_dir() / f"{key}.npz"
    table = _read_cached(path, key) if cache else None
    if table is None:
        table = _solve(cfg, float(gamma), key)
        if cache:
            _write_cached(path, table)
    if cache:
        _MEMORY[key] = table
    return table


def _read_cached(path: Path, key: str) -> Guidance | None:
    """A cached table, or None when absent or unreadable (then it is solved again)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["key"]) != key:
                return None
            grid = Grid(*(int(x) for x in z["grid"]), tuple(float(b) for b in z["bounds"]))
            return Guidance(grid, z["values"], z["actions"], z["controls"], key)
    except (OSError, KeyError, ValueError, EOFError):
        return None


def _write_cached(path: Path, g: Guidance) -> None:
    from ltlcert.outputs import atomic_file

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_file(path) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, key=np.array(g.key), grid=np.array([g.grid.nx, g.grid.ny, g.grid.nt]),
                         bounds=np.array(g.grid.bounds), values=g.values, actions=g.actions,
                         controls=g.controls)
    except OSError:
        pass    # a read-only home: the table is solved again next time, nothing is wrong


def _solve(cfg, gamma: float, key: str) -> Guidance:
    from ltlcert.certify.episodes import trained_objective
    from ltlcert.certify.exact import optimal_policy
    from ltlcert.certify.paper import config_instance
    from ltlcert.config import build_task

    task = build_task(cfg)
    gc = cfg.guidance
    grid = Grid(*gc.grid, bounds=tuple(cfg.workspace.bounds))
    inst, ab = config_instance(cfg, grid, hold=gc.hold, samples=_SAMPLES, seed=_SEED,
                               task=task, prune=False)
    obj = trained_objective(inst, task, cfg.episode, gamma ** gc.hold)
    disc = gamma ** gc.hold if obj.discount is None else obj.discount
    opt = optimal_policy(obj.mdp, obj.reward, disc, tie_tol=obj.tie_tol)
    prod = inst.prod
    n = prod.n_states
    values, policy = opt.values[:n], opt.policy[:n]
    shape = (prod.full_v + 1, prod.ldba.n_states, grid.n_cells)
    table = np.zeros(shape)
    trap = np.asarray(task.annotated.trap, dtype=bool)[prod.state_q]
    table[prod.state_v, prod.state_q, prod.state_s] = np.where(trap, 0.0, values)
    acts = np.full(shape, _stop(ab), np.int64)
    acts[prod.state_v, prod.state_q, prod.state_s] = _controls_of(prod, ab, policy)
    return Guidance(grid, table.reshape(*shape[:2], grid.nx, grid.ny, grid.nt), acts,
                    ab.actions, key)


def _stop(ab) -> int:
    """Index of the stop control (0, 0), or of the first control if there is none."""
    hit = np.flatnonzero((ab.actions == 0).all(axis=1))
    return int(hit[0]) if len(hit) else 0


def _controls_of(prod, ab, policy: np.ndarray) -> np.ndarray:
    """(n,) control index of each product state's optimal choice; an ε-choice is resolved to
    the optimal choice of the state after the jump (the env takes the jump itself)."""
    choice = policy.copy()
    eps = prod.choice_mdp[choice] < 0
    if eps.any():
        after = prod.index(prod.state_s[eps], prod.choice_q_next[choice[eps]],
                           prod.state_v[eps] if prod.tracks_v else None)
        choice[eps] = np.where(after >= 0, policy[np.maximum(after, 0)], choice[eps])
    mdp_choice = prod.choice_mdp[choice]
    return np.where(mdp_choice >= 0, ab.mdp.actions[np.maximum(mdp_choice, 0)], _stop(ab))


def scaled_potential(table: Guidance, scale: float):
    """The env's guidance potential ``fn(state, q, v) -> (N,)`` = ``scale`` · Φ of
    ``table``, or None when ``scale`` is 0."""
    if not scale:
        return None
    return lambda state, q, v: scale * table.potential(state, q, v)
