"""Sound over-approximation of one car step over a box of states × a box of actions.

For every (s, a) with s ∈ [x] × [y] × [θ] and a ∈ [v] × [φ] the successor
``ltlcert.envs.car.car_step(s, a)`` (held action, actions clipped to U = [−1, 1]², positions
clipped to the workspace, θ wrapped) lies in the box returned by :func:`successor_box`, for
each of the three integrators of the env:

* The step is an explicit expression of (x, y, θ, v, φ) — the integrator is part of the map,
  not an approximation of the ODE — so its *natural interval extension* encloses its range
  (the fundamental theorem of interval arithmetic; Moore, *Interval Analysis*, 1966). No
  remainder term is needed: what the env computes is this expression itself.
* Monotone pieces are bounded at the endpoints: tan γ = tan(φ)/2 on φ ∈ [−1, 1] ⊂ (−π/2, π/2),
  arctan, clipping (of actions and positions), the stage angles θ + c·Δt·ω (c ≥ 0).
* cos and sin of an interval are exact (:func:`~ltlcert.verify.intervals.icos`).
* ``"exact"``: the arc is evaluated as speed·Δt·sinc(ωΔt/2)·(cos, sin)(θ + γ + ωΔt/2), the
  same function as the env's ``speed/ω·(sin(θ+γ+ωΔt) − sin(θ+γ))``, without the removable
  singularity; sinc is even and decreasing in |u| on [0, π] (here |u| ≤ 0.08). The env's form
  cancels digits when |ωΔt| is small (it switches to the line below 10⁻¹²): the difference of
  the two sines has an absolute error ≤ 8·2⁻⁵³·(π + 2), divided by |ω| ≥ 10⁻¹¹, which is padded
  (:data:`EXACT_CANCELLATION`).
* Everything is padded by :data:`~ltlcert.verify.intervals.PAD` for float64 rounding.

θ is returned **unwrapped** (an interval of width < 2π that may leave [−π, π)): the wrap is a
2π shift, the observation and the dynamics are 2π-periodic in θ, and the partition maps the
interval to its cells modulo 2π (:mod:`ltlcert.verify.partition`). Within a multi-step
transition the unwrapped interval is carried on, with one more :data:`PAD` per step for the
rounding of the env's wrap.
"""

from __future__ import annotations

import numpy as np

from ltlcert.envs.car import DT, INTEGRATORS, _bounds_tuple
from ltlcert.errors import EnvError
from ltlcert.verify.intervals import PAD, icos, imul, isin, pad

__all__ = ["successor_box", "EXACT_CANCELLATION"]

#: Absolute error of the env's exact arc from the cancellation of sin(h + ωΔt) − sin(h):
#: speed ≤ 1/cos(arctan(tan(1)/2)) < 1.3, numerator error ≤ 8·2⁻⁵³·(π + 2), |ω| ≥ 10⁻¹¹/Δt.
_EPS = 2.0 ** -53


def _exact_cancellation(dt: float) -> float:
    return 1.3 * 8 * _EPS * (np.pi + 2) / (1e-12 / dt)


EXACT_CANCELLATION = _exact_cancellation(DT)


def _isinc(ulo: np.ndarray, uhi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """sin(u)/u over [ulo, uhi] with |u| ≤ 1 (even, decreasing in |u| on [0, π])."""
    amax = np.maximum(np.abs(ulo), np.abs(uhi))
    amin = np.where((ulo <= 0) & (uhi >= 0), 0.0, np.minimum(np.abs(ulo), np.abs(uhi)))

    def sinc(a):
        safe = np.where(a == 0, 1.0, a)
        return np.where(a == 0, 1.0, np.sin(safe) / safe)
    return sinc(amax), sinc(amin)


def _displacement(theta: tuple, v: tuple, t: tuple, omega: tuple, dt: float,
                  integrator: str) -> tuple:
    """Intervals of (dx, dy) before clipping."""
    (tlo, thi), (vlo, vhi), (tanlo, tanhi), (wlo, whi) = theta, v, t, omega
    if integrator == "euler":
        c, s = icos(tlo, thi), isin(tlo, thi)
    elif integrator == "rk4":
        # Simpson's rule over the stage angles θ, θ + ωΔt/2, θ + ωΔt (weights 1, 4, 1)/6.
        c = [np.zeros_like(tlo), np.zeros_like(tlo)]
        s = [np.zeros_like(tlo), np.zeros_like(tlo)]
        for off, wgt in ((0.0, 1 / 6), (0.5, 4 / 6), (1.0, 1 / 6)):
            alo, ahi = tlo + off * dt * wlo, thi + off * dt * whi
            cl, ch = icos(alo, ahi)
            sl, sh = isin(alo, ahi)
            c = [c[0] + wgt * cl, c[1] + wgt * ch]
            s = [s[0] + wgt * sl, s[1] + wgt * sh]
    elif integrator == "exact":
        glo, ghi = np.arctan(tanlo), np.arctan(tanhi)
        # speed = v / cos γ; 1/cos γ ∈ [1/cos(min|γ|), 1/cos(max|γ|)].
        gmax = np.maximum(np.abs(glo), np.abs(ghi))
        gmin = np.where((glo <= 0) & (ghi >= 0), 0.0, np.minimum(np.abs(glo), np.abs(ghi)))
        inv_lo, inv_hi = 1.0 / np.cos(gmin), 1.0 / np.cos(gmax)
        splo, sphi = imul(vlo, vhi, inv_lo, inv_hi)
        sclo, schi = _isinc(0.5 * dt * wlo, 0.5 * dt * whi)
        mlo, mhi = imul(splo, sphi, sclo, schi)
        hlo, hhi = tlo + glo + 0.5 * dt * wlo, thi + ghi + 0.5 * dt * whi
        cl, ch = icos(hlo, hhi)
        sl, sh = isin(hlo, hhi)
        dxl, dxh = imul(mlo, mhi, cl, ch)
        dyl, dyh = imul(mlo, mhi, sl, sh)
        e = _exact_cancellation(dt) / dt
        return (dt * (dxl - e), dt * (dxh + e)), (dt * (dyl - e), dt * (dyh + e))
    else:
        raise EnvError(f"unknown integrator {integrator!r}; choose one of {INTEGRATORS}")
    # velocity = v (C − tan γ S, S + tan γ C)
    tsl, tsh = imul(tanlo, tanhi, *s)
    tcl, tch = imul(tanlo, tanhi, *c)
    pxl, pxh = imul(vlo, vhi, c[0] - tsh, c[1] - tsl)
    pyl, pyh = imul(vlo, vhi, s[0] + tcl, s[1] + tch)
    return (dt * pxl, dt * pxh), (dt * pyl, dt * pyh)


def successor_box(lo: np.ndarray, hi: np.ndarray, alo: np.ndarray, ahi: np.ndarray,
                  dt: float = DT, integrator: str = "rk4", bounds=(-5.0, 5.0, -5.0, 5.0)
                  ) -> tuple[np.ndarray, np.ndarray]:
    """A box containing ``car_step(s, a)`` for all s ∈ [lo, hi], a ∈ [alo, ahi].

    Parameters
    ----------
    lo, hi : (N, 3) state boxes (θ may be unwrapped).
    alo, ahi : (N, 2) action boxes (clipped to [−1, 1]² here, as the env clips).
    dt, integrator, bounds : as :func:`ltlcert.envs.car.car_step`.

    Returns
    -------
    (N, 3) lower and upper bounds; x, y inside ``bounds``; θ unwrapped (module docstring).
    """
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    alo = np.clip(np.asarray(alo, dtype=np.float64), -1.0, 1.0)
    ahi = np.clip(np.asarray(ahi, dtype=np.float64), -1.0, 1.0)
    vlo, vhi, flo, fhi = alo[:, 0], ahi[:, 0], alo[:, 1], ahi[:, 1]
    tanlo, tanhi = 0.5 * np.tan(flo), 0.5 * np.tan(fhi)
    wlo, whi = imul(vlo, vhi, 2.0 * tanlo, 2.0 * tanhi)
    (dxl, dxh), (dyl, dyh) = _displacement((lo[:, 2], hi[:, 2]), (vlo, vhi), (tanlo, tanhi),
                                           (wlo, whi), dt, integrator)
    xmin, xmax, ymin, ymax = _bounds_tuple(bounds)
    xl, xh = pad(lo[:, 0] + dxl, hi[:, 0] + dxh)
    yl, yh = pad(lo[:, 1] + dyl, hi[:, 1] + dyh)
    tl, th = pad(lo[:, 2] + dt * wlo, hi[:, 2] + dt * whi, 2 * PAD)
    out_lo = np.stack([np.clip(xl, xmin, xmax), np.clip(yl, ymin, ymax), tl], axis=1)
    out_hi = np.stack([np.clip(xh, xmin, xmax), np.clip(yh, ymin, ymax), th], axis=1)
    return out_lo, out_hi
