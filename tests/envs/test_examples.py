"""Hand-made traces through the paper's four examples with the real pipeline
(config → translate → annotate over Σ_W → ProductEnv): every branch of R_p."""

import math
from pathlib import Path

import numpy as np
import pytest

from ltlcert.config import build_task, load_config
from ltlcert.envs.product_env import ProductEnv
from ltlcert.envs.task import make_task

EXP = Path(__file__).resolve().parents[2] / "experiments"


def env_of(name, **kw):
    task = build_task(load_config(EXP / f"{name}.toml"))
    return ProductEnv(task, 1, q_init="fixed", max_steps=1000, **kw)


def visit(env, *points):
    """Teleport to each point and take one standing step; returns (rewards, infos)."""
    rs, infos = [], []
    for x, y in points:
        env.state = np.array([[x, y, 0.0]])
        _, r, term, trunc, info = env.step(np.zeros((1, 2)))
        rs.append(float(r[0]))
        infos.append({k: info[k][0] for k in ("q", "accepting", "marked", "trap")} |
                     {"terminated": bool(term[0])})
    return rs, infos


def test_example1_trace():
    env = env_of("example1")
    g, n = env.task.r_g, env.task.r_n
    q0 = env.task.ldba.initial
    rs, inf = visit(env, (0, -2.5), (-3, -3), (-3, -3), (0, 0), (2.5, 2.5), (0, 0))
    # free: distance to a (the a∧b edge is unrealizable, so E(q0) = a — docs/design.md §2)
    assert rs[0] == pytest.approx(n * 2.0) and inf[0]["q"] == q0
    assert rs[1] == g and inf[1]["q"] != q0                  # a: marked
    assert rs[2] == pytest.approx(n * math.hypot(5, 5))      # now E = b
    assert rs[3] == pytest.approx(n * math.hypot(2, 2))
    assert rs[4] == g and rs[5] == g                         # b, then the accepting sink
    assert any(i["accepting"] for i in inf[4:]) and not any(i["accepting"] for i in inf[:4])
    assert not any(i["terminated"] for i in inf)


def test_example2_order_matters():
    env = env_of("example2")
    g, n = env.task.r_g, env.task.r_n
    A, B, C, D = (-2, -2), (-2, 2), (2.5, 2), (2.5, -2)
    rs, inf = visit(env, (0, 0), B, A, B, C, A, D, D)
    assert rs[0] == pytest.approx(n * math.hypot(1.5, 1.5))
    assert rs[1] == pytest.approx(n * 3.5) and inf[1]["q"] == env.task.ldba.initial  # b first
    assert rs[2:5] == [g, g, g]                              # a, b, c in order
    assert rs[5] == pytest.approx(n * 4.0)                   # a again: E = d, 4 away
    assert rs[6] == g and rs[7] == g
    assert any(i["accepting"] for i in inf[6:]) and not any(i["accepting"] for i in inf[:6])


def test_example3_case1_both_branches():
    env = env_of("example3_case1")
    g, n = env.task.r_g, env.task.r_n
    q0 = env.task.ldba.initial
    ws = env.task.workspace
    rs, inf = visit(env, (0, -4))
    d_ab = min(ws.region_distance([[0, -4]], "a")[0], ws.region_distance([[0, -4]], "b")[0])
    assert rs[0] == pytest.approx(n * d_ab)                  # E(q0) = a ∪ b
    # b first, then into c before d: the b-branch dies, back to q0 (not a trap: a still works)
    rs, inf = visit(env, (-3.5, 1.5), (0, 1), (0, 1))
    assert rs[0] == g and not inf[0]["trap"]
    assert rs[1] == pytest.approx(n * math.hypot(3, 0.5))   # measured to d, from inside c
    assert inf[1]["q"] == q0 and not inf[1]["terminated"]
    rs, inf = visit(env, (-3.5, -2.5), (3.5, 2), (3.5, 2))   # a, then d
    assert rs == [g, g, g] and any(i["accepting"] for i in inf[1:])


def test_example3_case1_b_then_d_avoiding_c():
    env = env_of("example3_case1")
    g, n = env.task.r_g, env.task.r_n
    rs, inf = visit(env, (-3.5, 1.5), (2, -2), (3.5, 2))
    assert rs[0] == g and rs[1] == pytest.approx(n * math.hypot(1, 3.5)) and rs[2] == g


def test_example3_case2_b_is_useless():
    # c encloses b: entering b reads b∧c, which kills the b-branch at once, so the edge is
    # not marked and E(q0) = a only.
    env = env_of("example3_case2")
    g, n = env.task.r_g, env.task.r_n
    rs, inf = visit(env, (-3.5, 1.5), (0, 0), (-3.5, -2.5), (3.5, 2))
    assert rs[0] == pytest.approx(n * 3.5) and inf[0]["q"] == env.task.ldba.initial
    assert rs[1] == pytest.approx(n * math.hypot(3, 2))
    assert rs[2:] == [g, g]
    assert not env.task.annotated.trap.any()                 # φ has no trap here (see README)


def test_trap_with_translated_until():
    cfg = load_config(EXP / "example3_case1.toml")
    ws = build_task(cfg).workspace
    env = ProductEnv(make_task("!c U d", ws, r_g=100, r_n=-0.1, r_d=-10), 1, q_init="fixed")
    rs, inf = visit(env, (0, 1))
    assert rs == [-10.0] and inf[0]["trap"] and inf[0]["terminated"]
    assert env.q[0] == env.task.ldba.initial and env.t[0] == 0     # auto-reset


def test_two_acceptance_sets_translated():
    ws = build_task(load_config(EXP / "example1.toml")).workspace
    env = ProductEnv(make_task("GF a & GF b", ws, r_g=50, r_n=-0.1), 1, q_init="fixed")
    assert env.m == 2
    rs, inf = visit(env, (-3, -3), (-3, -3), (2.5, 2.5), (-3, -3))
    assert rs[0] == 50 and rs[1] == pytest.approx(-0.1 * math.hypot(5, 5))
    assert rs[2] == 50 and rs[3] == 50                       # V reset after b


def test_epsilon_translated_fga():
    ws = build_task(load_config(EXP / "example1.toml")).workspace
    env = ProductEnv(make_task("FG a", ws, r_g=50, r_n=-0.1), 1, q_init="fixed")
    for _ in range(3):                                       # reach a state with an ε-edge
        if len(env.epsilon_options()[0]):
            break
        visit(env, (-3, -3))
    idx, tgt, alt = env.epsilon_options()
    assert len(idx) >= 1 and not env.task.ldba.in_deterministic_part[env.q[0]]
    env.apply_epsilon(idx[:1], tgt[:1])
    assert env.task.ldba.in_deterministic_part[env.q[0]]
    rs, inf = visit(env, (-3, -3), (0, 0))
    assert rs[0] == 50 and inf[0]["accepting"]               # G a part: a holds
    assert rs[1] == -10.0 and inf[1]["terminated"]           # leaving a: trap


@pytest.mark.parametrize("name", ["example1", "example3_case1", "example5_patrol"])
def test_a_round_is_an_accepting_edge_exactly_when_there_is_one_set(name):
    """Training curves count an episode as a success when it completes a round. With one
    acceptance set (the paper's examples) that is any accepting edge, so their curves are
    what they were; the patrol's G ¬c set is taken at every step outside c, so an accepting
    edge there is no success."""
    task = build_task(load_config(EXP / f"{name}.toml"))
    env = ProductEnv(task, 256, q_init="uniform", seed=3)
    rng = np.random.default_rng(0)
    accepting = rounds = 0
    for _ in range(40):
        *_, info = env.step(rng.uniform(-1, 1, size=(256, 2)))
        if task.ldba.n_acc == 1:
            assert (info["round"] == info["accepting"]).all()
        accepting += int(info["accepting"].sum())
        rounds += int(info["round"].sum())
    if task.ldba.n_acc > 1:
        assert rounds < accepting / 10     # nearly every step accepts, few complete a round
