"""The certification loop: abstraction, fixed point, refinement within a time budget.

:func:`certify_controller` builds the multi-step abstraction of a controller on the grid
(:mod:`~ltlcert.verify.abstraction`), solves it (:mod:`~ltlcert.verify.fixpoint`), and then,
while the budget lasts, halves the leaves that are neither certified nor refuted (widest
dimension first, :meth:`~ltlcert.verify.partition.Partition.split`) and solves again.
Transitions of kept leaves are reused; only their successor lists are looked up again. The
budget holds from the first round on: its macro steps are computed in chunks against the
deadline, and what is left when it passes counts as failing.

A leaf is *refuted* in the initial product state (q₀, V full) when the controller,
simulated from the leaf's centre for the horizon, fails: then no certificate can hold for the
whole leaf, and it is not refined further ("failing in simulation" on the heat maps).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ltlcert.errors import ConfigError
from ltlcert.verify.abstraction import DIRECTIONS, AutomatonTables, MacroSteps, macro_steps
from ltlcert.verify.controllers import simulate
from ltlcert.verify.fixpoint import bounded_attractor, buchi
from ltlcert.verify.partition import Partition

__all__ = ["Certificate", "certify_controller", "free_area"]


def free_area(lo: np.ndarray, hi: np.ndarray, regions: list[tuple[float, ...]]) -> np.ndarray:
    """(N,) area of each box's (x, y) rectangle outside every region (inclusion–exclusion
    over the regions' intersections, which are rectangles)."""
    area = (hi[:, 0] - lo[:, 0]) * (hi[:, 1] - lo[:, 1])
    n = len(regions)
    covered = np.zeros(len(lo))
    r = np.asarray(regions, dtype=float).reshape(-1, 4)
    for mask in range(1, 1 << n):
        pick = [i for i in range(n) if mask >> i & 1]
        x0, x1 = r[pick, 0].max(), r[pick, 1].min()
        y0, y1 = r[pick, 2].max(), r[pick, 3].min()
        if x0 >= x1 or y0 >= y1:
            continue
        w = np.clip(np.minimum(hi[:, 0], x1) - np.maximum(lo[:, 0], x0), 0, None)
        h = np.clip(np.minimum(hi[:, 1], y1) - np.maximum(lo[:, 1], y0), 0, None)
        covered += (-1) ** (len(pick) + 1) * w * h
    return np.clip(area - covered, 0, None)


@dataclass
class Certificate:
    """The result of :func:`certify_controller`.

    Attributes
    ----------
    partition : the final leaves (L).
    tables : AutomatonTables.
    live : (n_live,) product states s that are neither trap nor accepting sink.
    steps : (L, n_live) worst-case car steps to acceptance (co-safety; ∞: not certified) or
        0/∞ (Büchi).
    refuted : (L, n_live) bool — the leaf's centre fails in simulation.
    history : one dict per round (leaves, certified fraction, seconds).
    settings : grid, hold, horizon, budget, integrator, dt, mode.
    """

    partition: Partition
    tables: AutomatonTables
    live: np.ndarray
    steps: np.ndarray
    refuted: np.ndarray
    horizon: int
    history: list[dict] = field(default_factory=list)
    settings: dict = field(default_factory=dict)
    regions: list = field(default_factory=list)

    @property
    def certified(self) -> np.ndarray:
        """(L, n_live) bool."""
        return np.isfinite(self.steps)

    def _column(self, state: int | None) -> int:
        s = self.tables.initial if state is None else int(state)
        hit = np.flatnonzero(self.live == s)
        if not len(hit):
            raise ConfigError(f"product state {s} is a trap or an accepting sink")
        return int(hit[0])

    def covers(self, states: np.ndarray, state: int | None = None) -> np.ndarray:
        """(n,) bool: the car state lies in a certified leaf (of product state ``state``,
        default (q₀, V full))."""
        col = self._column(state)
        pt, leaf = self.partition.locate(np.asarray(states, dtype=float))
        out = np.zeros(len(states), dtype=bool)
        np.logical_or.at(out, pt, self.certified[leaf, col])
        return out

    def coverage(self, state: int | None = None) -> dict:
        """Certified share of the free workspace's volume (x, y outside every region, all θ),
        overall and per base θ bin, for ``state`` (default (q₀, V full))."""
        col = self._column(state)
        p = self.partition
        vol = free_area(p.lo, p.hi, self.regions) * (p.hi[:, 2] - p.lo[:, 2])
        cert = self.certified[:, col]
        nt = p.shape[2]
        bins = p.base % nt
        tot = np.bincount(bins, vol, nt)
        good = np.bincount(bins, vol * cert, nt)
        refuted = np.bincount(bins, vol * self.refuted[:, col], nt)
        return {"certified": float(good.sum() / tot.sum()),
                "failing_in_simulation": float(refuted.sum() / tot.sum()),
                "per_heading": [{"theta_lo": float(-np.pi + 2 * np.pi * i / nt),
                                 "theta_hi": float(-np.pi + 2 * np.pi * (i + 1) / nt),
                                 "certified": float(good[i] / tot[i])} for i in range(nt)]}


#: A transition whose end boxes span more base cells than this (in total) is treated as
#: failing: it could not be certified anyway, and listing its successors would cost memory.
MAX_SPAN = 96


def _transitions(part: Partition, tables: AutomatonTables, live_index: np.ndarray,
                 n_live: int, ms: MacroSteps):
    """CSR successors over abstract states x = leaf · n_live + j (rows in ms's order), and
    the rows whose transitions are too wide (:data:`MAX_SPAN`), which count as failing."""
    row, slot = np.nonzero(ms.end_valid)
    lo, hi = ms.end_lo[row, slot], ms.end_hi[row, slot]
    span = np.prod(np.minimum((hi - lo) / part.cell_size + 2, part.shape), axis=1)
    total = np.bincount(row, span, minlength=len(ms.fail))
    wide = total > MAX_SPAN
    ok = ~wide[row]
    row, slot = row[ok], slot[ok]
    box, leaf = part.meets(lo[ok], hi[ok])
    src = row[box]
    tgt = leaf * n_live + live_index[tables.state_of_slot(slot[box])]
    flag = slot[box] >= tables.n_s
    ptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=len(ms.fail)))])
    return ptr, tgt, flag, wide


def _projections(part: Partition, n_live: int) -> tuple[np.ndarray, np.ndarray]:
    """(L · n_live, D) range of u · p over each abstract state's leaf (x, y)."""
    u = DIRECTIONS
    lo = np.where(u[None, :, 0] >= 0, part.lo[:, None, 0], part.hi[:, None, 0]) * u[:, 0] + \
        np.where(u[None, :, 1] >= 0, part.lo[:, None, 1], part.hi[:, None, 1]) * u[:, 1]
    hi = np.where(u[None, :, 0] >= 0, part.hi[:, None, 0], part.lo[:, None, 0]) * u[:, 0] + \
        np.where(u[None, :, 1] >= 0, part.hi[:, None, 1], part.lo[:, None, 1]) * u[:, 1]
    return np.repeat(lo, n_live, axis=0), np.repeat(hi, n_live, axis=0)


def _refute(controller, task, tables, part: Partition, live: np.ndarray, leaves: np.ndarray,
            horizon: int, deadline: float = np.inf) -> np.ndarray:
    """(len(leaves), n_live) bool: simulated from the leaf centre in (q₀, V full), the
    controller fails (other product states are not simulated: it would cost a rollout of
    the horizon per leaf and state, and they never refute). Chunks of 8 · :data:`CHUNK` leaves
    start only before ``deadline``; leaves left over are not refuted (they may be refined)."""
    out = np.zeros((len(leaves), len(live)), dtype=bool)
    if not len(leaves):
        return out
    centre = 0.5 * (part.lo[leaves] + part.hi[leaves])
    centre[:, 2] = np.where(centre[:, 2] >= np.pi, centre[:, 2] - 2 * np.pi, centre[:, 2])
    j = int(np.flatnonzero(live == tables.initial)[0])
    step = 8 * CHUNK            # a rollout per leaf costs far less than its macro steps
    for a in range(0, len(leaves), step):
        if time.perf_counter() >= deadline:
            break
        out[a:a + step, j] = ~simulate(controller, task, centre[a:a + step], horizon,
                                       int(tables.q_of[tables.initial]))
    return out


#: Abstract states whose macro steps are computed between two looks at the clock (about a
#: second for a 2×256 network on one core): what ``--budget`` may be overrun by.
CHUNK = 512


def _macro_steps_before(deadline: float, controller, tables: AutomatonTables, lo, hi, state,
                        hold: int, **kw) -> tuple[MacroSteps, int]:
    """:func:`macro_steps` in chunks of :data:`CHUNK` rows, each started only before
    ``deadline``; the rows left over are given up as failing (sound: a failing abstract
    state certifies nothing, and nothing through it). Returns the steps and the number of
    rows computed."""
    parts = []
    done = 0
    while done < len(lo) and time.perf_counter() < deadline:
        end = min(done + CHUNK, len(lo))
        parts.append(macro_steps(controller, tables, lo[done:end], hi[done:end],
                                 state[done:end], hold, **kw))
        done = end
    if done < len(lo):
        parts.append(MacroSteps.failing(len(lo) - done, hold, tables.n_slots))
    return MacroSteps.concat(parts, hold, tables.n_slots), done


def certify_controller(controller, task, *, grid: tuple[int, int, int] = (40, 40, 24),
                       hold: int = 10, horizon: int = 600, budget: float = 600.0,
                       refute: bool = True, max_depth: int = 6, max_rounds: int | None = None,
                       progress: Callable[[dict], None] | None = None) -> Certificate:
    """Certify ``controller`` on ``task``'s car (module docstring).

    Parameters
    ----------
    controller : :class:`~ltlcert.verify.controllers.Controller`
    task : Task — formula, workspace and dynamics (dt, integrator).
    grid : (nx, ny, nt) base cells.
    hold : K, car steps per abstract transition.
    horizon : H — certified states reach acceptance within H − 1 steps (co-safety).
    budget : seconds from the call; refinement rounds start only while time is left, and
        within a round every chunk of macro steps or of refuting simulations starts before
        the deadline (the first round included): abstract states not computed by then are
        given up as failing (``settings["states_not_computed"]``), and no round follows.
    refute : simulate leaf centres, so failing leaves are not refined.
    max_depth : no leaf is halved more than this many times.
    max_rounds : stop after this many refinement rounds (None: the budget decides), so
        that tests do not depend on the machine's speed.
    progress : called with each round's entry of ``history``.
    """
    t0 = time.perf_counter()
    if hold < 1 or horizon < 2:
        raise ConfigError(f"need hold ≥ 1 and horizon ≥ 2, got hold={hold}, horizon={horizon}")
    tables = AutomatonTables.from_task(task)
    bounds = task.workspace.bounds.as_tuple()
    part = Partition.grid(bounds, grid)
    live = np.flatnonzero(~tables.trap[:tables.n_s] & ~tables.sink[:tables.n_s])
    if tables.initial not in live:
        raise ConfigError("the initial automaton state is a trap or an accepting sink: "
                          "nothing to certify")
    n_live = len(live)
    live_index = np.full(tables.n_s, -1)
    live_index[live] = np.arange(n_live)
    dyn = {"dt": task.dt, "integrator": task.integrator, "bounds": bounds}
    regions = [task.workspace.regions[a].as_tuple() for a in task.workspace.regions]
    depth = np.zeros(part.n_leaves, dtype=np.int64)
    new = np.arange(part.n_leaves)
    ms = MacroSteps.concat([], hold, tables.n_slots)
    refuted = np.zeros((0, n_live), dtype=bool)
    history: list[dict] = []
    rate = None
    deadline = t0 + budget        # every chunk of work starts before it (issue 27 item 5)
    not_computed = 0
    while True:
        t_round = time.perf_counter()
        rows = np.tile(np.arange(n_live), len(new))      # leaf-major: x = leaf · n_live + j
        lv = np.repeat(new, n_live)
        fresh, n_done = _macro_steps_before(deadline, controller, tables, part.lo[lv],
                                            part.hi[lv], live[rows], hold,
                                            cell=part.cell_size, max_span=MAX_SPAN, **dyn)
        not_computed += len(lv) - n_done
        ms = MacroSteps.concat([ms, fresh], hold, tables.n_slots)
        if refute:
            refuted = np.concatenate([refuted, _refute(controller, task, tables, part, live,
                                                       new, horizon, deadline)])
        else:
            refuted = np.concatenate([refuted, np.zeros((len(new), n_live), dtype=bool)])
        t_macro = time.perf_counter() - t_round
        if n_done:
            rate = n_done / max(t_macro, 1e-9)
        ptr, tgt, flag, wide = _transitions(part, tables, live_index, n_live, ms)
        fail = ms.fail | wide
        if tables.buchi:
            ok = buchi(ptr, tgt, flag, fail)
            steps = np.where(ok, 0.0, np.inf)
        else:
            proj_lo, proj_hi = _projections(part, n_live)
            steps = bounded_attractor(ptr, tgt, fail, ms.accept_step, hold, horizon - 1,
                                      ms.progress, proj_lo, proj_hi)
        cert = Certificate(part, tables, live, steps.reshape(-1, n_live), refuted, horizon,
                           regions=regions)
        cov = cert.coverage()
        entry = {"round": len(history), "leaves": part.n_leaves, "new_leaves": int(len(new)),
                 "transitions": int(len(tgt)), "certified": cov["certified"],
                 "failing_in_simulation": cov["failing_in_simulation"],
                 "seconds": time.perf_counter() - t0}
        history.append(entry)
        if progress is not None:
            progress(entry)
        todo = np.flatnonzero((~cert.certified & ~refuted).any(axis=1) & (depth < max_depth))
        left = budget - (time.perf_counter() - t0)
        lookup = time.perf_counter() - t_round - t_macro
        if max_rounds is not None:
            n_fit = len(todo) if len(history) <= max_rounds else 0
        else:
            n_fit = int(min((left - 2 * lookup) * rate / (2 * n_live), 1e12)) if rate else 0
        if not len(todo) or n_fit < 1 or n_done < len(lv):
            break
        if n_fit < len(todo):   # the largest unknown leaves first
            todo = todo[np.argsort(-part.volume()[todo], kind="stable")[:n_fit]]
        part, origin = part.split(todo)
        kept = origin[origin >= 0]
        keep_rows = (kept[:, None] * n_live + np.arange(n_live)[None]).ravel()
        ms = ms.take(keep_rows)
        refuted = refuted[kept]
        depth = np.concatenate([depth[kept], depth[todo] + 1, depth[todo] + 1])
        new = np.flatnonzero(origin < 0)
    cert.history = history
    cert.settings = {"grid": list(grid), "hold": hold, "horizon": horizon, "budget": budget,
                     "integrator": task.integrator, "dt": task.dt, "max_depth": max_depth,
                     "mode": "buchi" if tables.buchi else "co-safety (bounded attractor)",
                     "states_not_computed": int(not_computed),
                     "seconds": time.perf_counter() - t0}
    return cert
