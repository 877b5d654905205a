"""Region certificates: tiles of the free workspace × heading, certified per automaton state.

The zonotope engine of :mod:`~ltlcert.verify.zonotopes` certifies 10⁻⁵-wide boxes around
evaluation starts. This engine certifies *tiles*: the leaves of a grid over
X = workspace × [−π, π), for every product state s = (q, V full) that is neither a trap nor
the accepting sink, in the spirit of SCOTS and ROCS (backward chaining over cells) with the
closed-loop set propagation of CORA, NNV and POLAR:

1. **Tiling guided by simulation.** Every tile is simulated from its centre and a few
   sampled points, in each state s. A tile where some point fails cannot be certified
   (*refuted*); a tile where some points fail and others succeed is halved, up to
   ``refine`` times, so the tiling follows the boundary of the true region. No tile is ever
   split because its proof failed.
2. **Order.** Each (tile, s) pair gets T, the largest simulated number of steps to the
   accepting sink over its points; pairs are proved in increasing T, in batches, so the
   tiles a set lands in have usually been decided before it.
3. **Propagation of the set, split where it grows.** The tile is one zonotope, followed by
   the closed-loop step of :func:`~ltlcert.verify.zonotopes.closed_loop_zonotope` (DeepZ on
   the network, mean-value form on the car, letters read off the hull as in the zonotope
   tubes). After each step a piece whose hull is wider than ``split_width`` (scaled), or
   whose set leaves more than ``max_unstable`` hidden ReLUs of the actor unstable, is split
   in two along its largest generator: Z = {c + Σ εᵢgᵢ} is exactly the union of c ± g_k/2 +
   Σ_{i≠k} εᵢgᵢ with g_k halved, so the union of the pieces is the set itself.
4. **Reuse of what is proved (backward chaining).** At step j ≥ 1 a piece in state s' whose
   hull lies in the union of tiles already certified at s' is done: every tile of the
   partition that its hull meets is certified, with worst case k, so every state of the
   piece enters the sink by step j + k. A piece that reaches the accepting sink is done at
   j + 1. A tile is certified at s when every piece is done within H − 1 steps (the
   success criterion of the evaluation), with worst case k = the largest of these.

Soundness: the pieces at step j contain every state that the closed loop reaches from the
tile at step j in the automaton state of the piece (the zonotope step is an enclosure,
letters are over-approximated, splitting is exact). A piece that is done reaches the sink
within its bound by the induction on certified tiles (tiles are certified in order, each
from tiles certified before it, so the induction is well founded); traps fail the tile. The
partition covers X, so a hull that meets only certified tiles lies in their union.

The result is a :class:`~ltlcert.verify.refine.Certificate` whose ``steps`` hold k for every
certified (tile, state); :func:`certified_sets` lists them for ``certify.json``, and
:mod:`~ltlcert.verify.check` re-verifies such a list without this search.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ltlcert.errors import ConfigError
from ltlcert.verify.abstraction import AutomatonTables
from ltlcert.verify.controllers import _fixed_part
from ltlcert.verify.network_bounds import ReluNetwork
from ltlcert.verify.partition import Partition
from ltlcert.verify.refine import Certificate, free_area
from ltlcert.verify.zonotopes import _branches, box_zonotope, closed_loop_zonotope, hull

__all__ = ["REASONS", "Propagation", "propagate", "time_to_accept", "certify_regions",
           "certified_sets", "satisfiable_cells", "region_volumes", "plot_regions",
           "certifiable_states"]

#: Why a start set was not proved (``Propagation.reason``; 0: proved).
REASONS = ("proved", "trap", "over horizon", "too many pieces", "too wide", "out of steps",
           "budget")
_TRAP, _LIMIT, _PIECES, _WIDE, _STEPS, _BUDGET = range(1, 7)


@dataclass
class Propagation:
    """What :func:`propagate` found for N start sets.

    proved : (N,) bool; steps : (N,) worst-case steps to the accepting sink (∞ unless
    proved); reason : (N,) index into :data:`REASONS`; landed : (N,) pieces done by landing
    in certified sets; pieces : (N,) most pieces held at once; splits : splits in all.
    """

    proved: np.ndarray
    steps: np.ndarray
    reason: np.ndarray
    landed: np.ndarray
    pieces: np.ndarray
    splits: int


def _split(c: np.ndarray, G: np.ndarray, idx: np.ndarray, scale: np.ndarray):
    """Split zonotopes ``idx`` along the generator of largest scaled extent (exact: the two
    halves' union is the zonotope). Returns the new (c, G) and, per row, its origin row."""
    score = (np.abs(G[idx]) / scale).max(axis=2)
    k = np.argmax(score, axis=1)
    g = G[idx, k]                                           # (n, 3)
    half = G[idx].copy()
    half[np.arange(len(idx)), k] *= 0.5
    c1, c2 = c[idx] - 0.5 * g, c[idx] + 0.5 * g
    keep = np.ones(len(c), dtype=bool)
    keep[idx] = False
    rest = np.flatnonzero(keep)
    origin = np.concatenate([rest, idx, idx])
    return (np.concatenate([c[rest], c1, c2]), np.concatenate([G[rest], half, half]),
            origin)


def propagate(net: ReluNetwork, n_q: int, m: int, tables: AutomatonTables, lo: np.ndarray,
              hi: np.ndarray, state: np.ndarray, limit: np.ndarray, cover: Callable, *,
              dt: float, integrator: str, bounds, order: int = 20,
              split_width=(0.5, 0.5, 0.5), max_unstable: int = 16, max_pieces: int = 64,
              max_steps: int = 200, max_extent: float = 2.0, deadline: float = np.inf,
              chunk: int = 1000) -> Propagation:
    """Prove that every state of the boxes [lo, hi] (N, 3), in product states ``state``
    (N,), enters the accepting sink within ``limit`` (N,) steps (module docstring, items 3
    and 4).

    ``cover(hlo, hhi, state)`` → (P,) the step bound of the certified sets whose union holds
    each box at that state (∞ where none does). A piece is split when its hull is wider than
    ``split_width`` (x, y, θ), or when more than ``max_unstable`` hidden ReLUs are unstable
    on it and it is wider than an eighth of ``split_width``; a set is given up with more
    than ``max_pieces`` pieces, a piece wider than ``max_extent``, or pieces still open after
    ``max_steps`` steps or at ``deadline`` (``time.perf_counter()``, looked at before each
    step and between chunks of a step; the sets already proved keep their proof)."""
    n = len(lo)
    scale = np.asarray(split_width, dtype=float)
    limit = np.asarray(limit, dtype=float)
    c, G = box_zonotope(np.asarray(lo, float), np.asarray(hi, float), order + 3)
    slot = np.asarray(state, dtype=np.int64).copy()
    owner = np.arange(n)
    dead = np.zeros(n, dtype=bool)
    reason = np.zeros(n, dtype=np.int64)
    sink = np.zeros(n, dtype=np.int64)
    land = np.zeros(n)
    landed = np.zeros(n, dtype=np.int64)
    peak = np.ones(n, dtype=np.int64)
    splits = 0
    for _ in range(16):         # the set at step 0 is split like any other (item 3)
        lo0, hi0 = hull(c, G)
        need = np.flatnonzero(((hi0 - lo0) / scale).max(axis=1) > 1)
        if not len(need) or len(c) + len(need) > max_pieces * n:
            break
        c, G, origin = _split(c, G, need, scale)
        slot, owner = slot[origin], owner[origin]
        splits += len(need)

    def give_up(own: np.ndarray, why: int) -> None:
        own = np.unique(own[~dead[own]])
        dead[own] = True
        reason[own] = why

    for j in range(int(max_steps) + 1):
        keep = ~dead[owner]
        c, G, slot, owner = c[keep], G[keep], slot[keep], owner[keep]
        if j >= 1 and len(c):
            k = cover(*hull(c, G), slot)
            done = np.isfinite(k) & (j + k <= limit[owner])
            if done.any():
                np.maximum.at(land, owner[done], j + k[done])
                np.add.at(landed, owner[done], 1)
                c, G, slot, owner = c[~done], G[~done], slot[~done], owner[~done]
        if not len(c):
            break
        if j == max_steps:
            give_up(owner, _STEPS)
            break
        if time.perf_counter() > deadline:
            give_up(owner, _BUDGET)
            break
        before = dead.copy()
        piece, tgt = _branches(tables, c, G, slot, owner, dead, sink, j)
        reason[dead & ~before] = _TRAP
        give_up(np.flatnonzero(sink > limit), _LIMIT)
        late = owner[piece][j + 2 > limit[owner[piece]]]   # would close after the limit
        give_up(late, _LIMIT)
        go = ~dead[owner[piece]]
        piece, tgt = piece[go], tgt[go]
        if not len(piece):
            break
        s = tables.state_of_slot(slot[piece])
        fixed = _fixed_part(tables.q_of[s], tables.v_of[s], n_q, m)
        cs, gs, us = [], [], []
        cut = False
        for a in range(0, len(piece), chunk):
            if a and time.perf_counter() > deadline:   # within a step too (issue 27 item 5)
                cut = True
                break
            b = slice(a, a + chunk)
            unstable: list = []
            c2, g2 = closed_loop_zonotope(net, fixed[b], c[piece[b]], G[piece[b]],
                                          order=order, dt=dt, integrator=integrator,
                                          bounds=bounds, unstable=unstable)
            cs.append(c2)
            gs.append(g2)
            us.append(np.sum(unstable, axis=0) if unstable else np.zeros(len(c2)))
        if cut:             # the sets whose every piece closed before the cut keep their proof
            give_up(owner[piece], _BUDGET)
            break
        c, G, u = np.concatenate(cs), np.concatenate(gs), np.concatenate(us)
        slot, owner = tgt, owner[piece]
        hlo, hhi = hull(c, G)
        wide = ((hhi - hlo) > max_extent).any(axis=1)
        give_up(owner[wide], _WIDE)
        rel = ((hhi - hlo) / scale).max(axis=1)
        need = np.flatnonzero(~dead[owner] & ((rel > 1) | ((u > max_unstable) & (rel > 0.125))))
        if len(need):
            c, G, origin = _split(c, G, need, scale)
            slot, owner = slot[origin], owner[origin]
            splits += len(need)
        count = np.bincount(owner, minlength=n)
        peak = np.maximum(peak, count)
        give_up(np.flatnonzero(count > max_pieces), _PIECES)
    proved = ~dead
    steps = np.where(proved, np.maximum(sink, land), np.inf)
    return Propagation(proved, steps, reason, landed, peak, splits)


def certifiable_states(tables: AutomatonTables) -> np.ndarray:
    """The product states a region certificate is about: neither trap nor accepting sink,
    with V full (the states ``ProductEnv`` starts in; for the paper's co-safety formulas
    these are all of them)."""
    s = np.arange(tables.n_s)
    full = tables.v_of.max()
    return s[~tables.trap[:tables.n_s] & ~tables.sink[:tables.n_s] & (tables.v_of == full)]


def time_to_accept(controller, task, states: np.ndarray, q: np.ndarray, horizon: int,
                   deadline: float = np.inf) -> np.ndarray:
    """(n,) the step at which the closed loop from ``states`` (n, 3) in automaton state q
    (n,), V full, enters the accepting sink (∞: a trap, or not within ``horizon`` − 1
    steps; NaN: still open when ``time.perf_counter()`` passed ``deadline``)."""
    from ltlcert.envs.product_env import ProductEnv

    tables = AutomatonTables.from_task(task)
    sink_q = np.zeros(task.ldba.n_states, dtype=bool)
    sink_q[tables.q_of[np.flatnonzero(tables.sink[:tables.n_s])]] = True
    n = len(states)
    out = np.full(n, np.inf)
    if not n:
        return out
    env = ProductEnv(task, n, q_init="fixed", max_steps=horizon, auto_reset=False)
    obs = env.reset(states=np.asarray(states, float), q=np.asarray(q, dtype=np.int64))
    open_ = ~sink_q[env.q]
    out[~open_] = 0.0
    for t in range(horizon - 1):
        if not open_.any():
            break
        if time.perf_counter() > deadline:
            out[open_] = np.nan
            break
        a = controller.actions(obs, env.state, env.q, env.v)
        obs, _, _, _, info = env.step(np.asarray(a, dtype=np.float64))
        trap = np.asarray(info["trap"], dtype=bool)
        open_ &= ~trap
        hit = open_ & sink_q[env.q]
        out[hit] = t + 1
        open_ &= ~hit
    return out


def _partition_cover(part: Partition, steps: np.ndarray, col_of: np.ndarray, cell: np.ndarray,
                     max_cells: float = 6.0) -> Callable:
    """``cover`` over the certified leaves: a hull is held when every leaf it meets is
    certified at its state (the leaves tile X); k is their largest step bound. Hulls wider
    than ``max_cells`` base cells are not looked up (they would meet too many leaves)."""

    def cover(lo, hi, state):
        k = np.full(len(lo), np.inf)
        small = np.flatnonzero((((hi - lo) / cell) <= max_cells).all(axis=1))
        if not len(small):
            return k
        box, leaf = part.meets(lo[small], hi[small])
        col = col_of[state[small][box]]
        val = np.where(col >= 0, steps[leaf, np.maximum(col, 0)], np.inf)
        worst = np.full(len(small), -np.inf)
        np.maximum.at(worst, box, val)
        seen = np.bincount(box, minlength=len(small)) > 0
        k[small] = np.where(seen, worst, np.inf)
        return k
    return cover


def _simulate_tiles(controller, task, tables, lo, hi, states, horizon, samples, rng,
                    deadline: float = np.inf, chunk: int = 2000):
    """(L, S) largest simulated time to the sink over the points of each box [lo, hi]
    (its centre and ``samples`` − 1 uniform ones; ∞: one fails; NaN: not simulated before
    ``deadline``), and (L, S) whether some point succeeded. Boxes are simulated ``chunk``
    at a time, so that a deadline leaves the boxes simulated before it decided."""
    n = len(lo)
    pts = np.concatenate([0.5 * (lo + hi)[:, None],
                          rng.uniform(lo[:, None], hi[:, None], (n, max(samples - 1, 0), 3))],
                         axis=1)
    flat = pts.reshape(n, -1, 3).copy()
    flat[..., 2] = np.where(flat[..., 2] >= np.pi, flat[..., 2] - 2 * np.pi, flat[..., 2])
    worst = np.full((n, len(states)), np.nan)
    some = np.zeros((n, len(states)), dtype=bool)
    for a in range(0, n, chunk):
        b = slice(a, min(a + chunk, n))
        p = flat[b].reshape(-1, 3)
        for j, s in enumerate(states):
            if time.perf_counter() > deadline:
                return worst, some
            t = time_to_accept(controller, task, p, np.full(len(p), tables.q_of[s]), horizon,
                               deadline).reshape(b.stop - a, -1)
            # NaN (a point still open at the deadline) makes the box's worst NaN: undecided
            worst[b, j] = np.where(np.isnan(t).any(axis=1), np.nan, t.max(axis=1))
            some[b, j] = np.isfinite(t).any(axis=1)
    return worst, some


def certify_regions(controller, task, *, grid: tuple[int, int, int] = (20, 20, 16),
                    horizon: int = 600, budget: float = 600.0, deadline: float | None = None,
                    order: int = 20, split_width=(0.5, 0.5, 0.5), max_unstable: int = 16,
                    max_pieces: int = 64, max_steps: int = 200, max_extent: float = 2.0,
                    samples: int = 4, refine: int = 1, batch_steps: int = 4,
                    max_batch: int = 400, passes: int = 2, seed: int = 0,
                    within: tuple | None = None,
                    progress: Callable[[dict], None] | None = None) -> Certificate:
    """Certify tiles of ``grid`` for every :func:`certifiable_states` state (module
    docstring). ``budget`` seconds (or the absolute ``deadline``, ``time.perf_counter()``)
    bound the whole call, the simulation of the tiles included: tiles not simulated by then
    stay unknown (``pairs_not_simulated``), and what is proved when it runs out is kept. ``passes``: rounds over the
    pairs not yet proved (a later round can land in tiles proved after the first try).
    ``within`` = (lo, hi) (3,) each: only the tiles whose centre lies in that box are
    certified (the others stay unknown; the volumes are still over all of X)."""
    t0 = time.perf_counter()
    deadline = t0 + budget if deadline is None else float(deadline)
    net = getattr(controller, "net", None)
    if not isinstance(net, ReluNetwork):
        raise ConfigError("the region engine needs a network policy (PolicyController)")
    from ltlcert.verify.tubes import co_safety_tables

    tables = co_safety_tables(task, horizon, "region certificates")
    bounds = task.workspace.bounds.as_tuple()
    live = np.flatnonzero(~tables.trap[:tables.n_s] & ~tables.sink[:tables.n_s])
    states = certifiable_states(tables)
    if tables.initial not in states:
        raise ConfigError("the initial automaton state is a trap or an accepting sink: "
                          "nothing to certify")
    col_of = np.full(tables.n_s, -1)
    col_of[live] = np.arange(len(live))
    rng = np.random.default_rng(seed)
    part = Partition.grid(bounds, grid)
    sim = (controller, task, tables)
    worst, some = _simulate_tiles(*sim, part.lo, part.hi, states, horizon, samples, rng,
                                  deadline)
    for _ in range(int(refine)):
        mixed = np.flatnonzero((np.isinf(worst) & some).any(axis=1))
        if not len(mixed) or time.perf_counter() > deadline:
            break
        part, origin = part.split(mixed)
        kept, new = origin[origin >= 0], np.flatnonzero(origin < 0)
        w2, s2 = _simulate_tiles(*sim, part.lo[new], part.hi[new], states, horizon,
                                 samples, rng, deadline)
        worst, some = np.concatenate([worst[kept], w2]), np.concatenate([some[kept], s2])
    L = part.n_leaves
    steps = np.full((L, len(live)), np.inf)
    refuted = np.zeros((L, len(live)), dtype=bool)
    refuted[:, col_of[states]] = np.isinf(worst)
    if within is not None:
        centre = 0.5 * (part.lo + part.hi)
        outside = ~((centre >= np.asarray(within[0])) & (centre <= np.asarray(within[1]))
                    ).all(axis=1)
        worst[outside] = np.inf
        refuted[outside] = False
    unsimulated = int(np.isnan(worst).sum())        # the deadline came first: unknown
    leaf, j = np.nonzero(np.isfinite(worst))
    order_ = np.argsort(worst[leaf, j], kind="stable")
    pair_leaf, pair_state, pair_t = leaf[order_], states[j[order_]], worst[leaf, j][order_]
    reason = np.full(len(pair_leaf), -1)
    dyn = {"dt": task.dt, "integrator": task.integrator, "bounds": bounds, "order": int(order),
           "split_width": split_width, "max_unstable": int(max_unstable),
           "max_pieces": int(max_pieces), "max_steps": int(max_steps),
           "max_extent": float(max_extent)}
    cover = _partition_cover(part, steps, col_of, part.cell_size)
    history: list[dict] = []
    stats = {"splits": 0, "landed": 0}
    for p in range(int(passes)):
        todo = np.flatnonzero((reason != 0) & (reason != _TRAP) & (reason != _LIMIT))
        if not len(todo) or time.perf_counter() > deadline:
            break
        new = 0
        a = 0
        while a < len(todo) and time.perf_counter() <= deadline:
            t_first = pair_t[todo[a]]
            b = a + 1
            while b < len(todo) and b - a < max_batch and pair_t[todo[b]] < t_first + batch_steps:
                b += 1
            ids = todo[a:b]
            a = b
            lv = pair_leaf[ids]
            res = propagate(net, controller.n_q, controller.m, tables, part.lo[lv],
                            part.hi[lv], pair_state[ids], np.full(len(ids), horizon - 1),
                            cover, deadline=deadline, **dyn)
            steps[lv[res.proved], col_of[pair_state[ids][res.proved]]] = res.steps[res.proved]
            reason[ids] = res.reason
            new += int(res.proved.sum())
            stats["splits"] += res.splits
            stats["landed"] += int(res.landed.sum())
            entry = {"pass": p, "tried": int(len(ids)), "proved": int(res.proved.sum()),
                     "certified_pairs": int(np.isfinite(steps).sum()),
                     "seconds": time.perf_counter() - t0}
            history.append(entry)
            if progress is not None:
                progress(entry)
        if not new:
            break
    regions = [task.workspace.regions[r].as_tuple() for r in task.workspace.regions]
    cert = Certificate(part, tables, live, steps, refuted, horizon, history=history,
                       regions=regions)
    tried = reason >= 0
    cert.settings = {"engine": "regions", "grid": list(grid), "horizon": int(horizon),
                     "budget": float(budget), **{k: v for k, v in dyn.items()
                                                 if k not in ("bounds",)},
                     "split_width": [float(w) for w in split_width],
                     "samples": int(samples), "refine": int(refine),
                     "batch_steps": int(batch_steps), "passes": int(passes), "seed": int(seed),
                     "within": None if within is None else [list(map(float, w))
                                                            for w in within],
                     "states": [int(s) for s in states], "leaves": int(L),
                     "pairs": int(len(pair_leaf) + refuted.sum() + unsimulated),
                     "pairs_not_simulated": unsimulated,
                     "pairs_refuted_in_simulation": int(refuted.sum()),
                     "pairs_tried": int(tried.sum()),
                     "pairs_not_tried": int((~tried).sum()),
                     "not_proved": {REASONS[r]: int((reason == r).sum())
                                    for r in range(1, len(REASONS))},
                     "splits": stats["splits"], "pieces_landed": stats["landed"],
                     "seconds": time.perf_counter() - t0}
    return cert


def certified_sets(cert: Certificate) -> list[dict]:
    """Every certified (tile, state) of a region certificate as a JSON-ready record: the
    box, the product state (its q and V) and k, the proved bound on the steps to the
    accepting sink."""
    t = cert.tables
    leaf, col = np.nonzero(cert.certified)
    out = []
    for i, j in zip(leaf.tolist(), col.tolist()):
        s = int(cert.live[j])
        out.append({"lo": cert.partition.lo[i].tolist(), "hi": cert.partition.hi[i].tolist(),
                    "state": s, "q": int(t.q_of[s]), "v": int(t.v_of[s]),
                    "steps": int(cert.steps[i, j])})
    return out


def satisfiable_cells(cfg, task, grid=(40, 40, 24), deadline: float = np.inf
                      ) -> tuple[Partition, np.ndarray | None]:
    """The cells of the grid abstraction (``ltlcert.certify.paper.config_instance``, the
    crossval grid) and (cells, n_q) whether Pmax > 0 at (cell, q, V full) of the unpruned
    product, so for every automaton state: the set the abstraction says is satisfiable. With a finite ``deadline`` (``time.perf_counter()``)
    it is computed in a forked process that is ended at the deadline; then the mask is
    None (not computed within the budget)."""
    b = task.workspace.bounds
    part = Partition.grid((b.xmin, b.xmax, b.ymin, b.ymax), grid)
    if not np.isfinite(deadline):
        return part, _satisfiable_mask(cfg, task, grid)
    import multiprocessing as mp

    left = deadline - time.perf_counter()
    if left <= 0:
        return part, None
    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_send_mask, args=(send, cfg, task, grid), daemon=True)
    proc.start()
    send.close()
    try:
        mask = recv.recv() if recv.poll(max(left, 0.0)) else None
    except EOFError:        # the child died without an answer
        mask = None
    finally:
        if proc.is_alive():
            proc.kill()
        proc.join()
        recv.close()
    if isinstance(mask, BaseException):
        raise mask
    return part, mask


def _send_mask(conn, cfg, task, grid) -> None:
    try:
        conn.send(_satisfiable_mask(cfg, task, grid))
    except BaseException as err:  # noqa: BLE001  (handed to the parent, raised there)
        conn.send(err)
    finally:
        conn.close()


def _satisfiable_mask(cfg, task, grid) -> np.ndarray:
    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.audit import _pmax_values
    from ltlcert.certify.paper import config_instance

    b = task.workspace.bounds
    # unpruned: an automaton state that no run from (cell, q₀) reaches in the abstraction
    # (example 3 case 2's q2) still gets its own Pmax, the denominator of its volumes
    inst, ab = config_instance(cfg, Grid(*grid, bounds=(b.xmin, b.xmax, b.ymin, b.ymax)),
                               task=task, prune=False)
    pmax = _pmax_values(inst.prod)
    cells = np.arange(int(np.prod(grid)))
    n_q = task.ldba.n_states
    sat = np.zeros((len(cells), n_q), dtype=bool)
    for q in range(n_q):
        x = inst.prod.index(cells, np.full(len(cells), q), None)
        sat[:, q] = (x >= 0) & (pmax[np.maximum(x, 0)] > 0)
    return sat


def region_volumes(cert: Certificate, cells: Partition | None = None,
                   sat: np.ndarray | None = None) -> list[dict]:
    """Per certified-about state: free volume (x, y outside every region, all θ), certified
    volume, and with the abstraction's satisfiable cells, the satisfiable volume and the
    certified share of it (certified ∩ satisfiable / satisfiable)."""
    p, t = cert.partition, cert.tables
    vol = free_area(p.lo, p.hi, cert.regions) * (p.hi[:, 2] - p.lo[:, 2])
    out = []
    for s in cert.settings.get("states", [t.initial]):
        col = cert._column(s)
        row = {"state": int(s), "q": int(t.q_of[s]), "v": int(t.v_of[s]),
               "free_volume": float(vol.sum()),
               "certified_volume": float(vol[cert.certified[:, col]].sum()),
               "refuted_volume": float(vol[cert.refuted[:, col]].sum())}
        row["certified_of_free"] = row["certified_volume"] / row["free_volume"]
        if cells is not None and sat is not None:
            q = int(t.q_of[s])
            cvol = free_area(cells.lo, cells.hi, cert.regions) * (cells.hi[:, 2] - cells.lo[:, 2])
            row["satisfiable_volume"] = float(cvol[sat[:, q]].sum())
            good = np.flatnonzero(cert.certified[:, col])
            box, cell = cells.meets(p.lo[good], p.hi[good])
            ilo = np.maximum(p.lo[good][box], cells.lo[cell])
            ihi = np.minimum(p.hi[good][box], cells.hi[cell])
            iv = free_area(ilo, ihi, cert.regions) * np.clip(ihi[:, 2] - ilo[:, 2], 0, None)
            inside = float(iv[sat[cell, q]].sum())
            row["certified_in_satisfiable_volume"] = inside
            row["certified_of_satisfiable"] = (inside / row["satisfiable_volume"]
                                               if row["satisfiable_volume"] else None)
        out.append(row)
    return out


def plot_regions(cert: Certificate, task, path, bands: int = 8, pixels: int = 100):
    """One map per (state, heading band): the share of the band's θ-width certified at each
    (x, y) (green), refuted in simulation (red), else unknown (grey)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    from ltlcert.certify.plots import save_figure

    p, t = cert.partition, cert.tables
    xmin, xmax, ymin, ymax = p.bounds
    states = cert.settings.get("states", [t.initial])
    edges = np.linspace(-np.pi, np.pi, bands + 1)
    fig, axes = plt.subplots(len(states), bands, figsize=(2.3 * bands, 2.5 * len(states)),
                             squeeze=False)
    px = ((p.lo[:, 0] - xmin) / (xmax - xmin) * pixels).round().astype(int)
    qx = ((p.hi[:, 0] - xmin) / (xmax - xmin) * pixels).round().astype(int)
    py = ((p.lo[:, 1] - ymin) / (ymax - ymin) * pixels).round().astype(int)
    qy = ((p.hi[:, 1] - ymin) / (ymax - ymin) * pixels).round().astype(int)
    for r, s in enumerate(states):
        col = cert._column(s)
        for b in range(bands):
            over = np.clip(np.minimum(p.hi[:, 2], edges[b + 1]) - np.maximum(p.lo[:, 2], edges[b]),
                           0, None) / (edges[b + 1] - edges[b])
            img = np.zeros((pixels, pixels, 3))
            good = np.zeros((pixels, pixels))
            bad = np.zeros((pixels, pixels))
            for i in np.flatnonzero(over > 0):
                if cert.certified[i, col]:
                    good[px[i]:qx[i], py[i]:qy[i]] += over[i]
                elif cert.refuted[i, col]:
                    bad[px[i]:qx[i], py[i]:qy[i]] += over[i]
            grey = np.clip(1 - good - bad, 0, 1)
            img[..., 0] = 0.84 * bad + 0.8 * grey + 0.17 * good
            img[..., 1] = 0.15 * bad + 0.8 * grey + 0.63 * good
            img[..., 2] = 0.16 * bad + 0.8 * grey + 0.17 * good
            ax = axes[r, b]
            ax.imshow(np.transpose(img, (1, 0, 2)), origin="lower",
                      extent=(xmin, xmax, ymin, ymax))
            for name, reg in task.workspace.regions.items():
                ax.add_patch(Rectangle((reg.xmin, reg.ymin), reg.xmax - reg.xmin,
                                       reg.ymax - reg.ymin, fill=False, lw=1, ec="k"))
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"q{int(t.q_of[s])}, θ ∈ [{edges[b] / np.pi:+.2f}π, "
                         f"{edges[b + 1] / np.pi:+.2f}π]", fontsize=7)
    fig.suptitle("certified (green) / refuted in simulation (red) / unknown (grey): share "
                 "of each heading band", fontsize=9)
    return save_figure(fig, path)
