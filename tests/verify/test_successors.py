"""Witnesses that successor boxes contain the env's successors (issue 13, item 4)."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from ltlcert.envs.car import INTEGRATORS, car_step
from ltlcert.verify.successors import successor_box

BOUNDS = (-5.0, 5.0, -5.0, 5.0)


def _contained(lo, hi, nxt):
    """x, y inside; θ (wrapped by the env) inside [lo, hi] modulo 2π."""
    ok_xy = ((nxt[:, :2] >= lo[:, :2]) & (nxt[:, :2] <= hi[:, :2])).all(axis=1)
    shift = np.mod(nxt[:, 2] - lo[:, 2], 2 * np.pi)
    ok_t = (shift <= hi[:, 2] - lo[:, 2]) | (hi[:, 2] - lo[:, 2] >= 2 * np.pi)
    return ok_xy & ok_t


@settings(max_examples=10)
@given(seed=st.integers(0, 2**31 - 1), integrator=st.sampled_from(INTEGRATORS),
       width=st.sampled_from([1e-6, 0.05, 0.5]), awidth=st.sampled_from([0.0, 0.05, 1.0]))
def test_successor_box_contains_simulated_successors(seed, integrator, width, awidth):
    rng = np.random.default_rng(seed)
    n, per = 200, 50
    c = rng.uniform([-5.2, -5.2, -3.5], [5.2, 5.2, 3.5], (n, 3))   # some outside: clipping
    lo, hi = c - rng.uniform(0, width, (n, 3)), c + rng.uniform(0, width, (n, 3))
    ac = rng.uniform(-1.3, 1.3, (n, 2))                            # some outside U: clipping
    alo, ahi = ac - rng.uniform(0, awidth, (n, 2)), ac + rng.uniform(0, awidth, (n, 2))
    slo, shi = successor_box(lo, hi, alo, ahi, integrator=integrator, bounds=BOUNDS)
    u, ua = rng.uniform(size=(n, per, 3)), rng.uniform(size=(n, per, 2))
    u[:, 0], u[:, 1], ua[:, 0], ua[:, 1] = 0, 1, 0, 1             # corners
    s = lo[:, None] + u * (hi - lo)[:, None]
    a = alo[:, None] + ua * (ahi - alo)[:, None]
    nxt = car_step(np.clip(s.reshape(-1, 3), [-5, -5, -np.inf], [5, 5, np.inf]),
                   a.reshape(-1, 2), integrator=integrator, bounds=BOUNDS)
    # The env's states are inside the bounds; boxes sticking out are clipped by the env
    # before the step in practice, so the starts above are clipped too.
    slo_c, shi_c = successor_box(np.clip(lo, [-5, -5, -9], [5, 5, 9]),
                                 np.clip(hi, [-5, -5, -9], [5, 5, 9]), alo, ahi,
                                 integrator=integrator, bounds=BOUNDS)
    ok = _contained(np.repeat(slo_c, per, 0), np.repeat(shi_c, per, 0), nxt)
    assert ok.all(), f"{int((~ok).sum())} of {len(ok)} successors outside ({integrator})"
    assert (slo <= shi).all()


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_near_straight_and_point_boxes(integrator):
    """Degenerate boxes (a point, ω ≈ 0) and θ across ±π."""
    rng = np.random.default_rng(1)
    n = 20_000
    s = np.column_stack([rng.uniform(-4, 4, (n, 2)), rng.choice([-np.pi, np.pi - 1e-9, 0.0], n)])
    a = np.column_stack([rng.uniform(-1, 1, n), rng.choice([0.0, 1e-13, -1e-11, 1e-9], n)])
    lo, hi = successor_box(s, s, a, a, integrator=integrator)
    assert _contained(lo, hi, car_step(s, a, integrator=integrator)).all()
    assert (hi[:, :2] - lo[:, :2]).max() < 1e-2


def test_successor_box_is_tight_for_small_boxes():
    lo = np.array([[0.0, 0.0, 0.0]])
    hi = lo + 1e-3
    slo, shi = successor_box(lo, hi, np.array([[0.5, 0.2]]), np.array([[0.5, 0.2]]))
    assert (shi - slo).max() < 2e-3
