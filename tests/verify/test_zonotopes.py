"""Witnesses of the zonotope reach tubes (``ltlcert.verify.zonotopes``, issue 13 items 1, 2
and 4). Each map keeps the correlation with its input: for a sampled point c + Gε of the
input zonotope, the image must lie in c′ + G′[:K]ε + (the zonotope of the new generators) —
checked on the new generators' hull, which a map that shrinks or drops a generator fails.
Then whole trajectories: every simulated trajectory lies, at every step, in a zonotope of its
automaton state (an LP membership test); a committed policy certifies most of its starts, a
still one none, and every certified start succeeds in simulation."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from ltlcert.config import build_task, config_from_dict, load_config
from ltlcert.envs.car import car_step
from ltlcert.envs.product_env import ProductEnv
from ltlcert.errors import ConfigError
from ltlcert.rl.networks import BatchedMLP
from ltlcert.rl.train import load_agent
from ltlcert.verify.abstraction import AutomatonTables
from ltlcert.verify.certificate import check_starts, evaluation_sets
from ltlcert.verify.controllers import PolicyController, PursuitController, _fixed_part
from ltlcert.verify.tubes import certify_tubes
from ltlcert.verify.zonotopes import (box_zonotope, closed_loop_zonotope, hull,
                                      network_zonotope, observation_zonotope, reduce_order,
                                      step_zonotope, zonotope_outcomes)

COMMITTED = "experiments/results/archive/runs/example1-uniform-s0-e084aa10"


def _random_zonotope(rng, n, k, centre_lo, centre_hi, scale):
    c = rng.uniform(centre_lo, centre_hi, (n, len(centre_lo)))
    G = rng.normal(0, 1, (n, k, len(centre_lo))) * scale * rng.uniform(0, 1, (n, k, 1))
    return c, G


def _residual_inside(value, c, G, k, eps, tol=0.0):
    """value (n, d) − (c + Σ_{i<k} ε_i G_i) lies in the hull of the generators from k on."""
    res = value - c - np.einsum("nk,nkd->nd", eps, G[:, :k])
    lo, hi = hull(np.zeros_like(c), G[:, k:])
    return ((res >= lo - tol) & (res <= hi + tol)).all(axis=1)


def _net(rng_seed, in_dim, hidden, gain):
    actor = BatchedMLP(1, in_dim, 2, hidden, "tanh")
    actor.initialize(0, torch.Generator().manual_seed(rng_seed), final_init=0.3)
    with torch.no_grad():
        for w in actor.weights:
            w.mul_(gain)            # steep networks switch inside the sampled sets
    return actor


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2 ** 31), st.sampled_from([(8,), (16, 16), (32, 8)]),
       st.floats(0.5, 6.0), st.floats(1e-4, 0.3), st.sampled_from(["float32", "float64"]))
def test_network_zonotope_contains_the_policy_actions(seed, hidden, gain, scale, arithmetic):
    """≥ 10⁵ sampled states over the examples: the action the controller computes (float32
    actor on the env's float32 observation, or float64) lies in the action zonotope at the
    sample's ε."""
    rng = np.random.default_rng(seed)
    n_q, m, n, k, s = 3, 1, 4, 5, 500
    actor = _net(seed, 4 + n_q + m, hidden, gain)
    ctrl = PolicyController(actor, n_q, m, arithmetic=arithmetic)
    c, G = _random_zonotope(rng, n, k, [-5, -5, -4], [5, 5, 4], scale)
    q, v = rng.integers(0, n_q, n), rng.integers(0, 2, n)
    fixed = _fixed_part(q, v, n_q, m)
    oc, og = observation_zonotope(c, G, fixed, ctrl.net.arithmetic.cast)
    ca, ga = network_zonotope(ctrl.net, oc, og)
    eps = rng.uniform(-1, 1, (n, s, k))
    eps[:, :2] = np.sign(eps[:, :2])                     # vertices too
    pts = c[:, None] + np.einsum("nsk,nkd->nsd", eps, G)
    flat = pts.reshape(-1, 3)
    obs = np.concatenate([flat[:, :2].astype(np.float32), np.cos(flat[:, 2:3]).astype(
        np.float32), np.sin(flat[:, 2:3]).astype(np.float32),
        np.repeat(fixed, s, axis=0).astype(np.float32)], axis=1)
    acts = ctrl.actions(obs, flat, np.repeat(q, s), np.repeat(v, s)).reshape(n, s, 2)
    for i in range(n):
        inside = _residual_inside(acts[i], np.repeat(ca[i:i + 1], s, 0),
                                  np.repeat(ga[i:i + 1], s, 0), k, eps[i])
        assert inside.all(), (i, acts[i][~inside][:3])


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2 ** 31), scale=st.floats(1e-4, 0.2))
def test_step_zonotope_contains_the_car_successors(integrator, seed, scale):
    """Joint (state, action) zonotopes sharing ε, walls included: car_step of every sample
    lies in the successor zonotope at the sample's ε (2 × 40 × 2,000 samples)."""
    rng = np.random.default_rng(seed)
    n, k, ka, s = 4, 4, 7, 500
    c, G = _random_zonotope(rng, n, k, [-5, -5, -4], [5, 5, 4], scale)
    ca, ga = _random_zonotope(rng, n, ka, [-1, -1], [1, 1], scale)
    bounds = (-5.0, 5.0, -5.0, 5.0)
    c2, G2 = step_zonotope(c, G, ca, ga, dt=0.1, integrator=integrator, bounds=bounds)
    eps = rng.uniform(-1, 1, (n, s, ka))
    eps[:, :2] = np.sign(eps[:, :2])
    states = c[:, None] + np.einsum("nsk,nkd->nsd", eps[:, :, :k], G)
    acts = ca[:, None] + np.einsum("nsk,nkd->nsd", eps, ga)
    for i in range(n):
        inu = (np.abs(acts[i]) <= 1).all(axis=1)       # the env's actions lie in U
        nxt = car_step(states[i][inu], acts[i][inu], 0.1, integrator, bounds)
        ref = np.repeat(c2[i:i + 1], inu.sum(), 0)
        turn = np.round((ref[:, 2] - nxt[:, 2]) / (2 * np.pi))     # θ is unwrapped
        nxt[:, 2] += 2 * np.pi * turn
        assert _residual_inside(nxt, ref, np.repeat(G2[i:i + 1], inu.sum(), 0), ka,
                                eps[i][inu], tol=1e-12).all()


def _member(x, c, G):
    """x ∈ c + G[−1, 1]^K, by linear programming (the oracle)."""
    r = linprog(np.zeros(len(G)), A_eq=G.T, b_eq=x - c, bounds=[(-1, 1)] * len(G),
                method="highs")
    return r.status == 0


def _members(x, c, G, tol=1e-9):
    """(P,) bool: points x (P, 3) in the zonotope c + G[−1, 1]^K (K, 3), by its facets: a
    full-dimensional zonotope in R³ is the intersection of the slabs |n·(x − c)| ≤ Σ|n·g|
    whose normals n are the cross products g_i × g_j (and, for safety, the axes)."""
    i, j = np.triu_indices(len(G), 1)
    n = np.concatenate([np.cross(G[i], G[j]), np.eye(3)])
    norm = np.linalg.norm(n, axis=1)
    n = n[norm > 1e-12 * norm.max()] / norm[norm > 1e-12 * norm.max(), None]
    reach = np.abs(n @ G.T).sum(axis=1)
    return (np.abs((x - c) @ n.T) <= reach * (1 + tol) + tol).all(axis=1)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 31), st.integers(1, 12))
def test_reduce_order_contains_the_zonotope(seed, order):
    rng = np.random.default_rng(seed)
    c, G = _random_zonotope(rng, 2, 30, [-1, -1, -1], [1, 1, 1], 0.3)
    R = reduce_order(G, order)
    assert R.shape == (2, order + 3, 3)
    for i in range(2):
        vertices = c[i] + rng.choice([-1.0, 1.0], (200, 30)) @ G[i]
        assert _members(vertices, c[i], R[i]).all()
        # the facet test agrees with the LP on points in and near the boundary
        probe = c[i] + (vertices[:8] - c[i]) * rng.uniform(0.9, 1.6, (8, 1))
        assert [_member(p, c[i], R[i]) for p in probe] == list(_members(probe, c[i], R[i]))


def _assert_trajectories_in_zonotopes(ctrl, task, starts, width, horizon, n=8, seed=0):
    tables = AutomatonTables.from_task(task)
    dyn = {"dt": task.dt, "integrator": task.integrator,
           "bounds": task.workspace.bounds.as_tuple()}
    seen = {}

    def trace(j, c, G, slot, owner):
        seen[j] = (c.copy(), G.copy(), tables.q_of[tables.state_of_slot(slot)], owner.copy())

    zonotope_outcomes(ctrl, tables, starts - width / 2, starts + width / 2, horizon,
                      trace=trace, **dyn)
    rng = np.random.default_rng(seed)
    owner = np.repeat(np.arange(len(starts)), n)
    pts = starts[owner] + rng.uniform(-width / 2, width / 2, (len(owner), 3))
    pts[::n] = starts + width / 2                          # a corner of every box
    env = ProductEnv(task, len(pts), q_init="fixed", max_steps=horizon, auto_reset=False)
    obs = env.reset(states=pts, q=task.ldba.initial)
    checked = 0
    for j in range(horizon - 1):
        c, G, q, own = seen.get(j, (None,) * 4)
        if c is not None:
            s = env.state
            for i in range(len(pts)):
                mine = np.flatnonzero((own == owner[i]) & (q == env.q[i]))
                if not len(mine):
                    continue
                turn = np.round((c[mine, 2] - s[i, 2]) / (2 * np.pi))
                assert any(_members(np.r_[s[i, :2], s[i, 2] + 2 * np.pi * t][None], c[z],
                                    G[z])[0] for z, t in zip(mine, turn)), (j, i, s[i])
                checked += 1
        a = ctrl.actions(obs, env.state, env.q, env.v)
        obs, *_ = env.step(np.asarray(a, dtype=np.float64))
    assert checked > 5 * len(pts)


@pytest.fixture(scope="module")
def committed():
    agent, meta = load_agent(COMMITTED)
    cfg = config_from_dict(meta["experiment"])
    return agent, cfg, build_task(cfg)


@pytest.mark.parametrize("arithmetic", ["float32", "float64"])
def test_committed_policy_trajectories_stay_in_their_zonotopes(committed, arithmetic):
    agent, cfg, task = committed
    ctrl = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc,
                            arithmetic=arithmetic)
    starts = evaluation_sets(cfg, task, 10)[next(iter(evaluation_sets(cfg, task, 10)))][:4]
    _assert_trajectories_in_zonotopes(ctrl, task, starts, 1e-3, 80)


def test_random_steep_policy_trajectories_stay_in_their_zonotopes():
    task = build_task(load_config("experiments/example1.toml"))
    actor = _net(5, 4 + task.ldba.n_states + task.ldba.n_acc, (16, 16), 3.0)
    ctrl = PolicyController(actor, task.ldba.n_states, task.ldba.n_acc)
    rng = np.random.default_rng(1)
    starts = np.column_stack([rng.uniform(-4, 4, 4), rng.uniform(-4, 4, 4),
                              rng.uniform(-3, 3, 4)])
    _assert_trajectories_in_zonotopes(ctrl, task, starts, 0.01, 60)


def test_committed_policy_certifies_most_starts_and_every_certified_start_succeeds(committed):
    """The goal's measure on 12 of the 30 evaluation starts of the committed example-1
    policy (ours, seed 0): float64 certifies ≥ 9 (it certifies 26 of the 30 at 10⁻⁵);
    float32's rounding margin costs certificates (it certifies 11 of the 30), never soundness
    (``check_starts`` raises if a certified start fails)."""
    agent, cfg, task = committed
    sets = evaluation_sets(cfg, task, 10)
    first = next(iter(sets))
    sets = {first: sets[first][:12]}
    got = {}
    for arithmetic in ("float32", "float64"):
        ctrl = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc,
                                arithmetic=arithmetic)
        cert = certify_tubes(ctrl, task, horizon=cfg.evaluation.horizon, budget=600,
                             sets="zonotopes", start_width=(1e-5,) * 3, max_boxes=32,
                             priority=sets[first], max_rounds=0, rest=False)
        got[arithmetic] = check_starts(cert, ctrl, task, sets, cfg.evaluation.horizon)[first]
    assert got["float64"]["certified"] >= 9
    assert got["float32"]["certified"] >= 1


def test_still_policy_certifies_nothing(committed):
    _, cfg, task = committed
    actor = _net(0, 4 + task.ldba.n_states + task.ldba.n_acc, (8,), 1.0)
    with torch.no_grad():
        actor.weights[-1].zero_()
        actor.biases[-1].zero_()            # tanh(0) = 0: speed 0, the car never moves
    ctrl = PolicyController(actor, task.ldba.n_states, task.ldba.n_acc)
    tables = AutomatonTables.from_task(task)
    rng = np.random.default_rng(0)
    lo = np.column_stack([rng.uniform(-4, 4, 20), rng.uniform(-4, 4, 20),
                          rng.uniform(-3, 3, 20)])
    ok, _, _ = zonotope_outcomes(ctrl, tables, lo, lo + 0.01, 100, dt=task.dt,
                                 integrator=task.integrator,
                                 bounds=task.workspace.bounds.as_tuple())
    assert not ok.any()


def test_closed_loop_step_matches_the_env_at_a_point(committed):
    """A degenerate zonotope (a point) steps to a tiny zonotope around the env's successor."""
    agent, cfg, task = committed
    ctrl = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc,
                            arithmetic="float64")
    s = np.array([[1.0, -2.0, 0.3]])
    c, G = box_zonotope(s, s, 5)
    q, v = np.array([task.ldba.initial]), np.array([(1 << task.ldba.n_acc) - 1])
    fixed = _fixed_part(q, v, ctrl.n_q, ctrl.m)
    c2, G2 = closed_loop_zonotope(ctrl.net, fixed, c, G, order=5, dt=task.dt,
                                  integrator=task.integrator,
                                  bounds=task.workspace.bounds.as_tuple())
    nxt = car_step(s, ctrl.actions(None, s, q, v), task.dt, task.integrator,
                   task.workspace.bounds.as_tuple())
    lo, hi = hull(c2, G2)
    assert ((lo <= nxt) & (nxt <= hi)).all() and (hi - lo).max() < 1e-7


def test_zonotopes_refuse_controllers_without_a_network(committed):
    _, cfg, task = committed
    tables = AutomatonTables.from_task(task)
    with pytest.raises(ConfigError, match="network policy"):
        zonotope_outcomes(PursuitController({0: (0.0, 0.0)}), tables, np.zeros((1, 3)),
                          np.full((1, 3), 0.01), 10, dt=task.dt, integrator="rk4",
                          bounds=task.workspace.bounds.as_tuple())
    agent, _, _ = committed
    ctrl = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc)
    with pytest.raises(ConfigError, match="rk4 and euler"):
        zonotope_outcomes(ctrl, tables, np.zeros((1, 3)), np.full((1, 3), 0.01), 10,
                          dt=task.dt, integrator="exact",
                          bounds=task.workspace.bounds.as_tuple())
