"""The car against closed-form motion (docs/design.md §10), clipping, wrapping and bad actions."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ltlcert.envs.car import car_derivative, car_step, wrap_angle
from ltlcert.errors import EnvError, LtlcertError

BIG = (-1e6, 1e6, -1e6, 1e6)  # bounds that never clip


def rollout(s0, a, steps, integrator="rk4", dt=0.1):
    s = np.array(s0, dtype=float).reshape(1, 3)
    out = [s[0].copy()]
    for _ in range(steps):
        s = car_step(s, np.array(a, dtype=float).reshape(1, 2), dt, integrator, BIG)
        out.append(s[0].copy())
    return np.array(out)


def test_straight_line_phi_zero():
    # φ = 0 ⇒ γ = 0: constant speed v along the heading, θ constant.
    for v in (1.0, -0.4, 0.7):
        tr = rollout((0.3, -1.2, 0.8), (v, 0.0), 50)
        t = 0.1 * np.arange(51)
        np.testing.assert_allclose(tr[:, 0], 0.3 + v * t * np.cos(0.8), atol=1e-12)
        np.testing.assert_allclose(tr[:, 1], -1.2 + v * t * np.sin(0.8), atol=1e-12)
        np.testing.assert_allclose(tr[:, 2], 0.8, atol=1e-12)


@pytest.mark.parametrize("v,phi", [(1.0, 0.5), (0.6, -1.0), (-0.8, 0.3), (1.0, 1.0)])
def test_circular_motion_constant_steering(v, phi):
    # From the model: tan γ = tan φ / 2, speed |ṗ| = v / cos γ along θ + γ, θ̇ = ω = v tan φ,
    # so the centre moves on a circle of signed radius ρ = (v / cos γ) / ω = 1 / (2 sin γ).
    gamma = np.arctan(np.tan(phi) / 2)
    omega = v * np.tan(phi)
    rho = (v / np.cos(gamma)) / omega
    np.testing.assert_allclose(abs(rho), 1 / (2 * abs(np.sin(gamma))))
    x0, y0, th0 = 0.5, -0.25, 0.4
    h0 = th0 + gamma
    cx, cy = x0 - rho * np.sin(h0), y0 + rho * np.cos(h0)
    steps = 200
    tr = rollout((x0, y0, th0), (v, phi), steps)
    t = 0.1 * np.arange(steps + 1)
    h = h0 + omega * t
    want = np.stack([cx + rho * np.sin(h), cy - rho * np.cos(h)], axis=1)
    err = np.abs(tr[:, :2] - want).max()
    assert err < 1e-6, err  # 200 steps at ωΔt ≤ 0.16
    np.testing.assert_allclose(np.hypot(tr[:, 0] - cx, tr[:, 1] - cy), abs(rho), atol=1e-6)
    ang = wrap_angle(th0 + omega * t)
    np.testing.assert_allclose(wrap_angle(tr[:, 2] - ang), 0.0, atol=1e-10)
    # Euler is first order: visibly worse, so the RK4 check has teeth.
    tr_e = rollout((x0, y0, th0), (v, phi), steps, integrator="euler")
    assert np.abs(tr_e[:, :2] - want).max() > 100 * max(err, 1e-12)
    tr_x = rollout((x0, y0, th0), (v, phi), steps, integrator="exact")
    np.testing.assert_allclose(tr_x[:, :2], want, atol=1e-9)


@given(st.floats(-3.2, 3.2), st.floats(-1, 1), st.floats(-1, 1))
def test_rk4_is_classical_rk4(theta, v, phi):
    # The Simpson form equals the textbook four-stage RK4 on the vector field.
    s = np.array([[0.1, 0.2, theta]])
    a = np.array([[v, phi]])
    dt = 0.1
    k1 = car_derivative(s, a)
    k2 = car_derivative(s + dt / 2 * k1, a)
    k3 = car_derivative(s + dt / 2 * k2, a)
    k4 = car_derivative(s + dt * k3, a)
    want = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    got = car_step(s, a, dt, "rk4", BIG)
    np.testing.assert_allclose(got[:, :2], want[:, :2], atol=1e-13)
    np.testing.assert_allclose(wrap_angle(got[:, 2] - want[:, 2]), 0, atol=1e-12)


def test_derivative_matches_paper_form():
    rng = np.random.default_rng(1)
    s = rng.uniform(-3, 3, (20, 3))
    a = rng.uniform(-1, 1, (20, 2))
    th, v, phi = s[:, 2], a[:, 0], a[:, 1]
    g = np.arctan(np.tan(phi) / 2)
    want = np.stack([v * np.cos(g + th) / np.cos(g), v * np.sin(g + th) / np.cos(g),
                     v * np.tan(phi)], axis=1)
    np.testing.assert_allclose(car_derivative(s, a), want, atol=1e-12)


def test_clipping_wrapping_and_action_clip():
    s = np.array([[4.99, 0.0, 0.0], [0.0, -4.98, -np.pi / 2], [0.0, 0.0, 3.1]])
    a = np.array([[1.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    out = car_step(s, a)
    assert out[0, 0] == 5.0 and out[1, 1] == -5.0
    assert -np.pi <= out[2, 2] < np.pi and out[2, 2] < 0  # 3.1 + 0.156 wrapped
    np.testing.assert_array_equal(car_step(s, 3 * a), out)  # actions clipped to [-1, 1]
    assert wrap_angle(np.array([np.pi]))[0] == -np.pi
    below = np.array([np.nextafter(-np.pi, -4.0)])     # mod rounds θ + π up to 2π here
    assert (wrap_angle(below) < np.pi).all() and (wrap_angle(below) >= -np.pi).all()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nonfinite_actions_rejected(bad):
    a = np.array([[0.5, 0.1], [bad, 0.0]])
    with pytest.raises(EnvError, match="car 1 is not finite"):
        car_step(np.zeros((2, 3)), a)
    assert issubclass(EnvError, LtlcertError)


def test_bad_shapes_and_integrator():
    with pytest.raises(EnvError, match=r"shape \(2, 2\)"):
        car_step(np.zeros((2, 3)), np.zeros((3, 2)))
    with pytest.raises(EnvError, match="states must have shape"):
        car_step(np.zeros((2, 4)), np.zeros((2, 2)))
    with pytest.raises(EnvError, match="unknown integrator 'midpoint'"):
        car_step(np.zeros((1, 3)), np.zeros((1, 2)), integrator="midpoint")
