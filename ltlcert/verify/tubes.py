"""Reach tubes: certify start boxes by bounded forward reachability of the closed loop.

The abstraction of :mod:`~ltlcert.verify.abstraction` re-grids the reachable set after every
``hold`` steps and so adds up to a cell of spread per transition; for a steep (bang-bang)
policy that spread never shrinks back and nothing is certified. A *tube* instead follows the
reachable set of one start box for the whole horizon as a **union of small boxes**, never
merged onto a grid (the approach of closed-loop reachability tools such as POLAR, NNV and
CORA, with interval boxes and splitting in place of Taylor models and zonotopes):

1. the start box (an owner) is cut into pieces no wider than ``max_width`` and put in the
   product state (q₀, V full);
2. at each step t, for every piece (box R, product state s) and every letter σ that R can
   carry (:func:`~ltlcert.verify.abstraction.box_letters`): a trap in δ(s, σ) fails the
   owner; the accepting sink ends that branch (its states succeed: the sink loops on every
   letter and is accepting); otherwise the part of R labelled σ
   (:func:`~ltlcert.verify.abstraction.letter_box`) is stepped under the controller bounded
   at (q, V) of s — the mean-value successor box of
   :mod:`~ltlcert.verify.successors` — and continues in δ(s, σ);
3. successor boxes wider than ``max_width`` are cut into equal pieces (so the mean-value form
   stays tight), and the pieces of one (owner, state) that overlap heavily are re-tiled
   (:func:`retile`); an owner with more than ``max_boxes`` pieces at once, or whose piece
   widens past ``blowup`` × ``max_width`` in one step, is given up;
4. an owner is **certified** when every branch has entered the accepting sink by step H − 2
   (so the sink's accepting loop is taken by step H − 1: the evaluation's success criterion,
   ``ltlcert.rl.evaluate.success_criterion``) without a trap.

Soundness: by induction on t, every state reachable at step t from the owner box in the
automaton state of a branch lies in one of that branch's pieces — letters and actions are
over-approximated, each successor box contains every successor of its piece under every
action the bound allows, and cutting a box into pieces covers it exactly (adjacent pieces
share a boundary value). The argument is the same as the abstraction's, for one transition
of H − 1 steps with the hull replaced by a union.

Owners whose tube fails are halved along their widest dimension and tried again while the
budget lasts (``depth`` ≤ ``max_depth``); owners whose centre fails in simulation are never
refined (no certificate can hold for them). Work is ordered so that the boxes holding
evaluation starts come first. The result is a :class:`~ltlcert.verify.refine.Certificate`
over the owners, for the initial product state (q₀, V full) only — the state every evaluation
starts in.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from ltlcert.errors import ConfigError
from ltlcert.verify.abstraction import AutomatonTables, _step, box_letters, letter_box
from ltlcert.verify.partition import Partition
from ltlcert.verify.refine import Certificate, _refute, free_area
from ltlcert.verify.zonotopes import zonotope_outcomes

__all__ = ["tube_outcomes", "certify_tubes", "split_wide", "retile", "SET_KINDS"]

#: How a tube holds its reachable set: a union of boxes, or one zonotope per branch.
SET_KINDS = ("boxes", "zonotopes")


def split_wide(lo: np.ndarray, hi: np.ndarray, width: np.ndarray, *tags: np.ndarray,
               max_pieces: int = 8) -> tuple[np.ndarray, ...]:
    """Cut every box wider than ``width`` (3,) along a dimension into ⌈w / width⌉ equal
    pieces (at most ``max_pieces`` per dimension and call). The pieces cover the box exactly:
    a cut's value is computed once and shared by both sides. ``tags`` (per-box arrays) are
    repeated alongside. Returns (lo, hi, *tags)."""
    for d in range(lo.shape[1]):
        w = hi[:, d] - lo[:, d]
        n = np.clip(np.ceil(w / width[d]), 1, max_pieces).astype(np.int64)
        if (n == 1).all():
            continue
        idx = np.repeat(np.arange(len(lo)), n)
        k = np.arange(len(idx)) - np.repeat(np.cumsum(n) - n, n)
        nk = n[idx]
        cuts_lo = lo[idx, d] + w[idx] * (k / nk)
        cuts_hi = np.where(k + 1 == nk, hi[idx, d], lo[idx, d] + w[idx] * ((k + 1) / nk))
        lo, hi = lo[idx], hi[idx]
        lo[:, d], hi[:, d] = cuts_lo, cuts_hi
        tags = tuple(t[idx] for t in tags)
    return (lo, hi, *tags)


def retile(lo: np.ndarray, hi: np.ndarray, slot: np.ndarray, owner: np.ndarray,
           width: np.ndarray) -> tuple[np.ndarray, ...]:
    """Where the pieces of one (owner, slot) overlap so much that tiling their hull with
    boxes of ``width`` takes no more boxes than there are pieces, replace them by that
    tiling: the hull contains the union, so this is sound, and it stops overlapping
    successor boxes from multiplying at every step (the reason a tube's box count would
    otherwise grow exponentially while its extent does not)."""
    if not len(lo):
        return lo, hi, slot, owner
    key = owner * (int(slot.max()) + 1) + slot
    groups, inv = np.unique(key, return_inverse=True)
    g = len(groups)
    hlo = np.full((g, lo.shape[1]), np.inf)
    hhi = np.full((g, lo.shape[1]), -np.inf)
    np.minimum.at(hlo, inv, lo)
    np.maximum.at(hhi, inv, hi)
    count = np.bincount(inv, minlength=g)
    tiles = np.ceil(np.maximum(hhi - hlo, 0) / width).clip(1).prod(axis=1)
    merge = (count > 1) & (tiles <= count)
    if not merge.any():
        return lo, hi, slot, owner
    first = np.zeros(g, dtype=np.int64)
    first[inv[::-1]] = np.arange(len(inv))[::-1]
    mg = np.flatnonzero(merge)
    tlo, thi, tslot, town = split_wide(hlo[mg], hhi[mg], width, slot[first[mg]],
                                       owner[first[mg]], max_pieces=1 << 20)
    rest = ~merge[inv]
    return (np.concatenate([lo[rest], tlo]), np.concatenate([hi[rest], thi]),
            np.concatenate([slot[rest], tslot]), np.concatenate([owner[rest], town]))


def tube_outcomes(controller, tables: AutomatonTables, lo: np.ndarray, hi: np.ndarray,
                  horizon: int, *, dt: float, integrator: str, bounds,
                  max_width: np.ndarray, max_boxes: int = 400, chunk: int = 20000,
                  trace: Callable | None = None, deadline: float = np.inf,
                  blowup: float = 4.0) -> tuple[np.ndarray, np.ndarray, bool]:
    """Follow the tubes of N owner boxes (module docstring) from (q₀, V full).

    An owner is given up when it holds more than ``max_boxes`` pieces, or when one step
    widens a piece past ``blowup`` × ``max_width`` in some dimension.

    ``trace(j, lo, hi, slot, owner)``, if given, sees the pieces of the live owners at every
    step j before the letters are read (the soundness tests check them against simulation).

    Returns
    -------
    certified : (N,) bool — every state of the owner box succeeds within ``horizon``.
    steps : (N,) int — the last step at which a branch entered the sink (certified owners),
        or the step at which the owner was given up / failed.
    finished : False if ``time.perf_counter()`` passed ``deadline`` first; then only the
        owners whose every branch had already closed in the accepting sink are certified
        (their proof is complete), and the rest count as not tried.
    """
    n = len(lo)
    max_width = np.asarray(max_width, dtype=float)
    dead = np.zeros(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    blo, bhi, owner = split_wide(np.asarray(lo, float), np.asarray(hi, float), max_width,
                                 np.arange(n), max_pieces=64)
    slot = np.full(len(blo), tables.initial, dtype=np.int64)
    dead |= np.bincount(owner, minlength=n) > max_boxes
    for j in range(int(horizon) - 1):
        keep = ~dead[owner]
        blo, bhi, slot, owner = blo[keep], bhi[keep], slot[keep], owner[keep]
        if time.perf_counter() > deadline:      # owners already closed keep their proof
            return ~dead & (np.bincount(owner, minlength=n) == 0), steps, False
        if not len(blo):
            break
        if trace is not None:
            trace(j, blo, bhi, slot, owner)
        parts = _letter_parts(tables, blo, bhi, slot, owner, dead, steps, j)
        plo, phi, cur, tgt, own = parts
        live = ~dead[own]
        plo, phi, cur, tgt, own = plo[live], phi[live], cur[live], tgt[live], own[live]
        if j == horizon - 2:            # a branch still open at the last step fails
            dead[own] = True
            steps[own] = j + 1
            break
        s = tables.state_of_slot(cur)
        nlo, nhi = [], []
        for a in range(0, len(plo), chunk):
            b = slice(a, a + chunk)
            out = _step(controller, plo[b], phi[b], tables.q_of[s[b]], tables.v_of[s[b]],
                        dt=dt, integrator=integrator, bounds=bounds)
            nlo.append(out[0])
            nhi.append(out[1])
        blo = np.concatenate(nlo) if nlo else plo
        bhi = np.concatenate(nhi) if nhi else phi
        # one step that widens a piece past blowup × max_width is an explosion (a steep
        # switch of the controller inside the piece): its owner would only multiply pieces
        burst = own[((bhi - blo) > blowup * max_width).any(axis=1)]
        steps[burst[~dead[burst]]] = j + 1
        dead[burst] = True
        blo, bhi, slot, owner = retile(*split_wide(blo, bhi, max_width, tgt, own),
                                       max_width)
        over = np.bincount(owner, minlength=n) > max_boxes
        steps[over & ~dead] = j + 1
        dead |= over
    return ~dead, steps, True


def _letter_parts(tables, blo, bhi, slot, owner, dead, steps, j):
    """Split every piece by the letters it can carry: traps fail their owner, the sink
    closes the branch (recorded in ``steps``), the rest is returned as (lo, hi, current
    slot, target slot, owner)."""
    can = box_letters(tables, blo, bhi)
    out = ([], [], [], [], [])
    for sigma in np.flatnonzero(tables.letters):
        sel = np.flatnonzero(can[:, sigma])
        if not len(sel):
            continue
        tgt = tables.next_slot[slot[sel], sigma]
        own = owner[sel]
        dead[own[tables.trap[tgt]]] = True
        steps[own[tables.trap[tgt]]] = j
        acc = own[tables.sink[tgt]]
        steps[acc] = np.maximum(steps[acc], j + 1)
        go = ~tables.trap[tgt] & ~tables.sink[tgt]
        if not go.any():
            continue
        sel, tgt, own = sel[go], tgt[go], own[go]
        rlo, rhi = letter_box(tables, blo[sel], bhi[sel], int(sigma))
        for lst, arr in zip(out, (rlo, rhi, slot[sel], tgt, own)):
            lst.append(arr)
    if not out[0]:
        z = np.zeros((0, 3))
        e = np.zeros(0, dtype=np.int64)
        return z, z.copy(), e, e.copy(), e.copy()
    return tuple(np.concatenate(lst) for lst in out)


def co_safety_tables(task, horizon: int, engine: str) -> AutomatonTables:
    """The task's automaton tables, for an engine that needs an accepting sink (co-safety)
    and a horizon ≥ 2 (ConfigError naming ``engine`` otherwise)."""
    if horizon < 2:
        raise ConfigError(f"need horizon ≥ 2, got {horizon}")
    tables = AutomatonTables.from_task(task)
    if tables.buchi:
        raise ConfigError(f"{engine} certify co-safety formulas (an accepting sink); use "
                          "--engine abstraction for recurrence")
    return tables


def certify_tubes(controller, task, *, grid: tuple[int, int, int] = (40, 40, 24),
                  horizon: int = 600, budget: float = 600.0, max_width=(0.05, 0.05, 0.05),
                  max_boxes: int = 1000, max_depth: int = 12, batch: int = 250,
                  priority: np.ndarray | None = None, start_width=(0.04, 0.04, 0.04),
                  max_rounds: int | None = None, rest: bool = True,
                  sets: str = "boxes", order: int = 20,
                  progress: Callable[[dict], None] | None = None) -> Certificate:
    """Certify ``controller`` on ``task``'s car by reach tubes (module docstring).

    Work is done in two phases while the budget lasts:

    1. the owners holding a ``priority`` state (the evaluation starts) are first halved,
       without following them, until none is wider than ``start_width`` (a tube from a
       whole base cell of a steep policy fails in a few steps, and following every
       intermediate size would cost a tube each); then they are followed and,
       where their tube fails and their centre succeeds in simulation, halved (widest
       dimension first) and followed again, up to ``max_depth`` halvings;
    2. the other owners are followed once each, largest first (their certified volume is
       what the budget allows; the rest is reported as not tried).

    Parameters
    ----------
    grid : (nx, ny, nt) owner boxes before refinement.
    horizon : H — certified starts reach acceptance within H − 1 steps.
    budget : seconds; a batch of owners starts only while time is left.
    max_width : (3,) widest piece of a tube (x, y, θ).
    max_boxes : pieces an owner's tube may hold at once before it is given up.
    max_depth : no owner is halved more than this many times, or than the halvings that
        bring a base box to ``start_width`` plus 3 where that is more (small start widths).
    batch : owners followed at once (one vectorised tube).
    priority : (n, 3) car states whose owners come first (None: phase 2 only, refining
        every failing owner).
    start_width : (3,) widest owner holding a priority state when phase 1 starts.
    max_rounds : halving rounds in phase 1 (None: the budget decides), so that tests do not
        depend on the machine's speed.
    rest : run phase 2 (with ``priority``).
    sets : "boxes" (a union of boxes, :func:`tube_outcomes`) or "zonotopes" (one zonotope
        per automaton branch, :func:`~ltlcert.verify.zonotopes.zonotope_outcomes`; network
        policies only). With zonotopes ``max_boxes`` caps the branches of a tube and
        ``max_width`` is not used.
    order : zonotopes: generators kept after each step (+ 3 for the boxed rest).
    progress : called with each batch's summary.
    """
    t0 = time.perf_counter()
    tables = co_safety_tables(task, horizon, "reach tubes")
    if sets not in SET_KINDS:
        raise ConfigError(f"unknown set kind {sets!r}; choose one of {SET_KINDS}")
    bounds = task.workspace.bounds.as_tuple()
    live = np.flatnonzero(~tables.trap[:tables.n_s] & ~tables.sink[:tables.n_s])
    if tables.initial not in live:
        raise ConfigError("the initial automaton state is a trap or an accepting sink: "
                          "nothing to certify")
    dyn = {"dt": task.dt, "integrator": task.integrator, "bounds": bounds}
    if sets == "boxes":
        dyn.update(max_width=np.asarray(max_width, dtype=float), max_boxes=int(max_boxes))
    else:
        dyn.update(order=int(order), max_pieces=int(max_boxes))
    st = _TubeState(controller, task, tables, live, Partition.grid(bounds, grid), horizon,
                    sets, dyn, t0, progress)
    pri = np.zeros((0, 3)) if priority is None else np.asarray(priority, dtype=float)
    if len(pri):
        base = (np.asarray(bounds[1::2]) - np.asarray(bounds[::2])).tolist() + [2 * np.pi]
        need = np.ceil(np.log2(np.asarray(base) / np.asarray(grid) /
                               np.asarray(start_width, dtype=float))).clip(0).sum()
        max_depth = max(int(max_depth), int(need) + 3)
        st.refine_to(pri, np.asarray(start_width, dtype=float), max_depth)
    rounds = 0
    while time.perf_counter() - t0 < budget:
        todo = np.flatnonzero(~st.tried & ~st.refuted & (st.hits(pri) > 0 if len(pri)
                                                          else True))
        if not len(todo):
            break
        st.follow(todo[np.argsort(-st.hits(pri)[todo], kind="stable")], batch, budget, rounds)
        fail = st.tried & ~np.isfinite(st.steps) & ~st.refuted & (st.depth < max_depth)
        if len(pri):
            fail &= st.hits(pri) > 0
        if not fail.any() or (max_rounds is not None and rounds >= max_rounds):
            break
        rounds += 1
        st.split(np.flatnonzero(fail))
    if len(pri) and rest:   # phase 2: the rest of the workspace, largest owners first
        todo = np.flatnonzero(~st.tried & ~st.refuted)
        st.follow(todo[np.argsort(-st.part.volume()[todo], kind="stable")], batch, budget,
                  rounds)
    cert = st.certificate()
    cert.settings = {"engine": "tubes" if sets == "boxes" else "zonotopes",
                     "sets": sets, "grid": list(grid), "horizon": horizon,
                     "budget": budget, "max_width": [float(w) for w in max_width],
                     "max_boxes": int(max_boxes), "max_depth": max_depth,
                     "start_width": [float(w) for w in start_width],
                     **({"order": int(order)} if sets == "zonotopes" else {}),
                     "integrator": task.integrator, "dt": task.dt,
                     "mode": "co-safety (reach tubes)", "tubes_followed": st.followed,
                     "owners_tried": int(st.tried.sum()),
                     "owners_not_tried": int((~st.tried & ~st.refuted).sum()),
                     "seconds": time.perf_counter() - t0}
    return cert


class _TubeState:
    """The owners (a refined partition) and what is known of each: tried, certified (finite
    ``steps``), refuted by simulating its centre, halvings so far."""

    def __init__(self, controller, task, tables, live, part, horizon, sets, dyn, t0,
                 progress):
        self.controller, self.task, self.tables, self.live = controller, task, tables, live
        self.part, self.horizon, self.sets, self.dyn, self.t0 = part, horizon, sets, dyn, t0
        self.progress, self.history = progress, []
        self.followed = 0           # tubes followed to the end, over every round
        self.col = int(np.flatnonzero(live == tables.initial)[0])
        n = part.n_leaves
        self.steps = np.full(n, np.inf)
        self.tried = np.zeros(n, dtype=bool)
        self.depth = np.zeros(n, dtype=np.int64)
        # simulated lazily, when an owner is first followed: with priority states most
        # base cells are never followed within the budget
        self.refuted = np.zeros(n, dtype=bool)
        self.unchecked = np.ones(n, dtype=bool)
        self.regions = [task.workspace.regions[a].as_tuple() for a in task.workspace.regions]

    def _refute(self, leaves: np.ndarray) -> np.ndarray:
        return _refute(self.controller, self.task, self.tables, self.part, self.live, leaves,
                       self.horizon)[:, self.col]

    def hits(self, states: np.ndarray) -> np.ndarray:
        if not len(states):
            return np.zeros(self.part.n_leaves, dtype=np.int64)
        _, leaf = self.part.locate(states)
        return np.bincount(leaf, minlength=self.part.n_leaves)

    def follow(self, owners: np.ndarray, batch: int, budget: float, rounds: int) -> None:
        """Follow ``owners`` in batches of at most ``batch`` owners and ~``batch`` · 20
        starting pieces, until the budget runs out (in a batch cut short, the owners proved
        before the cut are kept and the others count as not tried)."""
        if self.sets == "boxes":        # the pieces an owner starts as
            vol = np.prod(np.ceil((self.part.hi - self.part.lo) / self.dyn["max_width"]
                                  ).clip(1), axis=1)
            outcomes = tube_outcomes
        else:                           # zonotopes: one per owner
            vol = np.full(self.part.n_leaves, 20.0)
            outcomes = zonotope_outcomes
        a = 0
        while a < len(owners):
            if time.perf_counter() - self.t0 >= budget:
                return
            cum = np.cumsum(vol[owners[a:a + batch]])
            take = max(1, int(np.searchsorted(cum, 20 * batch, side="right")))
            ids = owners[a:a + take]
            a += take
            check = ids[self.unchecked[ids]]
            if len(check):
                self.refuted[check] = self._refute(check)
                self.unchecked[check] = False
            ids = ids[~self.refuted[ids]]
            ok, last, done = outcomes(self.controller, self.tables, self.part.lo[ids],
                                      self.part.hi[ids], self.horizon, **self.dyn,
                                      deadline=self.t0 + budget)
            if not done:        # cut by the budget: keep what was proved before the cut
                self.steps[ids[ok]] = last[ok]
                self.tried[ids[ok]] = True
                self.followed += int(ok.sum())
                self.history.append(self._entry(rounds))
                return
            self.steps[ids] = np.where(ok, last, np.inf)
            self.tried[ids] = True
            self.followed += len(ids)
            self.history.append(self._entry(rounds))
            if self.progress is not None:
                self.progress(self.history[-1])

    def refine_to(self, states: np.ndarray, width: np.ndarray, max_depth: int) -> None:
        """Halve the owners holding ``states`` until none is wider than ``width``."""
        while True:
            wide = ((self.part.hi - self.part.lo) > width).any(axis=1)
            pick = np.flatnonzero((self.hits(states) > 0) & wide & (self.depth < max_depth))
            if not len(pick):
                return
            self.split(pick, simulate=False)

    def split(self, leaves: np.ndarray, simulate: bool = True) -> None:
        self.part, origin = self.part.split(leaves)
        kept, new = origin[origin >= 0], np.flatnonzero(origin < 0)
        two = 2 * len(leaves)
        self.steps = np.concatenate([self.steps[kept], np.full(two, np.inf)])
        self.tried = np.concatenate([self.tried[kept], np.zeros(two, dtype=bool)])
        self.depth = np.concatenate([self.depth[kept], self.depth[leaves] + 1,
                                     self.depth[leaves] + 1])
        refuted = np.concatenate([self.refuted[kept], np.zeros(two, dtype=bool)])
        if simulate:
            refuted[new] = self._refute(new)
        else:       # halving a refuted owner keeps the refuting centre in neither child:
            refuted[new] = False      # simulate them when they are first followed
            self.unchecked = np.concatenate([self.unchecked[kept], np.ones(two, dtype=bool)])
            self.refuted = refuted
            return
        self.unchecked = np.concatenate([self.unchecked[kept], np.zeros(two, dtype=bool)])
        self.refuted = refuted

    def _entry(self, rounds: int) -> dict:
        p = self.part
        vol = free_area(p.lo, p.hi, self.regions) * (p.hi[:, 2] - p.lo[:, 2])
        tot = vol.sum()
        return {"round": rounds, "leaves": int(p.n_leaves), "tried": int(self.tried.sum()),
                "followed": self.followed,
                "certified": float(vol[np.isfinite(self.steps)].sum() / tot),
                "failing_in_simulation": float(vol[self.refuted].sum() / tot),
                "seconds": time.perf_counter() - self.t0}

    def certificate(self) -> Certificate:
        n, k = self.part.n_leaves, len(self.live)
        steps = np.full((n, k), np.inf)
        steps[:, self.col] = self.steps
        ref = np.zeros((n, k), dtype=bool)
        ref[:, self.col] = self.refuted
        return Certificate(self.part, self.tables, self.live, steps, ref, self.horizon,
                           history=self.history, regions=self.regions)
