"""Witnesses of the region engine (``ltlcert.verify.regions``, issue 27 item 1): splitting
a zonotope is exact; on a hand-made heading controller whose region is found by dense
simulation, every sampled state of a certified tile succeeds and the certified share of the
true region is measured; the certified volume is reported per automaton state."""

import numpy as np
import pytest
import torch

from ltlcert.envs.task import make_task
from ltlcert.envs.workspace import Workspace
from ltlcert.errors import ConfigError
from ltlcert.verify.controllers import HeadingController, PolicyController, heading_network
from ltlcert.verify.regions import (_split, certified_sets, certify_regions, plot_regions,
                                    region_volumes, time_to_accept)
from ltlcert.verify.zonotopes import box_zonotope


@pytest.fixture(scope="module")
def strip():
    torch.set_num_threads(1)
    ws = Workspace((-5, 5, -5, 5), {"a": (2.0, 4.5, -4.5, 4.5)})
    task = make_task("F a", ws)
    ctrl = PolicyController(heading_network(task.ldba.n_states, task.ldba.n_acc, {0: 0.0}),
                            task.ldba.n_states, task.ldba.n_acc, arithmetic="float64")
    return task, ctrl


#: tiles with centres in x ∈ [−1, 2] (the rest of X stays unknown), all y, θ within ±π/2
WITHIN = ([-1.0, -5.0, -np.pi / 2], [2.0, 5.0, np.pi / 2])


@pytest.fixture(scope="module")
def cert(strip):
    task, ctrl = strip
    return certify_regions(ctrl, task, grid=(10, 10, 16), horizon=200, budget=np.inf,
                           split_width=(0.5, 0.5, 0.2), max_pieces=256, passes=1,
                           within=WITHIN)


def test_split_is_exact():
    rng = np.random.default_rng(0)
    c, G = box_zonotope(np.zeros((1, 3)), np.ones((1, 3)), 6)
    G = G + 0.3 * rng.standard_normal(G.shape)
    c2, G2, origin = _split(c, G, np.array([0]), np.ones(3))
    assert (origin == 0).all() and len(c2) == 2
    eps = rng.uniform(-1, 1, (2000, G.shape[1]))
    pts = c[0] + eps @ G[0]
    k = np.argmax(np.abs(G[0]).max(axis=1))
    side = (eps[:, k] > 0).astype(int)     # ε_k ≤ 0: the first half, else the second
    e2 = eps.copy()
    e2[:, k] = 2 * eps[:, k] - np.where(side, 1, -1)
    back = c2[side] + np.einsum("nk,nkd->nd", e2, G2[side])
    assert np.allclose(back, pts) and (np.abs(e2) <= 1 + 1e-12).all()


def test_heading_network_is_the_heading_law(strip):
    task, ctrl = strip
    rng = np.random.default_rng(1)
    s = np.column_stack([rng.uniform(-5, 5, 200), rng.uniform(-5, 5, 200),
                         rng.uniform(-np.pi, np.pi, 200)])
    q, v = np.zeros(200, dtype=np.int64), np.ones(200, dtype=np.int64)
    a = ctrl.actions(None, s, q, v)
    assert np.allclose(a[:, 0], 0.9) and np.allclose(a[:, 1], np.tanh(-2 * np.sin(s[:, 2])))


def test_certified_tiles_succeed_and_cover_most_of_the_true_region(strip, cert):
    task, ctrl = strip
    rng = np.random.default_rng(2)
    n = 20000
    pts = rng.uniform(WITHIN[0], WITHIN[1], (n, 3))
    t = time_to_accept(ctrl, task, pts, np.zeros(n, dtype=np.int64), 200)
    true = np.isfinite(t)
    covered = cert.covers(pts)
    assert not (covered & ~true).any()          # certified ⊆ true, on every sample
    # k is an upper bound on the steps to acceptance at every sampled state
    sets = certified_sets(cert)
    lo, hi = np.array([s["lo"] for s in sets]), np.array([s["hi"] for s in sets])
    k = np.array([s["steps"] for s in sets])
    inside = ((pts[:, None] >= lo[None]) & (pts[:, None] <= hi[None])).all(axis=2)
    for i in np.flatnonzero(covered)[:2000]:
        assert t[i] <= k[inside[i]].min()
    ratio = (covered & true).sum() / true.sum()
    assert 0.8 <= ratio <= 1.0, ratio           # measured: 0.885 (20,000 samples)
    assert 0.8 < true.mean() < 0.95             # measured 0.899: not everything succeeds
    assert cert.settings["pieces_landed"] > 0   # proofs reuse certified tiles
    assert cert.settings["splits"] > 0


def test_volumes_per_state_and_maps(strip, cert, tmp_path):
    task, _ = strip
    (row,) = region_volumes(cert)
    assert row["q"] == 0 and 0 < row["certified_volume"] < row["free_volume"]
    assert row["certified_of_free"] == pytest.approx(cert.coverage()["certified"])
    path = plot_regions(cert, task, tmp_path / "regions.png", bands=4)
    assert path.stat().st_size > 1000


def test_the_region_engine_needs_a_network(strip):
    task, _ = strip
    with pytest.raises(ConfigError, match="network policy"):
        certify_regions(HeadingController({0: 0.0}), task, grid=(2, 2, 2), budget=1)


@pytest.fixture(scope="module")
def small(strip):
    """A certificate of the tiles near a (x ∈ [0, 2], |θ| ≤ π/4): cheap to re-check."""
    task, ctrl = strip
    return certify_regions(ctrl, task, grid=(10, 10, 16), horizon=200, budget=np.inf,
                           split_width=(0.5, 0.5, 0.2), max_pieces=256, passes=1,
                           within=([0.0, -5.0, -np.pi / 4], [2.0, 5.0, np.pi / 4]))


def test_the_checker_reproves_every_set_and_rejects_tampered_ones(strip, small):
    from ltlcert.verify.check import check_sets, read_sets, sample_sets

    task, ctrl = strip
    bounds = task.workspace.bounds.as_tuple()
    records = certified_sets(small)
    sets = read_sets(records, small.tables, bounds, 200)
    assert len(records) > 20 and (check_sets(ctrl, task, sets, small.settings) == 0).all()
    sim = sample_sets(ctrl, task, sets, 200, 100_000, seed=3)
    assert sim["samples"] == 100_000 and sim["violations"] == 0
    # tampered: a set at x ≤ 1 claimed to reach a (x ≥ 2) in 1 step (≥ 11 needed at 0.09 a
    # step), and a set stretched over every heading (west-facing states fail)
    far = [i for i, r in enumerate(records) if r["hi"][0] <= 1.0]
    bad = [dict(r) for r in records]
    bad[far[0]] = {**bad[far[0]], "steps": 1}
    bad[far[1]] = {**bad[far[1]], "lo": [*bad[far[1]]["lo"][:2], -np.pi],
                   "hi": [*bad[far[1]]["hi"][:2], np.pi]}
    reasons = check_sets(ctrl, task, read_sets(bad, small.tables, bounds, 200),
                         small.settings)
    assert reasons[far[0]] != 0 and reasons[far[1]] != 0


def test_malformed_sets_are_named(strip, small):
    from ltlcert.verify.check import CertificateError, read_sets

    task, _ = strip
    bounds = task.workspace.bounds.as_tuple()
    good = certified_sets(small)[0]
    for bad, match in [({**good, "lo": [0, 0]}, r"sets\[0\]: lo and hi"),
                       ({**good, "hi": [9.0, 0.0, 0.0]}, "leaves the workspace"),
                       ({**good, "steps": 0}, "steps must be"),
                       ({**good, "q": good["q"] + 1}, "do not match"),
                       ({k: v for k, v in good.items() if k != "v"}, "must have")]:
        with pytest.raises(CertificateError, match=match):
            read_sets([bad], small.tables, bounds, 200)


def test_boxes_cover_is_exact():
    from ltlcert.verify.check import boxes_cover

    blo = np.array([[0, 0, 0], [1, 0, 0]], float)
    bhi = np.array([[1, 1, 1], [2, 1, 1]], float)
    assert boxes_cover(np.array([0.5, 0.2, 0.2]), np.array([1.5, 0.8, 0.8]), blo, bhi)
    assert not boxes_cover(np.array([0.5, 0.2, 0.2]), np.array([2.1, 0.8, 0.8]), blo, bhi)
    gap = np.array([[0, 0, 0], [1, 0, 0.5]], float), np.array([[1, 1, 1], [2, 1, 1]], float)
    assert not boxes_cover(np.array([0.5, 0.2, 0.2]), np.array([1.5, 0.8, 0.8]), *gap)


class _Clock:
    """A stand-in for ``time`` in ``ltlcert.verify.regions``: the time jumps past every
    deadline once ``cover`` has been asked ``cut_at`` times (at step ``cut_at`` of
    :func:`propagate`), so a cut lands at a known step whatever the machine's load."""

    def __init__(self, cut_at: int):
        self.now, self.calls, self.cut_at = 0.0, 0, cut_at

    def perf_counter(self) -> float:
        return self.now

    def cover(self, lo, hi, state):
        self.calls += 1
        if self.calls >= self.cut_at:
            self.now = 1e9
        return np.full(len(lo), np.inf)


def test_a_deadline_keeps_the_sets_proved_before_it(strip, monkeypatch):
    """Issue 27 item 5: a propagation cut by the budget keeps every set already proved (with
    the bound an uncut run gives it) and gives up the others as "budget"."""
    from ltlcert.verify import regions
    from ltlcert.verify.regions import REASONS, propagate
    from ltlcert.verify.tubes import co_safety_tables

    task, ctrl = strip
    tables = co_safety_tables(task, 200, "test")
    # east-facing boxes 0.05 wide: near a (x = 1.9) they enter it within a few steps,
    # farther west they need up to ~35
    x = np.array([1.9, 1.8, 1.6, 0.0, -1.0, -1.5])
    lo = np.column_stack([x, np.zeros(6), np.full(6, -0.05)])
    hi = lo + 0.05
    args = (ctrl.net, ctrl.n_q, ctrl.m, tables, lo, hi, np.full(6, tables.initial),
            np.full(6, 199.0))
    dyn = {"dt": task.dt, "integrator": task.integrator,
           "bounds": task.workspace.bounds.as_tuple(), "split_width": (0.5, 0.5, 0.2)}
    full = propagate(*args, lambda lo, hi, s: np.full(len(lo), np.inf), **dyn)
    assert full.proved.all()
    clock = _Clock(cut_at=5)
    monkeypatch.setattr(regions, "time", clock)
    cut = propagate(*args, clock.cover, deadline=1.0, **dyn)
    early = full.steps <= 5
    assert early.any() and (~early).any()
    assert (cut.proved == early).all()
    assert (cut.steps[early] == full.steps[early]).all()
    assert all(REASONS[r] == "budget" for r in cut.reason[~early])


def test_a_deadline_in_the_tile_simulation_leaves_tiles_unknown(strip, monkeypatch):
    """Tiles not simulated before the deadline are neither refuted nor tried."""
    from ltlcert.verify import regions

    task, ctrl = strip
    clock = _Clock(cut_at=1)
    clock.now = 10.0                       # past the deadline from the start
    monkeypatch.setattr(regions, "time", clock)
    cert = certify_regions(ctrl, task, grid=(4, 4, 4), horizon=50, deadline=5.0)
    s = cert.settings
    assert s["pairs_not_simulated"] == s["pairs"] == 64 and s["pairs_tried"] == 0
    assert not cert.refuted.any() and not cert.certified.any()


def test_satisfiable_mask_covers_states_unreachable_from_q0():
    """The volumes' denominator is Pmax of the unpruned product: it agrees with the pruned
    product's on (cell, q₀), and an automaton state that no abstraction run from q₀ reaches
    (example 3 case 2's q2, which a pruned product drops, so its satisfiable volume read 0
    while certified sets lay there) still has satisfiable cells."""
    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.audit import _pmax_values
    from ltlcert.certify.paper import config_instance
    from ltlcert.config import build_task, load_config
    from ltlcert.verify.regions import satisfiable_cells

    cfg = load_config("experiments/example3_case2.toml")
    task = build_task(cfg)
    grid = (8, 8, 4)
    part, sat = satisfiable_cells(cfg, task, grid=grid)
    assert sat.shape == (part.lo.shape[0], task.ldba.n_states)
    b = task.workspace.bounds
    inst, _ = config_instance(cfg, Grid(*grid, bounds=(b.xmin, b.xmax, b.ymin, b.ymax)),
                              task=task)
    cells = np.arange(sat.shape[0])
    x = inst.prod.index(cells, np.zeros_like(cells), None)
    assert (x >= 0).all() and not (inst.prod.index(cells, np.full_like(cells, 2)) >= 0).any()
    np.testing.assert_array_equal(sat[:, 0], _pmax_values(inst.prod)[x] > 0)
    assert sat[:, 2].any()
