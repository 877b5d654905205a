"""Witnesses of the reach-tube engine (``ltlcert.verify.tubes``, issue 13 items 1, 2 and 4):
cutting and re-tiling cover what they replace; every simulated trajectory stays inside its
tube at every step, in the automaton state the tube says; the pursuit law of example 1
certifies most of its starts, a policy that never moves certifies nothing, and every
certified start succeeds in simulation."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlcert.config import build_task, load_config
from ltlcert.envs import initial_states
from ltlcert.envs.product_env import ProductEnv
from ltlcert.envs.task import make_task
from ltlcert.envs.workspace import Workspace
from ltlcert.rl.networks import BatchedMLP
from ltlcert.verify.abstraction import AutomatonTables
from ltlcert.verify.certificate import check_starts
from ltlcert.verify.controllers import (HeadingController, PolicyController,
                                        PursuitController, simulate)
from ltlcert.verify.tubes import certify_tubes, retile, split_wide, tube_outcomes


def _inside(points, lo, hi):
    """(n, m) bool: point i in box j."""
    return ((points[:, None] >= lo[None]) & (points[:, None] <= hi[None])).all(axis=2)


boxes = st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-4, 4),
                           st.floats(0, 0.7), st.floats(0, 0.7), st.floats(0, 0.7)),
                 min_size=1, max_size=6)


@settings(max_examples=60, deadline=None)
@given(boxes, st.floats(0.01, 0.3), st.integers(0, 2 ** 31))
def test_split_wide_covers_each_box_exactly(spec, width, seed):
    a = np.array(spec)
    lo, hi = a[:, :3], a[:, :3] + a[:, 3:]
    tag = np.arange(len(lo))
    plo, phi, ptag = split_wide(lo, hi, np.full(3, width), tag, max_pieces=1 << 12)
    assert ((plo >= lo[ptag]) & (phi <= hi[ptag])).all()
    assert (phi - plo <= width + 1e-12).all()
    rng = np.random.default_rng(seed)
    for i in range(len(lo)):
        pts = rng.uniform(lo[i], hi[i], (200, 3))
        pts[:3] = [lo[i], hi[i], np.where(rng.random(3) < 0.5, lo[i], hi[i])]   # corners
        assert _inside(pts, plo[ptag == i], phi[ptag == i]).any(axis=1).all()


@settings(max_examples=60, deadline=None)
@given(boxes, st.floats(0.02, 0.5), st.integers(0, 2 ** 31))
def test_retile_covers_every_piece_in_its_group(spec, width, seed):
    a = np.array(spec)
    rng = np.random.default_rng(seed)
    lo, hi = a[:, :3], a[:, :3] + a[:, 3:]
    slot = rng.integers(0, 2, len(lo))
    owner = rng.integers(0, 2, len(lo))
    tlo, thi, tslot, town = retile(lo, hi, slot, owner, np.full(3, width))
    for i in range(len(lo)):
        pts = rng.uniform(lo[i], hi[i], (100, 3))
        mine = (tslot == slot[i]) & (town == owner[i])
        assert _inside(pts, tlo[mine], thi[mine]).any(axis=1).all()


def _traced_tube(ctrl, task, lo, hi, horizon, **kw):
    tables = AutomatonTables.from_task(task)
    seen = {}

    def trace(j, blo, bhi, slot, owner):
        seen[j] = (blo.copy(), bhi.copy(), tables.q_of[tables.state_of_slot(slot)], owner)

    dyn = {"dt": task.dt, "integrator": task.integrator,
           "bounds": task.workspace.bounds.as_tuple()}
    ok, _, _ = tube_outcomes(ctrl, tables, lo, hi, horizon, trace=trace, **dyn, **kw)
    return ok, seen


def _assert_trajectories_in_tubes(ctrl, task, lo, hi, horizon, n_samples=300, seed=0, **kw):
    """Simulate sampled starts of each owner box; at every traced step each trajectory of
    an owner still followed lies in a piece of that owner with the trajectory's q (θ up to
    2π: the tube's θ is unwrapped)."""
    _, seen = _traced_tube(ctrl, task, lo, hi, horizon, **kw)
    tables = AutomatonTables.from_task(task)
    sink_q = set(tables.q_of[np.flatnonzero(tables.sink[:tables.n_s])].tolist())
    rng = np.random.default_rng(seed)
    owner = rng.integers(0, len(lo), n_samples)
    pts = rng.uniform(lo[owner], hi[owner])
    env = ProductEnv(task, n_samples, q_init="fixed", max_steps=horizon, auto_reset=False)
    obs = env.reset(states=pts, q=task.ldba.initial)
    checked = 0
    for j in range(horizon - 1):
        if j in seen:
            blo, bhi, q, own = seen[j]
            s = env.state
            for i in np.flatnonzero(np.isin(owner, own)):
                sel = (own == owner[i]) & (q == env.q[i])
                k = np.round((0.5 * (blo[sel, 2] + bhi[sel, 2]) - s[i, 2]) / (2 * np.pi))
                p = np.column_stack([np.repeat(s[i:i + 1, :2], sel.sum(), 0),
                                     s[i, 2] + 2 * np.pi * k])
                hit = ((p >= blo[sel]) & (p <= bhi[sel])).all(axis=1)
                # outside every piece only once it has entered the accepting sink
                assert hit.any() or int(env.q[i]) in sink_q, (j, i, s[i], env.q[i])
                checked += 1
        a = ctrl.actions(obs, env.state, env.q, env.v)
        obs, *_ = env.step(np.asarray(a, dtype=np.float64))
    assert checked > n_samples      # the check saw many (trajectory, step) pairs


@pytest.fixture(scope="module")
def strip_task():
    ws = Workspace((-5, 5, -5, 5), {"a": (2.0, 4.5, -4.5, 4.5)})
    return make_task("F a", ws)


@pytest.fixture(scope="module")
def example1():
    return build_task(load_config("experiments/example1.toml"))


def _pursuit(task):
    q0 = int(task.ldba.initial)
    return PursuitController({q0: (-2.75, -2.75), int(task.ldba.next[q0][1]): (2.75, 2.75)})


def test_pursuit_trajectories_stay_in_their_tubes(example1):
    rng = np.random.default_rng(3)
    c = np.column_stack([rng.uniform(-4.5, 4.5, 6), rng.uniform(-4.5, 4.5, 6),
                         rng.uniform(-3, 3, 6)])
    _assert_trajectories_in_tubes(_pursuit(example1), example1, c - 0.03, c + 0.03, 120,
                                  max_width=np.full(3, 0.05), max_boxes=2000)


def test_random_policy_trajectories_stay_in_their_tubes(example1):
    actor = BatchedMLP(1, 4 + example1.ldba.n_states + example1.ldba.n_acc, 2, (16, 16),
                       "tanh")
    actor.initialize(0, torch.Generator().manual_seed(0), final_init=0.3)
    ctrl = PolicyController(actor, example1.ldba.n_states, example1.ldba.n_acc)
    rng = np.random.default_rng(4)
    c = np.column_stack([rng.uniform(-4, 4, 5), rng.uniform(-4, 4, 5), rng.uniform(-3, 3, 5)])
    _assert_trajectories_in_tubes(ctrl, example1, c - 0.02, c + 0.02, 60,
                                  max_width=np.full(3, 0.05), max_boxes=2000)


def test_pursuit_certifies_most_starts_of_example1(example1):
    ctrl = _pursuit(example1)
    starts = initial_states(example1.workspace, 1000, 1)[:40]
    cert = certify_tubes(ctrl, example1, horizon=600, budget=float("inf"), priority=starts,
                         max_rounds=1, rest=False, grid=(40, 40, 24))
    out = check_starts(cert, ctrl, example1, {"s": starts}, 600)["s"]   # raises if unsound
    assert out["success"] == 40
    assert out["certified"] >= 16, out["certified"]
    assert cert.settings["engine"] == "tubes" and cert.coverage()["certified"] > 0


def test_heading_controller_certifies_with_tubes(strip_task):
    ctrl = HeadingController({0: 0.0})
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-4.5, 1.5, 30), rng.uniform(-3.5, 3.5, 30),
                           rng.uniform(-0.3, 0.3, 30)])
    cert = certify_tubes(ctrl, strip_task, grid=(20, 20, 16), horizon=200,
                         budget=float("inf"), priority=pts, max_rounds=0,
                         rest=False)
    covered = cert.covers(pts)
    assert covered.mean() > 0.9
    assert simulate(ctrl, strip_task, pts[covered], 200).all()


def test_never_moving_policy_certifies_nothing_with_tubes(strip_task):
    actor = BatchedMLP(1, 4 + 2 + 1, 2, (8,), "tanh")     # all-zero weights: a = 0
    ctrl = PolicyController(actor, strip_task.ldba.n_states, strip_task.ldba.n_acc)
    pts = np.array([[-4.0, 0.0, 0.0], [1.9, 0.0, 0.0]])
    cert = certify_tubes(ctrl, strip_task, grid=(10, 10, 8), horizon=100, budget=float("inf"),
                         priority=pts, max_rounds=1, rest=False)
    assert cert.coverage()["certified"] == 0.0
    assert not cert.covers(pts).any()


def test_recurrence_is_refused_by_tubes():
    from ltlcert.errors import ConfigError

    ws = Workspace((-5, 5, -5, 5), {"a": (2.0, 4.5, -4.5, 4.5)})
    task = make_task("GF a", ws)
    with pytest.raises(ConfigError, match="co-safety"):
        certify_tubes(HeadingController({0: 0.0}), task, grid=(4, 4, 4), budget=0.0)


@pytest.fixture(scope="module")
def pi_star(example1):
    """π* of a coarse abstraction of example 1 as a car controller (crossval's)."""
    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.exact import optimal_policy
    from ltlcert.certify.paper import config_instance
    from ltlcert.certify.reward import shaped_reward
    from ltlcert.verify.controllers import AbstractionController

    cfg = load_config("experiments/example1.toml")
    inst, ab = config_instance(cfg, Grid(16, 16, 12, bounds=(-5.0, 5.0, -5.0, 5.0)),
                               task=example1)
    sr = shaped_reward(inst.prod, inst.marks, inst.distance, r_g=example1.r_g,
                       r_n=example1.r_n, r_d=example1.r_d, trap_semantics="terminate")
    policy = optimal_policy(inst.prod, sr.reward, 0.99 ** ab.hold).policy
    return inst, ab, policy, AbstractionController(inst.prod, ab, policy)


def test_pi_star_controller_is_crossvals_rollout(example1, pi_star):
    from ltlcert.certify.crossval import abstraction_controller_rollout

    inst, ab, policy, ctrl = pi_star
    states = initial_states(example1.workspace, 60, 5)
    ok, _ = abstraction_controller_rollout(inst, ab, policy, example1, states, 300)
    assert np.array_equal(simulate(ctrl, example1, states, 300), ok)


def test_pi_star_trajectories_stay_in_their_tubes(example1, pi_star):
    ctrl = pi_star[3]
    rng = np.random.default_rng(6)
    c = np.column_stack([rng.uniform(-4, 4, 6), rng.uniform(-4, 4, 6), rng.uniform(-3, 3, 6)])
    _assert_trajectories_in_tubes(ctrl, example1, c - 0.02, c + 0.02, 80,
                                  max_width=np.full(3, 0.05), max_boxes=2000)
