"""What a controller must provide to be certified: sound action bounds over a box, and its
actions for simulation.

A controller maps the product state (s, q, V) to an action (v, φ). :mod:`ltlcert.verify`
needs two things of it (the :class:`Controller` protocol):

* ``action_bounds(lo, hi, q, v)`` — for N boxes of car states with fixed q and V, an
  interval of actions that contains the action at *every* state of the box (sound);
* ``actions(obs, states, q, v)`` — the actions themselves, to simulate it on the car
  (:func:`simulate`, the check that every certified start succeeds).

Two implementations:

* :class:`PolicyController` — a trained actor (one member of a
  :class:`~ltlcert.rl.networks.BatchedMLP`), bounded by :mod:`~ltlcert.verify.network_bounds`;
  its actions are exactly ``DDPG.act``'s (the float32 actor on the env's observation).
* :class:`PursuitController` — a hand-written proportional pursuit law with an interval
  method: in automaton state q drive at constant speed and steer toward the point
  ``targets[q]``; stop (v = 0) in states without a target. It has an obvious certified
  region, which the tests use.
"""

from __future__ import annotations

from typing import Mapping, Protocol

import numpy as np
import torch

from ltlcert.errors import ConfigError
from ltlcert.verify.intervals import icos, imul, isin
from ltlcert.verify.network_bounds import (ReluNetwork, network_bounds_with_jacobian,
                                           network_output_bounds, observation_box)

__all__ = ["Controller", "PolicyController", "PursuitController", "HeadingController",
           "AbstractionController", "heading_network",
           "simulate"]


class Controller(Protocol):
    """See the module docstring."""

    def action_bounds(self, lo: np.ndarray, hi: np.ndarray, q: np.ndarray, v: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) state boxes, (N,) q and V → (N, 2) action lower and upper bounds."""

    def actions(self, obs: np.ndarray, states: np.ndarray, q: np.ndarray, v: np.ndarray
                ) -> np.ndarray:
        """(N, obs_dim) float32 observations, (N, 3) states, (N,) q, V → (N, 2) actions."""

    # Optional: controllers that also give ``bounds_with_jacobian(lo, hi, q, v) -> (alo, ahi,
    # jac_lo (N, 2, 3), jac_hi, err (N, 2))`` — the exact controller's Jacobian ∂a/∂s over the
    # box and how far the actions computed differ from it — get the tighter mean-value
    # successor boxes (:func:`~ltlcert.verify.successors.successor_box_mean_value`).


def _fixed_part(q: np.ndarray, v: np.ndarray, n_q: int, m: int) -> np.ndarray:
    """(N, n_q + m) one-hot q and V bits, as ProductEnv builds them."""
    bits = (np.asarray(v)[:, None] >> np.arange(m)) & 1
    return np.concatenate([np.eye(n_q)[np.asarray(q)], bits], axis=1)


class PolicyController:
    """Member ``member`` of a trained actor, bounded with ``method`` ("crown" or "ibp").

    Parameters
    ----------
    actor : BatchedMLP — ``DDPG.actor`` (tanh output).
    n_q, m : automaton states and acceptance sets (the observation's fixed part).
    member : which member (seed) of a batched actor.
    method : bound method of :func:`~ltlcert.verify.network_bounds.network_output_bounds`.
    arithmetic : "float32" (default): the actor as the env and ``DDPG.act`` run it, on the
        env's float32 observation; "float64": the same weights evaluated in float64 on the
        float64 observation of the state (a different deployment of the trained policy,
        whose rounding is 10⁹× smaller, so the certificates are tighter; its actions differ
        from float32's by rounding only, but a chaotic trajectory may end differently).
    """

    def __init__(self, actor, n_q: int, m: int, member: int = 0, method: str = "crown-ibp",
                 arithmetic: str = "float32"):
        self.net = ReluNetwork.from_batched(actor, member, arithmetic)
        self.arithmetic = arithmetic
        self.actor = actor.sliced(member, member + 1)
        self.n_q, self.m, self.method = int(n_q), int(m), method
        expected = 4 + self.n_q + self.m
        if self.net.in_dim != expected:
            raise ConfigError(f"the actor takes {self.net.in_dim} inputs but the task's "
                              f"observation has {expected} (4 + {n_q} automaton states + "
                              f"{m} V bits): policy and config do not match")

    def _observation_box(self, lo, hi, q, v):
        return observation_box(lo, hi, _fixed_part(q, v, self.n_q, self.m),
                               self.net.arithmetic.cast)

    def action_bounds(self, lo, hi, q, v):
        olo, ohi = self._observation_box(lo, hi, q, v)
        point = bool((lo == hi).all())      # IBP is exact on points (up to rounding)
        return network_output_bounds(self.net, olo, ohi, "ibp" if point else self.method)

    def bounds_with_jacobian(self, lo, hi, q, v):
        olo, ohi = self._observation_box(lo, hi, q, v)
        alo, ahi, jlo, jhi, err = network_bounds_with_jacobian(self.net, olo, ohi, self.method)
        # chain rule through the observation map: ∂(x, y, cos θ, sin θ)/∂(x, y, θ)
        clo, chi = icos(lo[:, 2], hi[:, 2])
        slo, shi = isin(lo[:, 2], hi[:, 2])
        gl, gh = jlo[:, :, :4], jhi[:, :, :4]
        a_lo, a_hi = imul(gl[:, :, 2], gh[:, :, 2], -shi[:, None], -slo[:, None])
        b_lo, b_hi = imul(gl[:, :, 3], gh[:, :, 3], clo[:, None], chi[:, None])
        jac_lo = np.stack([gl[:, :, 0], gl[:, :, 1], a_lo + b_lo], axis=2)
        jac_hi = np.stack([gh[:, :, 0], gh[:, :, 1], a_hi + b_hi], axis=2)
        return alo, ahi, jac_lo, jac_hi, err

    def actions(self, obs, states, q, v):
        if self.arithmetic == "float64":
            s = np.asarray(states, dtype=np.float64)
            o = np.concatenate([s[:, :2], np.cos(s[:, 2:3]), np.sin(s[:, 2:3]),
                                _fixed_part(q, v, self.n_q, self.m)], axis=1)
            with torch.no_grad():
                return self.net.forward(torch.from_numpy(o)).numpy()
        with torch.no_grad():
            return self.actor(torch.from_numpy(np.ascontiguousarray(obs))[None])[0].double(
            ).numpy()


class PursuitController:
    """Proportional pursuit of ``targets[q]``: v = ``speed``,
    φ = clip(k·sin ε + k_back·max(−cos ε, 0), −1, 1), ε the angle from the heading to the target.

    With heading h = (cos θ, sin θ) and e = target − (x, y): sin ε = (h × e)/|e| (> 0: target
    to the left), cos ε = (h · e)/|e| (< 0: target behind, then turn left). φ is increasing
    in sin ε and decreasing in cos ε, so the interval method evaluates it at the endpoints of
    their intervals, which come from interval products with 1/|e| ∈ [1/max|e|, 1/min|e|].

    Parameters
    ----------
    targets : mapping q → (x, y); states without a target stop (v = φ = 0).
    """

    def __init__(self, targets: Mapping[int, tuple[float, float]], speed: float = 1.0,
                 k: float = 1.0, k_back: float = 1.0):
        self.targets = {int(q): (float(x), float(y)) for q, (x, y) in targets.items()}
        self.speed, self.k, self.k_back = float(speed), float(k), float(k_back)

    def _goal(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q = np.asarray(q)
        gx, gy, has = np.zeros(len(q)), np.zeros(len(q)), np.zeros(len(q), dtype=bool)
        for state, (x, y) in self.targets.items():
            sel = q == state
            gx[sel], gy[sel], has[sel] = x, y, True
        return gx, gy, has

    def _law(self, sin_lo, sin_hi, cos_lo, cos_hi, has):
        phi_lo = np.clip(self.k * sin_lo + self.k_back * np.maximum(-cos_hi, 0), -1, 1)
        phi_hi = np.clip(self.k * sin_hi + self.k_back * np.maximum(-cos_lo, 0), -1, 1)
        v = np.where(has, self.speed, 0.0)
        return (np.stack([v, np.where(has, phi_lo, 0.0)], 1),
                np.stack([v, np.where(has, phi_hi, 0.0)], 1))

    def action_bounds(self, lo, hi, q, v):
        return self.bounds_with_jacobian(lo, hi, q, v)[:2]

    def bounds_with_jacobian(self, lo, hi, q, v):
        """Bounds, and the Jacobian: φ is Lipschitz in (sin ε, cos ε) away from the target,
        dφ/dε = k cos ε + k_back sin ε [cos ε < 0] (times [0, 1] where the clip may act),
        ∂ε/∂(x, y, θ) = (e_y, −e_x)/|e|², −1."""
        gx, gy, has = self._goal(q)
        exl, exh = gx - hi[:, 0], gx - lo[:, 0]
        eyl, eyh = gy - hi[:, 1], gy - lo[:, 1]
        # 1/|e| over the box: the nearest and farthest points of the box to the target.
        near = np.hypot(np.maximum(0, np.maximum(exl, -exh)), np.maximum(0, np.maximum(eyl, -eyh)))
        far = np.hypot(np.maximum(np.abs(exl), np.abs(exh)), np.maximum(np.abs(eyl), np.abs(eyh)))
        inv_lo = 1.0 / np.maximum(far, 1e-300)
        inv_hi = np.where(near > 0, 1.0 / np.maximum(near, 1e-300), np.inf)
        cl, ch = icos(lo[:, 2], hi[:, 2])
        sl, sh = isin(lo[:, 2], hi[:, 2])
        a1, b1 = imul(cl, ch, eyl, eyh)
        a2, b2 = imul(sl, sh, exl, exh)
        a3, b3 = imul(cl, ch, exl, exh)
        a4, b4 = imul(sl, sh, eyl, eyh)
        with np.errstate(invalid="ignore"):
            s_lo, s_hi = imul(a1 - b2, b1 - a2, inv_lo, inv_hi)
            c_lo, c_hi = imul(a3 + a4, b3 + b4, inv_lo, inv_hi)
        # |sin ε|, |cos ε| ≤ 1; inf·0 (target inside the box) gives NaN: anything goes.
        s_lo, c_lo = (np.nan_to_num(np.maximum(x, -1), nan=-1) for x in (s_lo, c_lo))
        s_hi, c_hi = (np.nan_to_num(np.minimum(x, 1), nan=1) for x in (s_hi, c_hi))
        alo, ahi = self._law(s_lo, s_hi, c_lo, c_hi, has)
        back_lo = np.where(c_hi < 0, self.k_back * s_lo,
                           np.where(c_lo >= 0, 0.0, np.minimum(0.0, self.k_back * s_lo)))
        back_hi = np.where(c_hi < 0, self.k_back * s_hi,
                           np.where(c_lo >= 0, 0.0, np.maximum(0.0, self.k_back * s_hi)))
        d_lo, d_hi = self.k * c_lo + back_lo, self.k * c_hi + back_hi
        raw_lo = self.k * s_lo + self.k_back * np.maximum(-c_hi, 0)
        raw_hi = self.k * s_hi + self.k_back * np.maximum(-c_lo, 0)
        clipped = (raw_hi > 1) | (raw_lo < -1)
        d_lo, d_hi = np.where(clipped, np.minimum(d_lo, 0), d_lo), \
            np.where(clipped, np.maximum(d_hi, 0), d_hi)
        flat = (raw_lo > 1) | (raw_hi < -1)
        d_lo, d_hi = np.where(flat, 0.0, d_lo), np.where(flat, 0.0, d_hi)
        inv2 = inv_lo ** 2, np.minimum(inv_hi, 1e6) ** 2
        ex_lo, ex_hi = imul(eyl, eyh, *inv2)               # ∂ε/∂x = e_y / |e|²
        ey_lo, ey_hi = imul(-exh, -exl, *inv2)             # ∂ε/∂y = −e_x / |e|²
        n = len(lo)
        jlo, jhi = np.zeros((n, 2, 3)), np.zeros((n, 2, 3))
        jlo[:, 1, 0], jhi[:, 1, 0] = imul(d_lo, d_hi, ex_lo, ex_hi)
        jlo[:, 1, 1], jhi[:, 1, 1] = imul(d_lo, d_hi, ey_lo, ey_hi)
        jlo[:, 1, 2], jhi[:, 1, 2] = -d_hi, -d_lo
        inside = ~np.isfinite(inv_hi)                      # target in the box: not Lipschitz
        jlo[inside], jhi[inside] = -1e9, 1e9
        jlo[~has], jhi[~has] = 0.0, 0.0
        return alo, ahi, jlo, jhi, np.full((n, 2), 1e-12)

    def actions(self, obs, states, q, v):
        gx, gy, has = self._goal(q)
        ex, ey = gx - states[:, 0], gy - states[:, 1]
        c, s = np.cos(states[:, 2]), np.sin(states[:, 2])
        dist = np.maximum(np.hypot(ex, ey), 1e-300)
        sin_e, cos_e = (c * ey - s * ex) / dist, (c * ex + s * ey) / dist
        return self._law(sin_e, sin_e, cos_e, cos_e, has)[0]


class HeadingController:
    """Proportional heading control: v = ``speed``, φ = clip(k · wrap(θ*_q − θ), −1, 1).

    In automaton state q with a reference heading ``headings[q]`` the car drives at constant
    speed and steers its heading to θ*_q; in states without one it stops. In example 1 the
    diagonal y = x runs through a and then b, so θ* = π/4 in q₀ and q₁ drives every car near
    the diagonal south-west of a through a and on into b: an obvious certified region. Its
    Jacobian is ∂φ/∂θ ∈ [−k, 0] (0 where saturated), nothing else, so it gets mean-value
    successor boxes; boxes whose heading error crosses ±π (where wrap jumps) get φ ∈ [−1, 1]
    and an unbounded Jacobian (natural bounds only).
    """

    def __init__(self, headings: Mapping[int, float], speed: float = 1.0, k: float = 2.0):
        self.headings = {int(q): float(h) for q, h in headings.items()}
        self.speed, self.k = float(speed), float(k)

    def _ref(self, q):
        q = np.asarray(q)
        ref, has = np.zeros(len(q)), np.zeros(len(q), dtype=bool)
        for state, h in self.headings.items():
            ref[q == state], has[q == state] = h, True
        return ref, has

    def _error(self, lo, hi, q):
        ref, has = self._ref(q)
        elo, ehi = ref - hi[:, 2], ref - lo[:, 2]
        shift = 2 * np.pi * np.floor((0.5 * (elo + ehi) + np.pi) / (2 * np.pi))
        elo, ehi = elo - shift, ehi - shift
        smooth = (elo > -np.pi) & (ehi < np.pi)
        return elo, ehi, smooth, has

    def bounds_with_jacobian(self, lo, hi, q, v):
        elo, ehi, smooth, has = self._error(lo, hi, q)
        plo = np.where(smooth, np.clip(self.k * elo, -1, 1), -1.0)
        phi = np.where(smooth, np.clip(self.k * ehi, -1, 1), 1.0)
        saturated = (np.abs(self.k * elo) > 1) | (np.abs(self.k * ehi) > 1)
        d_lo = np.where(smooth, -self.k, -1e9)
        d_hi = np.where(smooth & ~saturated, -self.k, np.where(smooth, 0.0, 1e9))
        n = len(lo)
        speed = np.where(has, self.speed, 0.0)
        alo = np.stack([speed, np.where(has, plo, 0.0)], 1)
        ahi = np.stack([speed, np.where(has, phi, 0.0)], 1)
        jlo, jhi = np.zeros((n, 2, 3)), np.zeros((n, 2, 3))
        jlo[:, 1, 2], jhi[:, 1, 2] = np.where(has, d_lo, 0), np.where(has, d_hi, 0)
        return alo, ahi, jlo, jhi, np.full((n, 2), 1e-12)

    def action_bounds(self, lo, hi, q, v):
        return self.bounds_with_jacobian(lo, hi, q, v)[:2]

    def actions(self, obs, states, q, v):
        ref, has = self._ref(q)
        err = np.mod(ref - states[:, 2] + np.pi, 2 * np.pi) - np.pi
        return np.stack([np.where(has, self.speed, 0.0),
                         np.where(has, np.clip(self.k * err, -1, 1), 0.0)], 1)


def heading_network(n_q: int, m: int, headings: Mapping[int, float], speed: float = 0.9,
                    gain: float = 2.0):
    """A hand-made ReLU actor (a one-member :class:`~ltlcert.rl.networks.BatchedMLP`) for
    heading control: in automaton state q with a reference ``headings[q]`` = θ*,
    v = ``speed`` and φ = tanh(k·sin(θ* − θ)); in other states v = φ = 0.

    sin(θ* − θ) = sin θ*·cos θ − cos θ*·sin θ is linear in the observation. Per q one ReLU
    carries k·sin(θ* − θ) + B with B = k + 1 when q is the automaton state and is off
    (−B + k sin < 0) otherwise, and one carries onehot_q, which takes the B off again and
    gives the speed. Every ReLU is stable on every set, so the network is exact under DeepZ:
    its region is easy to find by simulation, and it is certified by the same network code
    as a trained actor (the region engine's tests)."""
    from ltlcert.rl.networks import BatchedMLP

    if not 0 < speed < 1:
        raise ConfigError(f"speed must lie in (0, 1), got {speed}")
    n_in, qs = 4 + int(n_q) + int(m), sorted(int(q) for q in headings)
    actor = BatchedMLP(1, n_in, 2, (2 * len(qs),), "tanh")
    big = float(gain) + 1.0
    with torch.no_grad():
        w1, b1, w2 = actor.weights[0][0], actor.biases[0][0, 0], actor.weights[1][0]
        for i, q in enumerate(qs):
            h = float(headings[q])
            w1[2, 2 * i], w1[3, 2 * i] = gain * np.sin(h), -gain * np.cos(h)
            w1[4 + q, 2 * i], b1[2 * i] = 2 * big, -big
            w1[4 + q, 2 * i + 1] = 1.0
            w2[2 * i, 1], w2[2 * i + 1, 1] = 1.0, -big
            w2[2 * i + 1, 0] = float(np.arctanh(speed))
    return actor


def simulate(controller: Controller, task, states: np.ndarray, horizon: int,
             q0: int | None = None) -> np.ndarray:
    """Closed-loop success of ``controller`` from ``states`` (n, 3), q0 (default the LDBA's
    initial state), V full: ``ltlcert.rl.evaluate.success_criterion`` over ``horizon`` steps.

    Returns (n,) bool.
    """
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.rl.evaluate import rounds_needed, success_criterion

    n = len(states)
    env = ProductEnv(task, n, q_init="fixed", max_steps=horizon, auto_reset=False)
    obs = env.reset(states=np.asarray(states, float),
                    q=task.ldba.initial if q0 is None else int(q0))
    acc = np.asarray(task.ldba.acc, dtype=bool)
    hits = np.zeros((n, horizon, acc.shape[0]), dtype=bool)
    trap = np.zeros((n, horizon), dtype=bool)
    for t in range(horizon):
        q_before = env.q
        a = controller.actions(obs, env.state, env.q, env.v)
        obs, _, _, _, info = env.step(np.asarray(a, dtype=np.float64))
        hits[:, t] = acc[:, q_before, info["label"]].T
        trap[:, t] = info["trap"]
    return success_criterion(hits, trap, rounds_needed(task))


class AbstractionController:
    """π* of a grid abstraction's product run on the car: at every step the action of the
    product state (cell holding the car, q, V) — exactly ``abstraction_controller_rollout``
    of ``ltlcert.certify.crossval`` (states outside the product, or without a choice, take
    the abstraction's last action, as there).

    Over a box its action bound is the hull of the actions of every cell the box meets (the
    box padded by 10⁻⁹, so that θ wrapped by the env in floating point cannot land in a cell
    the range missed); more than ``max_cells`` cells give the whole action box. There is no
    Jacobian (the law is piecewise constant), so successors use the natural enclosure.
    ε-choices are not supported (none of the paper's configs has an ε-edge).

    Parameters
    ----------
    prod : the abstraction's product (``inst.prod``); ab : the Abstraction;
    policy : (n_product,) choice per product state (``optimal_policy(...).policy``).
    """

    def __init__(self, prod, ab, policy: np.ndarray, max_cells: int = 64):
        self.prod, self.ab, self.max_cells = prod, ab, int(max_cells)
        choice = np.asarray(policy, dtype=np.int64)
        mdp_choice = prod.choice_mdp[np.maximum(choice, 0)]
        if ((choice >= 0) & (mdp_choice < 0)).any():
            raise ConfigError("π* takes ε-choices: not supported by AbstractionController")
        acts = np.asarray(ab.actions, dtype=np.float64)
        stop = len(acts) - 1
        idx = np.where((choice >= 0) & (mdp_choice >= 0),
                       ab.mdp.actions[np.maximum(mdp_choice, 0)], stop)
        self.table = np.concatenate([acts[idx], acts[stop:]])     # row −1: absent

    def _rows(self, cells: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.prod.index(cells, q, v)

    def actions(self, obs, states, q, v):
        cells = self.ab.grid.cell_of(np.asarray(states, dtype=np.float64))
        return self.table[self._rows(cells, q, v)]

    def action_bounds(self, lo, hi, q, v):
        g = self.ab.grid
        xmin, _, ymin, _ = g.bounds
        base = np.array([xmin, ymin, -np.pi])
        dims = np.array([g.nx, g.ny, g.nt])
        i0 = np.floor((np.asarray(lo, float) - 1e-9 - base) / g.steps).astype(np.int64)
        i1 = np.floor((np.asarray(hi, float) + 1e-9 - base) / g.steps).astype(np.int64)
        i0[:, :2], i1[:, :2] = np.clip(i0[:, :2], 0, dims[:2] - 1), \
            np.clip(i1[:, :2], 0, dims[:2] - 1)
        span = i1 - i0 + 1
        span[:, 2] = np.minimum(span[:, 2], g.nt)
        count = span.prod(axis=1)
        n = len(lo)
        alo, ahi = np.full((n, 2), np.inf), np.full((n, 2), -np.inf)
        small = np.flatnonzero(count <= self.max_cells)
        if len(small):
            rep = np.repeat(small, count[small])
            k = np.arange(len(rep)) - np.repeat(np.cumsum(count[small]) - count[small],
                                                 count[small])
            sp = span[rep]
            off = np.stack([k % sp[:, 0], (k // sp[:, 0]) % sp[:, 1],
                            k // (sp[:, 0] * sp[:, 1])], 1)
            ijk = i0[rep] + off
            ijk[:, 2] %= g.nt
            cells = (ijk[:, 0] * g.ny + ijk[:, 1]) * g.nt + ijk[:, 2]
            a = self.table[self._rows(cells, np.asarray(q)[rep], np.asarray(v)[rep])]
            np.minimum.at(alo, rep, a)
            np.maximum.at(ahi, rep, a)
        big = count > self.max_cells
        alo[big], ahi[big] = self.table.min(axis=0), self.table.max(axis=0)
        return alo, ahi
