"""Zonotope reach tubes: the closed loop of a ReLU policy followed as a set that keeps its
correlations.

A box tube (:mod:`~ltlcert.verify.tubes`) loses, at every step, the correlation between a
state and its successor: the successor box of a rotated or sheared box is its hull, and for a
steep policy the loss compounds (the wrapping effect; Moore 1966, Kühn 1998). A zonotope
Z = {c + Σ_i ε_i g_i : ε ∈ [−1, 1]^K} is closed under affine maps, so a linear part is carried
*exactly* and only the non-linear remainders add new generators. This is the set
representation of closed-loop tools such as CORA (Althoff 2015), NNV (Tran et al. 2020) and,
for the network, DeepZ (Singh et al. 2018, "Fast and effective robustness certification").

One car step from a state zonotope Z (generators as rows, (N, K, 3)):

1. **Observation** o = (x, y, cos θ, sin θ, one-hot q, V bits): x, y are affine; cos θ is
   replaced by its tangent at c_θ, cos c_θ − sin c_θ·(θ − c_θ), plus a new generator of size
   r_θ²/2 (|cos''| ≤ 1 and |θ − c_θ| ≤ r_θ), likewise sin. The cast of the observation to the
   network's precision adds a generator of its relative error on each entry (as
   :func:`~ltlcert.verify.network_bounds.observation_box`).
2. **Network** (DeepZ). A linear layer maps centre and generators exactly. A ReLU whose
   pre-activation range [l, u] (from the zonotope's hull) straddles 0 becomes λz + μ ± μ with
   λ = u/(u − l) and μ = max(−λl, u(1 − λ))/2 (relu(z) − λz ∈ [0, 2μ] on [l, u]); stable
   ReLUs are exact. The rounding of the network's evaluation in its precision
   (:func:`~ltlcert.verify.network_bounds.rounding_margin`, over the hulls; float32 as the env
   runs it, or float64, :data:`~ltlcert.verify.network_bounds.ARITHMETICS`) adds a generator
   per output. tanh on [l, u] becomes λz + μ ± r with λ the chord's slope and μ ± r the
   range of tanh(z) − λz on [l, u] (:func:`_tanh`), plus the precision's tanh error. The env's clip of actions to [−1, 1] is
   min(max(a, −1), 1) = a − relu(a − 1) (then + relu(−1 − a)), each relu relaxed as above.
3. **Car step** f(s, a) on the joint zonotope of (s, a), which shares the generators of s:
   mean-value form about a point p of its hull box B, f(z) = f(p) + J(ξ)(z − p) with ξ ∈ B,
   so f(z) ∈ f(p) + J₀(z − p) + (J(B) − J₀)(z − p): J₀ the midpoint of the interval Jacobian
   J(B) (:func:`~ltlcert.verify.successors.step_jacobians`) maps the generators exactly, and
   |J(B) − J₀|·(|c − p| + r) (r the hull's radius) is the remainder, one new generator per
   state dimension. f(p) is the natural interval enclosure at the point, padded for float64
   rounding (:func:`~ltlcert.verify.successors.successor_box`); positions are then clipped to
   the workspace (relu relaxations where the hull meets a wall). θ stays unwrapped: the
   observation and the dynamics are 2π-periodic, and the successor's θ padding covers the
   rounding of the env's wrap.
4. **Order reduction** (Girard 2005): the generators beyond ``order`` with the smallest
   ‖g‖₁ − ‖g‖∞ are replaced by the box of their sum, three axis-aligned generators; the
   zonotope only grows.

Soundness: each of the four maps returns a zonotope that contains the image of every point
of its input (the relaxations are enclosures over the input's hull, which contains the
zonotope), so by induction on the step every state the closed loop reaches lies in the
zonotope. Float64 rounding of the zonotope arithmetic is covered as in
:mod:`~ltlcert.verify.network_bounds` (its margins are computed with a multiple of the unit
roundoff) and by :data:`~ltlcert.verify.intervals.PAD` plus a relative 10⁻¹² on the
step's linear part; every hull is widened by a relative 10⁻¹².

The automaton is handled as in the box tubes, per zonotope and per letter its hull box can
carry, without cutting the zonotope to the letter (a superset is sound). The tube engine of
:mod:`~ltlcert.verify.tubes` drives both set kinds (``certify_tubes(..., sets="zonotopes")``).
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np
import torch

from ltlcert.envs.car import _bounds_tuple
from ltlcert.errors import ConfigError
from ltlcert.verify.abstraction import AutomatonTables, box_letters
from ltlcert.verify.controllers import _fixed_part
from ltlcert.verify.intervals import PAD
from ltlcert.verify.network_bounds import ReluNetwork, rounding_margin
from ltlcert.verify.successors import step_jacobians, successor_box

__all__ = ["hull", "box_zonotope", "observation_zonotope", "network_zonotope",
           "step_zonotope", "reduce_order", "closed_loop_zonotope", "zonotope_outcomes"]

_REL = 1e-12                # relative widening of every hull and of the step's linear part


def hull(c: np.ndarray, G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The interval hull of zonotopes: centre (N, d), generators (N, K, d) → lo, hi (N, d)."""
    r = np.abs(G).sum(axis=1) * (1 + _REL) + 4e-16 * np.abs(c)
    return c - r, c + r


def box_zonotope(lo: np.ndarray, hi: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Boxes (N, d) as zonotopes with ``k`` ≥ d generators (the extra ones zero)."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    n, d = lo.shape
    G = np.zeros((n, max(k, d), d))
    G[:, np.arange(d), np.arange(d)] = 0.5 * (hi - lo) * (1 + _REL)
    return 0.5 * (lo + hi), G


def _with_diag(G: np.ndarray, e: np.ndarray, cols: np.ndarray | None = None) -> np.ndarray:
    """Append one new generator e[:, j] on each dimension j of ``cols`` (default: all)."""
    cols = np.arange(e.shape[1]) if cols is None else cols
    if not len(cols):
        return G
    E = np.zeros((G.shape[0], len(cols), G.shape[2]))
    E[:, np.arange(len(cols)), cols] = e[:, cols]
    return np.concatenate([G, E], axis=1)


def _relaxation(l: np.ndarray, u: np.ndarray):
    """DeepZ's ReLU over pre-activation bounds [l, u]: relu(z) ∈ λz + μ ± μ. Returns λ, μ
    and which entries are unstable (l < 0 < u; elsewhere μ = 0 and the map is exact)."""
    active, unstable = l >= 0, (l < 0) & (u > 0)
    lam = np.where(active, 1.0, np.where(unstable, u / np.where(unstable, u - l, 1.0), 0.0))
    mu = np.where(unstable, 0.5 * np.maximum(-lam * l, u * (1 - lam)) * (1 + _REL), 0.0)
    return lam, mu, unstable


def _relu(c: np.ndarray, G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """DeepZ's ReLU on every dimension (module docstring, item 2)."""
    lam, mu, unstable = _relaxation(*hull(c, G))
    c, G = lam * c + mu, G * lam[:, None, :]
    return c, _with_diag(G, mu, np.flatnonzero(unstable.any(axis=0)))


def _relu_dim(c, G, d: int, shift: np.ndarray, sign: float):
    """relu(sign·(z_d − shift)) relaxed on dimension d: returns λ and the new generator's
    size μ (λ(sign·(z_d − shift)) + μ ± μ)."""
    zc = sign * (c[:, d] - shift)
    r = np.abs(G[:, :, d]).sum(axis=1) * (1 + _REL) + 4e-16 * np.abs(c[:, d])
    lam, mu, _ = _relaxation(zc - r, zc + r)
    return lam, mu


def _clip_dim(c: np.ndarray, G: np.ndarray, d: int, lo: float, hi: float):
    """min(max(z_d, lo), hi) on dimension d, as z − relu(z − hi) then + relu(lo − z)."""
    for shift, sign in ((hi, 1.0), (lo, -1.0)):
        l, u = hull(c[:, d:d + 1], G[:, :, d:d + 1])
        if not ((u[:, 0] > hi) if sign > 0 else (l[:, 0] < lo)).any():
            continue
        lam, mu = _relu_dim(c, G, d, np.full(len(c), shift), sign)
        # z − sign·relu(sign(z − shift)) = (1 − λ) z + λ·shift − sign·μ ± μ
        c = c.copy()
        G = G.copy()
        c[:, d] = (1 - lam) * c[:, d] + lam * shift - sign * mu
        G[:, :, d] = G[:, :, d] * (1 - lam)[:, None]
        e = np.zeros_like(c)
        e[:, d] = mu
        G = _with_diag(G, e, np.array([d]) if (mu > 0).any() else np.zeros(0, dtype=int))
    return c, G


def observation_zonotope(c: np.ndarray, G: np.ndarray, fixed: np.ndarray, cast: float
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The observation of state zonotopes (module docstring, item 1), converted to the
    network's precision (relative error ≤ ``cast``).

    c (N, 3), G (N, K, 3), fixed (N, F) → centre (N, 4 + F), generators (N, K + 4, 4 + F);
    the first K generators are the state's."""
    n, k, _ = G.shape
    th, gth = c[:, 2], G[:, :, 2]
    rth = np.abs(gth).sum(axis=1) * (1 + _REL)
    ct, st = np.cos(th), np.sin(th)
    oc = np.concatenate([c[:, :2], ct[:, None], st[:, None], fixed], axis=1)
    og = np.zeros((n, k, oc.shape[1]))
    og[:, :, :2] = G[:, :, :2]
    og[:, :, 2] = -st[:, None] * gth
    og[:, :, 3] = ct[:, None] * gth
    rem = np.zeros((n, 4))
    rem[:, 2:] = 0.5 * rth[:, None] ** 2 + 1e-15      # the tangent's error, float64's cos/sin
    lo, hi = hull(oc[:, :4], og[:, :, :4])
    e = cast * (np.maximum(np.abs(lo), np.abs(hi)) + rem) + rem        # + the cast
    return oc, _with_diag(og, np.pad(e, ((0, 0), (0, len(fixed[0])))), np.arange(4))


def network_zonotope(net: ReluNetwork, c: np.ndarray, G: np.ndarray,
                     unstable: list | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The actions of the network, evaluated in its precision, over input zonotopes (module
    docstring, item 2), clipped to [−1, 1] as the env clips them. The first K generators
    stay the input's. ``unstable``, if given, is appended, per hidden layer, (N,) the number
    of ReLUs whose pre-activation range straddles 0 (the activation pattern is not fixed on
    the set)."""
    lo, hi = hull(c, G)
    pre = []
    n_layers = len(net.weights)
    for layer, (w, b) in enumerate(zip(net.weights, net.biases)):
        w, b = w.numpy(), b.numpy()
        n, k, d = G.shape       # one 2-D product: a 3-D @ 2-D matmul loops over N
        c, G = c @ w + b, (G.reshape(n * k, d) @ w).reshape(n, k, -1)
        pre.append(hull(c, G))
        if layer < n_layers - 1:
            if unstable is not None:
                unstable.append(((pre[-1][0] < 0) & (pre[-1][1] > 0)).sum(axis=1))
            c, G = _relu(c, G)
    with torch.no_grad():
        e = rounding_margin(net, torch.from_numpy(lo), torch.from_numpy(hi),
                            [(torch.from_numpy(a), torch.from_numpy(z)) for a, z in pre]).numpy()
    G = _with_diag(G, e)
    if net.out_activation == "tanh":
        c, G = _tanh(c, G, net.arithmetic.tanh_pad)
    for d in range(c.shape[1]):
        c, G = _clip_dim(c, G, d, -1.0, 1.0)
    return c, G


def _tanh(c: np.ndarray, G: np.ndarray, pad: float) -> tuple[np.ndarray, np.ndarray]:
    """tanh on [l, u] as λz + μ ± r with λ the chord's slope (tanh(u) − tanh(l))/(u − l):
    g = tanh − λ·id is smooth, so its extremes on [l, u] are at l, u or where
    tanh'(z) = 1 − tanh(z)² = λ, z = ±artanh(√(1 − λ)); μ ± r is the range of g there.
    (The slope min(tanh'(l), tanh'(u)) of DeepZ makes g monotone but keeps only part of
    the correlation when [l, u] is wide; the chord keeps it all and leaves a smaller r.)
    g is flat at the critical points, so evaluating it at their rounded values misses its
    extreme by O(ε²); r is padded by 10⁻¹⁴ besides the precision's tanh error."""
    l, u = hull(c, G)
    tl, tu = np.tanh(l), np.tanh(u)
    wide = (u - l) > 1e-9
    chord = (tu - tl) / np.where(wide, u - l, 1.0)
    lam = np.where(wide, chord, 1 - tl ** 2).clip(0.0, 1.0)
    zc = np.arctanh(np.sqrt(np.clip(1 - lam, 0.0, 1 - 1e-16)))
    vals = [tl - lam * l, tu - lam * u]
    for z in (zc, -zc):
        inside = (z > l) & (z < u)
        vals.append(np.where(inside, np.tanh(z) - lam * z, vals[0]))
    gmin, gmax = np.minimum.reduce(vals), np.maximum.reduce(vals)
    mu, r = 0.5 * (gmin + gmax), 0.5 * (gmax - gmin) * (1 + _REL) + pad + 1e-14
    return lam * c + mu, _with_diag(G * lam[:, None, :], r)


def step_zonotope(c: np.ndarray, G: np.ndarray, ca: np.ndarray, Ga: np.ndarray, *,
                  dt: float, integrator: str, bounds) -> tuple[np.ndarray, np.ndarray]:
    """Successor zonotope of states (c, G (N, K, 3)) under actions (ca, Ga (N, Ka, 2)) whose
    first K generators are the states' (module docstring, item 3). → (N, 3), (N, Ka + 3, 3)."""
    if integrator not in ("rk4", "euler"):
        raise ConfigError(f"zonotope tubes support the rk4 and euler integrators, not "
                          f"{integrator!r} (use --engine tubes)")
    n, k, _ = G.shape
    gj = np.concatenate([np.pad(G, ((0, 0), (0, Ga.shape[1] - k), (0, 0))), Ga], axis=2)
    cj = np.concatenate([c, ca], axis=1)
    jlo, jhi = hull(cj, gj)
    jlo[:, 3:], jhi[:, 3:] = np.clip(jlo[:, 3:], -1, 1), np.clip(jhi[:, 3:], -1, 1)
    p = np.clip(cj, jlo, jhi)
    (slo, shi), (alo, ahi) = step_jacobians(jlo[:, :3], jhi[:, :3], jlo[:, 3:], jhi[:, 3:],
                                            dt, integrator)
    J_lo, J_hi = np.concatenate([slo, alo], axis=2), np.concatenate([shi, ahi], axis=2)
    J0, dJ = 0.5 * (J_lo + J_hi), 0.5 * (J_hi - J_lo)
    flo, fhi = successor_box(p[:, :3], p[:, :3], p[:, 3:], p[:, 3:], dt, integrator, bounds,
                             clip=False)
    dz = cj - p
    rz = np.abs(dz) + np.abs(gj).sum(axis=1)
    lin = np.einsum("nij,nj->ni", J0, dz)
    rem = (np.einsum("nij,nj->ni", dJ, rz) + 0.5 * (fhi - flo)
           + _REL * np.einsum("nij,nj->ni", np.abs(J0), rz) + PAD)
    c2 = 0.5 * (flo + fhi) + lin
    G2 = _with_diag(np.einsum("nkj,nij->nki", gj, J0), rem * (1 + _REL))
    xmin, xmax, ymin, ymax = _bounds_tuple(bounds)
    c2, G2 = _clip_dim(c2, G2, 0, xmin, xmax)
    return _clip_dim(c2, G2, 1, ymin, ymax)


def reduce_order(G: np.ndarray, order: int) -> np.ndarray:
    """Girard's reduction to exactly ``order`` + d generators (module docstring, item 4)."""
    n, k, d = G.shape
    if k <= order + d:
        return np.pad(G, ((0, 0), (0, order + d - k), (0, 0)))
    a = np.abs(G)
    score = a.sum(axis=2) - a.max(axis=2)
    idx = np.argpartition(-score, order - 1, axis=1)[:, :order]
    keep = np.zeros((n, k), dtype=bool)
    keep[np.arange(n)[:, None], idx] = True
    box = (a * ~keep[:, :, None]).sum(axis=1) * (1 + _REL)
    out = np.zeros((n, order + d, d))
    out[:, :order] = np.take_along_axis(G, idx[:, :, None], axis=1)
    out[:, order + np.arange(d), np.arange(d)] = box
    return out


def closed_loop_zonotope(net: ReluNetwork, fixed: np.ndarray, c: np.ndarray, G: np.ndarray,
                         *, order: int, dt: float, integrator: str, bounds,
                         unstable: list | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One step of the closed loop s ↦ f(s, π(s, q, V)) on state zonotopes, reduced to
    ``order`` + 3 generators. ``fixed`` (N, F): each zonotope's one-hot q and V bits;
    ``unstable`` as :func:`network_zonotope`."""
    oc, og = observation_zonotope(c, G, fixed, net.arithmetic.cast)
    ca, ga = network_zonotope(net, oc, og, unstable)
    c2, G2 = step_zonotope(c, G, ca, ga, dt=dt, integrator=integrator, bounds=bounds)
    return c2, reduce_order(G2, order)


def zonotope_outcomes(controller, tables: AutomatonTables, lo: np.ndarray, hi: np.ndarray,
                      horizon: int, *, dt: float, integrator: str, bounds, order: int = 20,
                      max_pieces: int = 32, max_extent: float = 1.0, chunk: int = 1000,
                      trace: Callable | None = None, deadline: float = np.inf
                      ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Follow N owner boxes as zonotope tubes from (q₀, V full); the same contract as
    :func:`~ltlcert.verify.tubes.tube_outcomes`.

    An owner is given up when it holds more than ``max_pieces`` zonotopes (one per automaton
    branch), or when a zonotope's hull grows wider than ``max_extent`` in x, y or θ.
    ``trace(j, c, G, slot, owner)`` sees the zonotopes of the live owners at every step j.

    When ``time.perf_counter()`` passes ``deadline`` the owners whose every branch has
    already closed in the accepting sink are still certified (their proof is complete);
    the others count as not certified, and ``finished`` is False.
    """
    net = getattr(controller, "net", None)
    if not isinstance(net, ReluNetwork):
        raise ConfigError("zonotope tubes need a network policy (PolicyController); use the "
                          "box tubes (--engine tubes) for other controllers")
    n = len(lo)
    dead = np.zeros(n, dtype=bool)
    steps = np.zeros(n, dtype=np.int64)
    c, G = box_zonotope(lo, hi, order + 3)
    slot = np.full(n, tables.initial, dtype=np.int64)
    owner = np.arange(n)
    for j in range(int(horizon) - 1):
        keep = ~dead[owner]
        c, G, slot, owner = c[keep], G[keep], slot[keep], owner[keep]
        if time.perf_counter() > deadline:
            open_ = np.bincount(owner, minlength=n) > 0
            return ~dead & ~open_, steps, False
        if not len(c):
            break
        if trace is not None:
            trace(j, c, G, slot, owner)
        piece, tgt = _branches(tables, c, G, slot, owner, dead, steps, j)
        if j == horizon - 2:            # a branch still open at the last step fails
            dead[owner[piece]] = True
            steps[owner[piece]] = j + 1
            break
        s = tables.state_of_slot(slot[piece])
        fixed = _fixed_part(tables.q_of[s], tables.v_of[s], controller.n_q, controller.m)
        parts = [closed_loop_zonotope(net, fixed[b], c[piece[b]], G[piece[b]], order=order,
                                      dt=dt, integrator=integrator, bounds=bounds)
                 for b in (slice(a, a + chunk) for a in range(0, len(piece), chunk))]
        c = np.concatenate([p[0] for p in parts]) if parts else c[:0]
        G = np.concatenate([p[1] for p in parts]) if parts else G[:0]
        slot, owner = tgt, owner[piece]
        hlo, hhi = hull(c, G)
        bad = ((hhi - hlo) > max_extent).any(axis=1)
        over = np.bincount(owner, minlength=n) > max_pieces
        lost = (np.bincount(owner[bad], minlength=n) > 0) | over
        steps[lost & ~dead] = j + 1
        dead |= lost
    return ~dead, steps, True


def _branches(tables, c, G, slot, owner, dead, steps, j):
    """The (zonotope, target slot) pairs to step: every letter the hull can carry; a trap
    fails the owner, the accepting sink closes the branch, and one zonotope goes on once per
    distinct target slot."""
    lo, hi = hull(c, G)
    piece, sigma = np.nonzero(box_letters(tables, lo, hi))
    tgt = tables.next_slot[slot[piece], sigma]
    own = owner[piece]
    trap, sink = tables.trap[tgt], tables.sink[tgt]
    dead[own[trap]] = True
    steps[own[trap]] = j
    np.maximum.at(steps, own[sink], j + 1)
    go = ~trap & ~sink & ~dead[own]
    key = np.unique(piece[go] * tables.n_slots + tgt[go])
    piece, tgt = key // tables.n_slots, key % tables.n_slots
    alive = ~dead[owner[piece]]
    return piece[alive], tgt[alive]
