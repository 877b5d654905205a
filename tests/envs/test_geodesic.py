"""Geodesic guidance (``reward.distance = "geodesic"``, ``ltlcert.envs.geodesic``): against an
exact shortest path around a box (a visibility graph, written here independently), equal to
the Euclidean distance where no trap is in the way, and the same numbers in the env and on the
finite product."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlcert.config import build_task, load_config
from ltlcert.envs.geodesic import GeodesicDistance
from ltlcert.envs.product_env import ProductEnv
from ltlcert.envs.task import make_task
from ltlcert.envs.workspace import Workspace
from ltlcert.errors import ConfigError


def _crosses_open_box(p, r, lo, hi) -> bool:
    """Does the segment p → r meet the open box (lo, hi)? (Liang–Barsky clipping.)"""
    t0, t1 = 0.0, 1.0
    d = (r[0] - p[0], r[1] - p[1])
    for k in range(2):
        if abs(d[k]) < 1e-15:
            if not lo[k] < p[k] < hi[k]:
                return False
            continue
        a, b = (lo[k] - p[k]) / d[k], (hi[k] - p[k]) / d[k]
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return t1 - t0 > 1e-12


def _exact_geodesic(x, target, obstacle) -> float:
    """Shortest path from x to the box ``target`` that avoids the open box ``obstacle``: it
    bends only at the obstacle's corners, and its last leg goes to the nearest point of the
    target (Dijkstra on the visibility graph of x and the four corners)."""
    (tlo, thi), (olo, ohi) = target, obstacle
    corners = [np.array(c, float) for c in itertools.product((olo[0], ohi[0]),
                                                              (olo[1], ohi[1]))]
    nodes = [np.asarray(x, float)] + corners

    def last_leg(u):
        p = np.clip(u, tlo, thi)
        return math.inf if _crosses_open_box(u, p, olo, ohi) else float(np.linalg.norm(u - p))

    todo = {0}
    dist = [math.inf] * len(nodes)
    dist[0] = 0.0
    while todo:
        i = min(todo, key=lambda k: dist[k])
        todo.remove(i)
        for j in range(1, len(nodes)):
            if j != i and not _crosses_open_box(nodes[i], nodes[j], olo, ohi):
                w = dist[i] + float(np.linalg.norm(nodes[i] - nodes[j]))
                if w < dist[j]:
                    dist[j] = w
                    todo.add(j)
    return min(dist[i] + last_leg(nodes[i]) for i in range(len(nodes)))


def _reach_avoid(b_box, c_box):
    ws = Workspace((-5.0, 5.0, -5.0, 5.0), {"b": b_box, "c": c_box})
    return make_task("F b & G !c", ws, distance="geodesic")


def _boxes():
    def box(lo_x, lo_y, w, h):
        return (lo_x, min(lo_x + w, 5.0), lo_y, min(lo_y + h, 5.0))
    side = st.floats(0.3, 4.0)
    corner = st.floats(-5.0, 4.0)
    return st.tuples(corner, corner, side, side).map(lambda t: box(*t))


@settings(max_examples=25, deadline=None)
@given(b=_boxes(), c=_boxes(), u=st.floats(0, 1), w=st.floats(0, 1))
def test_within_four_percent_of_the_exact_shortest_path_around_a_box(b, c, u, w):
    bx, cx = np.array(b).reshape(2, 2), np.array(c).reshape(2, 2)
    if (bx[:, 0] <= cx[:, 1] + 0.3).all() and (cx[:, 0] <= bx[:, 1] + 0.3).all():
        return                                                   # b and c (nearly) meet
    task = _reach_avoid(b, c)
    q0 = task.ldba.initial
    x = np.array([-5.0 + 10.0 * u, -5.0 + 10.0 * w])
    olo, ohi = np.array([c[0], c[2]]), np.array([c[1], c[3]])
    if (np.maximum(olo - x, x - ohi) < 0.3).all():
        return                                                   # in or next to the obstacle
    geo = task.geodesic
    assert geo.field_index[1, q0] >= 0
    ours = float(geo.distance(x[None], np.array([q0]), np.array([1]), np.array([0.0]))[0])
    exact = _exact_geodesic(x, (np.array([b[0], b[2]]), np.array([b[1], b[3]])), (olo, ohi))
    assert exact - 1e-9 <= ours <= 1.04 * exact + 0.15, (ours, exact)


def test_the_patrols_round_around_the_obstacle():
    """a's centre to b around c = [−1, 1] × [−3, 3]: via the corners (−1, 3) and (1, 3)."""
    task = build_task(load_config("experiments/example5_patrol.toml",
                                  {"reward.distance": "geodesic"}))
    wait_b = next(q for q in range(task.ldba.n_states) if "Fb" in task.ldba.name(q)
                  and "&" in task.ldba.name(q) and "(Fb)" in task.ldba.name(q))
    exact = math.hypot(2.25, 3.0) + 2.0 + math.hypot(1.5, 2.25)
    d = task.geodesic.distance(np.array([[-3.25, 0.0]]), np.array([wait_b]), np.array([1]),
                               np.array([0.0]))[0]
    assert exact <= d <= 1.03 * exact
    env = ProductEnv(task, 1)
    euclid = ProductEnv(build_task(load_config("experiments/example5_patrol.toml")), 1)
    xy, q, v = np.array([[-3.25, 0.0]]), np.array([wait_b]), np.array([1])
    assert env.distance_to_e(xy, q, v)[0] == d
    assert euclid.distance_to_e(xy, q, v)[0] == pytest.approx(5.75)     # straight through c


@pytest.mark.parametrize("name", ["example1", "example2", "example3_case1", "example3_case2"])
def test_without_a_trap_in_the_way_it_is_the_euclidean_distance(name):
    geo = build_task(load_config(f"experiments/{name}.toml", {"reward.distance": "geodesic"}))
    plain = build_task(load_config(f"experiments/{name}.toml"))
    assert (geo.geodesic.field_index < 0).all()         # no state has a trap one letter away
    a, b = ProductEnv(geo, 64, seed=3), ProductEnv(plain, 64, seed=3)
    a.reset(), b.reset()
    for _ in range(5):
        act = np.random.default_rng(0).uniform(-1, 1, (64, 2))
        ra, rb = a.step(act)[1], b.step(act)[1]
        np.testing.assert_array_equal(ra, rb)


def test_the_env_and_the_finite_product_use_the_same_distances():
    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.paper import config_instance

    cfg = load_config("experiments/example5_patrol.toml", {"reward.distance": "geodesic"})
    task = build_task(cfg)
    inst, ab = config_instance(cfg, Grid(8, 8, 4, (-5, 5, -5, 5)), samples=1, task=task)
    env = ProductEnv(task, 1)
    xy = ab.centres[:, :2]
    for v in range(1, 1 << task.ldba.n_acc):
        for q in range(task.ldba.n_states):
            if task.annotated.trap[q]:
                continue
            np.testing.assert_array_equal(
                inst.distance[v, q], env.distance_to_e(xy, np.full(len(xy), q),
                                                       np.full(len(xy), v)))


def test_the_config_key():
    cfg = load_config("experiments/example5_patrol.toml", {"reward.distance": "geodesic"})
    assert cfg.to_dict()["reward"]["distance"] == "geodesic"
    assert "distance" not in load_config("experiments/example5_patrol.toml").to_dict()["reward"]
    with pytest.raises(ConfigError, match="reward.distance"):
        load_config("experiments/example5_patrol.toml", {"reward.distance": "manhattan"})
    with pytest.raises(ConfigError, match="spacing must be > 0"):
        GeodesicDistance(build_task(cfg), spacing=0.0)
