"""ProductEnv and the gym wrapper with reward_kind = "potential": hand-computed steps of
example 1's automaton, terminal and truncated steps, telescoping, and the same Φ as the
finite product."""

import math

import numpy as np
import pytest

from ltlcert.automata.reward_kinds import accepting_discount
from ltlcert.envs.product_env import ProductEnv
from ltlcert.envs.task import Task
from ltlcert.errors import EnvError

R_G, R_N, R_D, K, G = 50.0, -0.1, -10.0, 0.5, 0.99
STOP = np.zeros((1, 2))


def make_env(hand, name, n=1, **kw):
    ws, ann = hand(name)
    task = Task(name, ann.ldba, ann, ws, R_G, R_N, R_D, reward_kind="potential", shaping=K)
    kw.setdefault("q_init", "fixed")
    kw.setdefault("gamma", G)
    return ProductEnv(task, n, **kw)


def put(env, xy, q=None):
    env.state = np.array([[xy[0], xy[1], 0.0]])
    if q is not None:
        env.q = np.array([q])


def phi(level, d, diameter):
    """Φ of example 1's hand automaton: levels q0 = 2, q1 = 1, q2 = 0 (H = 2)."""
    return K * R_G * (3 - level - min(d / diameter, 1.0)) / 3


def test_example1_steps_by_hand(hand):
    gb = accepting_discount(G)
    env = make_env(hand, "ex1", end_on_acceptance=False)
    D = env.task.workspace.diameter
    put(env, (0.0, -2.5))
    _, r, term, trunc, info = env.step(STOP)       # ∅ at q0, standing still: (γ − 1) Φ
    assert r[0] == pytest.approx((G - 1) * phi(2, 2.0, D)) and info["discount"][0] == G
    put(env, (-3.0, -3.0))
    _, r, *_, info = env.step(STOP)                 # marked edge q0 → q1: no accepting reward
    assert r[0] == pytest.approx(G * phi(1, math.hypot(5, 5), D) - phi(2, 0.0, D))
    put(env, (2.5, 2.5))
    _, r, *_ = env.step(STOP)                       # q1 → q2 on b (not accepting)
    assert r[0] == pytest.approx(G * phi(0, 0.0, D) - phi(1, 0.0, D))
    _, r, *_, info = env.step(STOP)                 # the sink's accepting self-loop
    assert info["accepting"][0] and info["discount"][0] == pytest.approx(gb)
    assert r[0] == pytest.approx(R_G * (1 - gb) + gb * phi(0, 0, D) - phi(0, 0, D))


def test_terminal_steps_have_zero_next_potential(hand):
    env = make_env(hand, "ex1", end_on_acceptance=True)
    D = env.task.workspace.diameter
    put(env, (2.5, 2.5), q=2)                       # completes a round: pays r_g, ends
    _, r, term, *_ = env.step(STOP)
    assert term[0] and r[0] == pytest.approx(R_G - phi(0, 0, D))
    env = make_env(hand, "until2", max_steps=1)     # entering c after b: a trap, r_d unpaid
    put(env, (-3.5, 1.5), q=0)
    _, r, term, trunc, info = env.step(STOP)
    assert term[0] and info["trap"][0]
    assert r[0] == pytest.approx(-env.potential(np.array([[-3.5, 1.5, 0.0]]),
                                                np.array([0]), np.array([1]))[0])


def test_truncation_bootstraps_through_the_potential(hand):
    env = make_env(hand, "ex1", max_steps=1, end_on_acceptance=False)
    D = env.task.workspace.diameter
    put(env, (0.0, -2.5))
    _, r, term, trunc, _ = env.step(STOP)
    assert trunc[0] and not term[0]
    assert r[0] == pytest.approx((G - 1) * phi(2, 2.0, D))   # Φ(x') kept, not zeroed


def test_shaping_telescopes_along_a_trajectory(hand):
    """Σ_t (Π_{i<t} Γ_i) R_t = Σ_t (Π Γ) R_acc,t + (Π_{t<T} Γ_t) Φ(x_T) − Φ(x_0)."""
    env = make_env(hand, "gfab", n=8, q_init="uniform", max_steps=10_000,
                   end_on_acceptance=False, seed=3)
    rng = np.random.default_rng(0)
    phi0 = env.potential(env.state, env.q, env.v)
    ret = base = np.zeros(8)
    disc = np.ones(8)
    gb = accepting_discount(G)
    for _ in range(300):
        _, r, term, trunc, info = env.step(rng.uniform(-1, 1, (8, 2)))
        assert not (term | trunc).any()
        prog = info["discount"] != G
        ret = ret + disc * r
        base = base + disc * np.where(prog, R_G * (1 - gb), 0.0)
        disc = disc * info["discount"]
    phi_t = env.potential(env.state, env.q, env.v)
    np.testing.assert_allclose(ret, base + disc * phi_t - phi0, rtol=1e-9, atol=1e-9)
    assert (base > 0).any()


def test_on_regress_and_gamma_are_checked(hand):
    with pytest.raises(EnvError, match="on_regress='trap' patches R_p"):
        make_env(hand, "phi3", on_regress="trap")
    with pytest.raises(EnvError, match="gamma in"):
        make_env(hand, "ex1", gamma=1.0)


def test_gym_wrapper_reports_the_discount():
    from ltlcert.config import build_task, load_config
    from ltlcert.envs.gym import LtlcertCarEnv

    cfg = load_config("experiments/example1.toml", {"reward.kind": "potential"})
    env = LtlcertCarEnv(build_task(cfg), gamma=0.95)
    env.reset(seed=0, options={"state": np.array([0.0, -2.5, 0.0]), "q": 0})
    _, r, *_, info = env.step(np.zeros(2, np.float32))
    assert info["discount"] == 0.95 and np.isfinite(r)
    paper = LtlcertCarEnv(build_task(load_config("experiments/example1.toml")))
    paper.reset(seed=0)
    assert "discount" not in paper.step(np.zeros(2, np.float32))[4]


def test_env_and_finite_product_share_the_potential():
    """Φ of the grid abstraction's product states = ProductEnv.potential at the cells'
    centres (one implementation: reward_kinds.potential with cube distances)."""
    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.paper import config_instance
    from ltlcert.certify.reward import state_potential
    from ltlcert.config import build_task, load_config

    cfg = load_config("experiments/example3_case1.toml",
                      {"reward.kind": "potential", "episode.on_regress": "ignore"})
    task = build_task(cfg)
    inst, ab = config_instance(cfg, Grid(6, 6, 2), hold=4, samples=1, task=task)
    prod = inst.prod
    ours = state_potential(prod, inst.marks.trap, inst.annotated.sweep, inst.distance,
                           r_g=task.r_g, shaping=task.shaping,
                           diameter=task.workspace.diameter)
    env = ProductEnv(task, 1)
    theirs = env.potential(ab.centres[prod.state_s], prod.state_q, prod.state_v)
    np.testing.assert_allclose(ours, theirs, atol=1e-9)
    assert np.ptp(ours) > 0.1         # distances vary: not a constant
