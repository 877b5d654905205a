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

:func:`successor_box_mean_value` encloses the *closed loop* s ↦ f(s, π(s)) in mean-value
form with the controller's interval Jacobian (:func:`step_jacobians` gives the car's), and
intersects it with the natural enclosure: it is the one that sees feedback shrink a box.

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
                  dt: float = DT, integrator: str = "rk4", bounds=(-5.0, 5.0, -5.0, 5.0),
                  displacement: bool = False, clip: bool = True) -> tuple[np.ndarray, ...]:
    """A box containing ``car_step(s, a)`` for all s ∈ [lo, hi], a ∈ [alo, ahi].

    Parameters
    ----------
    lo, hi : (N, 3) state boxes (θ may be unwrapped).
    alo, ahi : (N, 2) action boxes (clipped to [−1, 1]² here, as the env clips).
    dt, integrator, bounds : as :func:`ltlcert.envs.car.car_step`.
    displacement : also return bounds of each state's own move (x' − x, y' − y), clipping
        included: for x' = clip(x + dx), x' − x ∈ [min(dx_lo, xmax − x_hi),
        min(max(dx_hi, xmin − x_lo), xmax − x_lo)] (and likewise for y).
    clip : clip positions to ``bounds`` (False: the moves and positions before clipping).

    Returns
    -------
    (N, 3) lower and upper bounds; x, y inside ``bounds``; θ unwrapped (module docstring).
    With ``displacement``, also (N, 2) lower and upper bounds of the move.
    """
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    alo, ahi = _clip_actions(alo, ahi)
    vlo, vhi, flo, fhi = alo[:, 0], ahi[:, 0], alo[:, 1], ahi[:, 1]
    tanlo, tanhi = 0.5 * np.tan(flo), 0.5 * np.tan(fhi)
    wlo, whi = imul(vlo, vhi, 2.0 * tanlo, 2.0 * tanhi)
    (dxl, dxh), (dyl, dyh) = _displacement((lo[:, 2], hi[:, 2]), (vlo, vhi), (tanlo, tanhi),
                                           (wlo, whi), dt, integrator)
    move = np.stack([dxl, dyl], 1), np.stack([dxh, dyh], 1)
    theta = lo[:, 2] + dt * wlo, hi[:, 2] + dt * whi
    return _finish(lo, hi, move, (lo[:, :2] + move[0], hi[:, :2] + move[1]), theta, bounds,
                   displacement, clip)


def _clip_actions(alo, ahi):
    return (np.clip(np.asarray(alo, dtype=np.float64), -1.0, 1.0),
            np.clip(np.asarray(ahi, dtype=np.float64), -1.0, 1.0))


def _finish(lo, hi, move, pos, theta, bounds, displacement: bool, clip: bool):
    """Pad, then clip positions to the workspace (monotone) and moves accordingly."""
    xmin, xmax, ymin, ymax = _bounds_tuple(bounds)
    wmin, wmax = np.array([xmin, ymin]), np.array([xmax, ymax])
    plo, phi = pad(*pos)
    tl, th = pad(*theta, 2 * PAD)
    if clip:
        plo, phi = np.clip(plo, wmin, wmax), np.clip(phi, wmin, wmax)
    out_lo = np.concatenate([plo, tl[:, None]], axis=1)
    out_hi = np.concatenate([phi, th[:, None]], axis=1)
    if not displacement:
        return out_lo, out_hi
    mlo, mhi = pad(*move)
    if clip:
        mlo = np.minimum(mlo, wmax - hi[:, :2])
        mhi = np.minimum(np.maximum(mhi, wmin - lo[:, :2]), wmax - lo[:, :2])
    return out_lo, out_hi, mlo, mhi


def _sec2(flo, fhi):
    """sec² φ over [flo, fhi] ⊂ [−1, 1] (increasing in |φ|)."""
    near = np.where((flo <= 0) & (fhi >= 0), 0.0, np.minimum(np.abs(flo), np.abs(fhi)))
    far = np.maximum(np.abs(flo), np.abs(fhi))
    return 1.0 / np.cos(near) ** 2, 1.0 / np.cos(far) ** 2


def _add(*xs):
    return sum(x[0] for x in xs), sum(x[1] for x in xs)


def _neg(x):
    return -x[1], -x[0]


def _scale(c, x):
    return (c * x[0], c * x[1]) if c >= 0 else (c * x[1], c * x[0])


def step_jacobians(lo: np.ndarray, hi: np.ndarray, alo: np.ndarray, ahi: np.ndarray,
                   dt: float = DT, integrator: str = "rk4"):
    """Intervals of the (unclipped) step's partial derivatives over a box × an action box.

    With stage angles α_i = θ + o_i Δt ω (Euler: o = 0; RK4: o = 0, ½, 1 with Simpson's
    weights w), C = Σ w_i cos α_i, S = Σ w_i sin α_i, t = tan(φ)/2, ω = 2vt:
    x' = x + Δt v (C − tS), y' = y + Δt v (S + tC), θ' = θ + Δt ω.

    Returns
    -------
    js : (N, 3, 3) lower, upper — ∂(x', y', θ')/∂(x, y, θ);
    ja : (N, 3, 2) lower, upper — ∂(x', y', θ')/∂(v, φ).
    """
    if integrator not in ("rk4", "euler"):
        raise EnvError(f"step_jacobians supports rk4 and euler, not {integrator!r}")
    alo, ahi = _clip_actions(alo, ahi)
    th = lo[:, 2], hi[:, 2]
    v, f = (alo[:, 0], ahi[:, 0]), (alo[:, 1], ahi[:, 1])
    t = 0.5 * np.tan(f[0]), 0.5 * np.tan(f[1])
    sec2 = _sec2(*f)
    t_f = 0.5 * sec2[0], 0.5 * sec2[1]
    w = imul(*v, 2 * t[0], 2 * t[1])
    stages = ((0.0, 1.0),) if integrator == "euler" else ((0.0, 1 / 6), (0.5, 4 / 6), (1.0, 1 / 6))
    zero = np.zeros_like(th[0])
    C = S = C_v = S_v = C_f = S_f = (zero, zero)
    for off, wgt in stages:
        a = th[0] + off * dt * w[0], th[1] + off * dt * w[1]
        ca, sa = icos(*a), isin(*a)
        da_v = _scale(off * dt * 2, t)
        da_f = _scale(off * dt, imul(*v, *sec2))
        C, S = _add(C, _scale(wgt, ca)), _add(S, _scale(wgt, sa))
        C_v = _add(C_v, _scale(-wgt, imul(*sa, *da_v)))
        S_v = _add(S_v, _scale(wgt, imul(*ca, *da_v)))
        C_f = _add(C_f, _scale(-wgt, imul(*sa, *da_f)))
        S_f = _add(S_f, _scale(wgt, imul(*ca, *da_f)))
    tS, tC = imul(*t, *S), imul(*t, *C)
    vx = _add(C, _neg(tS))                                    # C − tS
    vy = _add(S, tC)                                          # S + tC
    x_th = _scale(dt, imul(*v, *_neg(vy)))                    # Δt v (−S − tC)
    y_th = _scale(dt, imul(*v, *vx))
    x_v = _add(_scale(dt, vx), _scale(dt, imul(*v, *_add(C_v, _neg(imul(*t, *S_v))))))
    y_v = _add(_scale(dt, vy), _scale(dt, imul(*v, *_add(S_v, imul(*t, *C_v)))))
    x_f = _scale(dt, imul(*v, *_add(C_f, _neg(imul(*t_f, *S)), _neg(imul(*t, *S_f)))))
    y_f = _scale(dt, imul(*v, *_add(S_f, imul(*t_f, *C), imul(*t, *C_f))))
    th_v, th_f = _scale(2 * dt, t), _scale(dt, imul(*v, *sec2))
    one = np.ones_like(zero)
    js = [[(one, one), (zero, zero), x_th], [(zero, zero), (one, one), y_th],
          [(zero, zero), (zero, zero), (one, one)]]
    ja = [[x_v, x_f], [y_v, y_f], [th_v, th_f]]

    def stack(m):
        return (np.stack([np.stack([e[0] for e in row], 1) for row in m], 1),
                np.stack([np.stack([e[1] for e in row], 1) for row in m], 1))
    return stack(js), stack(ja)


def _imatmul(alo, ahi, blo, bhi):
    """Interval matrix product (N, i, k) · (N, k, j)."""
    p = np.stack([alo[..., :, :, None] * blo[..., None, :, :],
                  alo[..., :, :, None] * bhi[..., None, :, :],
                  ahi[..., :, :, None] * blo[..., None, :, :],
                  ahi[..., :, :, None] * bhi[..., None, :, :]])
    return p.min(axis=0).sum(axis=-2), p.max(axis=0).sum(axis=-2)


def successor_box_mean_value(lo: np.ndarray, hi: np.ndarray, alo: np.ndarray, ahi: np.ndarray,
                             jac_lo: np.ndarray, jac_hi: np.ndarray, err: np.ndarray,
                             centre_alo: np.ndarray, centre_ahi: np.ndarray,
                             dt: float = DT, integrator: str = "rk4",
                             bounds=(-5.0, 5.0, -5.0, 5.0)) -> tuple[np.ndarray, ...]:
    """Successor box and moves of the closed loop g(s) = f(s, π(s)) by the mean-value form,
    intersected with :func:`successor_box`'s (both are sound).

    For the (Lipschitz) closed loop, g(B) ⊆ g(c) + J_g(B)·(B − c) with c the box centre and
    J_g = ∂f/∂s + ∂f/∂a · ∂π/∂s the interval (Clarke) Jacobian over B × A(B) (Moore 1966;
    the generalized mean-value theorem for Lipschitz maps). The controller's float32 actions
    differ from the exact π by at most ``err``, which adds |∂f/∂a|·err. Unlike the natural
    extension it sees the feedback contract the box (e.g. a heading error shrinking).

    Parameters
    ----------
    lo, hi : (N, 3) boxes; alo, ahi : (N, 2) sound action bounds over them.
    jac_lo, jac_hi : (N, 2, 3) the exact controller's Jacobian ∂a/∂s over each box.
    err : (N, 2) bound on |actual action − exact π| over each box.
    centre_alo, centre_ahi : (N, 2) sound action bounds at the box centre.

    Returns
    -------
    As ``successor_box(..., displacement=True)``.
    """
    nat = successor_box(lo, hi, alo, ahi, dt, integrator, bounds, displacement=True,
                        clip=False)
    if integrator not in ("rk4", "euler"):
        return _finish(lo, hi, (nat[2], nat[3]), (nat[0][:, :2], nat[1][:, :2]),
                       (nat[0][:, 2], nat[1][:, 2]), bounds, True, True)
    c = 0.5 * (lo + hi)
    r = 0.5 * (hi - lo)
    pc = successor_box(c, c, centre_alo, centre_ahi, dt, integrator, bounds,
                       displacement=True, clip=False)
    (js_lo, js_hi), (ja_lo, ja_hi) = step_jacobians(lo, hi, alo, ahi, dt, integrator)
    fb_lo, fb_hi = _imatmul(ja_lo, ja_hi, jac_lo, jac_hi)
    jg_lo, jg_hi = js_lo + fb_lo, js_hi + fb_hi
    ja_mag = np.maximum(np.abs(ja_lo), np.abs(ja_hi))
    slack = np.einsum("nij,nj->ni", ja_mag, err)
    spread = np.einsum("nij,nj->ni", np.maximum(np.abs(jg_lo), np.abs(jg_hi)), r) + slack
    eye = np.eye(3)[None]
    dmag = np.maximum(np.abs(jg_lo - eye), np.abs(jg_hi - eye))
    dspread = np.einsum("nij,nj->ni", dmag, r) + slack
    nxt_lo = np.maximum(nat[0], pc[0] - spread)
    nxt_hi = np.minimum(nat[1], pc[1] + spread)
    mv_lo = np.maximum(nat[2], pc[2] - dspread[:, :2])
    mv_hi = np.minimum(nat[3], pc[3] + dspread[:, :2])
    return _finish(lo, hi, (mv_lo, mv_hi), (nxt_lo[:, :2], nxt_hi[:, :2]),
                   (nxt_lo[:, 2], nxt_hi[:, 2]), bounds, True, True)
