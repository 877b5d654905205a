"""The kinematic car of the paper's Section V (docs/design.md §10), vectorised over N cars.

State s = (x, y, θ), action a = (v, φ) ∈ [-1, 1]² (speed, steering angle), with

    ẋ = v cos(γ + θ) / cos γ,   ẏ = v sin(γ + θ) / cos γ,   θ̇ = v tan φ,   γ = arctan(tan(φ) / 2),

the kinematic bicycle with equal axle distances (γ is the slip angle at the centre).
Since cos(γ+θ)/cos γ = cos θ − tan γ sin θ and tan γ = tan(φ)/2, the right-hand side needs no
arctan. The action is held over a step of Δt (zero-order hold), so θ̇ is constant within a step
and the position field depends on θ only.

Integrators (``integrator=``):

* ``"rk4"`` (default): the classical Runge–Kutta step. With θ̇ constant its four stages are
  exactly Simpson's rule for the position; it is implemented in that form (same numbers, half
  the trigonometry).
* ``"euler"``: one forward Euler step.
* ``"exact"``: the closed-form arc (straight line when φ = 0), used by tests and available to
  the grid abstraction.

After the step, positions are clipped to the workspace bounds (the car slides along a wall)
and θ is wrapped to [-π, π).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ltlcert.errors import EnvError

__all__ = ["car_step", "car_derivative", "INTEGRATORS", "DEFAULT_BOUNDS", "DT", "wrap_angle",
           "check_actions", "as_action_array"]

DT = 0.1
DEFAULT_BOUNDS = (-5.0, 5.0, -5.0, 5.0)
INTEGRATORS = ("rk4", "euler", "exact")
_TWO_PI = 2.0 * np.pi


def wrap_angle(theta: np.ndarray) -> np.ndarray:
    """Wrap angles to [-π, π)."""
    out = np.mod(theta + np.pi, _TWO_PI) - np.pi
    # mod can round up to exactly 2π (θ just below −π), which would give +π.
    return np.where(out >= np.pi, out - _TWO_PI, out)


def _bounds_tuple(bounds: Any) -> tuple[float, float, float, float]:
    """Accept a ``Box``-like object (xmin, xmax, ymin, ymax attributes) or a 4-sequence."""
    if hasattr(bounds, "xmin"):
        return (bounds.xmin, bounds.xmax, bounds.ymin, bounds.ymax)
    xmin, xmax, ymin, ymax = (float(b) for b in bounds)
    return (xmin, xmax, ymin, ymax)


def as_action_array(actions: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``actions`` as a float64 array of exactly ``shape``, finite.

    Raises :class:`EnvError` for None, strings, booleans, complex or object values, ragged
    sequences, a wrong shape and NaN/inf — not numpy's ValueError/TypeError."""
    if actions is None:
        raise EnvError(f"action is None; expected a float array of shape {shape}")
    try:
        a = np.asarray(actions)
    except (TypeError, ValueError) as e:   # ragged nested sequences
        raise EnvError(f"action {_short(actions)} is not an array of numbers ({e})") from None
    if a.dtype.kind not in "iuf":          # ints and floats; not bool, complex, str, object
        raise EnvError(f"action {_short(actions)} has dtype {a.dtype}; expected real numbers "
                       f"(float32 or float64) of shape {shape}")
    if a.shape != shape:
        raise EnvError(f"actions must have shape {shape}, got {a.shape}")
    a = a.astype(np.float64, copy=False)
    if not np.isfinite(a).all():
        rows = a.reshape(-1, shape[-1])
        bad = int(np.argwhere(~np.isfinite(rows).all(axis=1))[0, 0])
        raise EnvError(f"action of car {bad} is not finite ({rows[bad].tolist()}); "
                       "NaN/inf actions are rejected (check the policy output)")
    return a


def _short(x: Any) -> str:
    r = repr(x)
    return r if len(r) <= 40 else r[:37] + "..."


def check_actions(actions: np.ndarray, n: int) -> np.ndarray:
    """Validate an (N, 2) action array (real numbers, finite) and clip it to U = [-1, 1]²."""
    a = as_action_array(actions, (n, 2))
    return np.minimum(np.maximum(a, -1.0), 1.0)


def car_derivative(states: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The vector field f(s, a) of the car, shape (N, 3) (no clipping of the action)."""
    theta = states[:, 2]
    v, phi = actions[:, 0], actions[:, 1]
    t = 0.5 * np.tan(phi)  # tan γ
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([v * (c - t * s), v * (s + t * c), 2.0 * v * t], axis=1)


def _position_velocity(theta: np.ndarray, v: np.ndarray, t: np.ndarray) -> tuple:
    c, s = np.cos(theta), np.sin(theta)
    return v * (c - t * s), v * (s + t * c)


def car_step(states: np.ndarray, actions: np.ndarray, dt: float = DT,
             integrator: str = "rk4", bounds: Any = DEFAULT_BOUNDS) -> np.ndarray:
    """One step of the car for N cars at once.

    Parameters
    ----------
    states : ndarray, shape (N, 3)
        (x, y, θ) of each car.
    actions : ndarray, shape (N, 2)
        (v, φ) of each car; clipped to [-1, 1]². NaN/inf raise :class:`EnvError`.
    dt : float
        Step length Δt (the paper: 0.1 s).
    integrator : {"rk4", "euler", "exact"}
    bounds : Box or (xmin, xmax, ymin, ymax)
        Positions are clipped to this rectangle after the step.

    Returns
    -------
    ndarray, shape (N, 3), float64 — the next states, θ wrapped to [-π, π).
    """
    s = np.asarray(states, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != 3:
        raise EnvError(f"states must have shape (N, 3), got {s.shape}")
    a = check_actions(actions, s.shape[0])
    v, t = a[:, 0], 0.5 * np.tan(a[:, 1])
    omega = 2.0 * v * t  # θ̇ = v tan φ, constant over the step
    theta = s[:, 2]
    if integrator == "rk4":
        # RK4 stages at θ, θ+ωΔt/2 (twice, identical), θ+ωΔt: Simpson's rule, weights 1-4-1.
        stages = theta + _RK4_OFFSETS * (dt * omega)  # (3, N)
        c, sn = _RK4_WEIGHTS @ np.cos(stages), _RK4_WEIGHTS @ np.sin(stages)
        dx, dy = dt * v * (c - t * sn), dt * v * (sn + t * c)
    elif integrator == "euler":
        dx, dy = _position_velocity(theta, v, t)
        dx, dy = dt * dx, dt * dy
    elif integrator == "exact":
        dx, dy = _exact_displacement(theta, v, t, omega, dt)
    else:
        raise EnvError(f"unknown integrator {integrator!r}; choose one of {INTEGRATORS}")
    xmin, xmax, ymin, ymax = _bounds_tuple(bounds)
    out = np.empty_like(s)
    # minimum/maximum: np.clip costs several times more on small arrays.
    out[:, 0] = np.minimum(np.maximum(s[:, 0] + dx, xmin), xmax)
    out[:, 1] = np.minimum(np.maximum(s[:, 1] + dy, ymin), ymax)
    out[:, 2] = wrap_angle(theta + dt * omega)
    return out


_RK4_OFFSETS = np.array([[0.0], [0.5], [1.0]])
_RK4_WEIGHTS = np.array([1.0, 4.0, 1.0]) / 6.0


def _exact_displacement(theta, v, t, omega, dt):
    """Closed-form displacement: speed v/cos γ along heading θ+γ, turning at rate ω."""
    gamma = np.arctan(t)
    speed = v / np.cos(gamma)
    head = theta + gamma
    straight = np.abs(omega * dt) < 1e-12
    safe = np.where(straight, 1.0, omega)
    dx_arc = speed / safe * (np.sin(head + omega * dt) - np.sin(head))
    dy_arc = -speed / safe * (np.cos(head + omega * dt) - np.cos(head))
    dx = np.where(straight, speed * dt * np.cos(head), dx_arc)
    dy = np.where(straight, speed * dt * np.sin(head), dy_arc)
    return dx, dy
