"""Bounds on the actor's action over boxes of the car's state, observation map included.

The actor is a ReLU network with a tanh output (:class:`~ltlcert.rl.networks.BatchedMLP`),
fed the observation (x, y, cos θ, sin θ, one-hot q, V bits) of ``ltlcert.envs.product_env``
in float32. Over a box [x] × [y] × [θ] with q and V fixed this module computes an interval of
actions that contains the action the float32 policy outputs at every state of the box:

1. **Observation box** (:func:`observation_box`): x, y as given, cos and sin of the θ
   interval exactly (:func:`~ltlcert.verify.intervals.icos`), q and V as constants; every
   entry widened by one float32 ulp for the cast to float32.
2. **Pre-activation bounds**: interval bound propagation (IBP; Gowal et al. 2018, "On the
   effectiveness of interval bound propagation for training verifiably robust models"), and,
   with ``method="crown"``, the linear relaxation of CROWN (Zhang et al. 2018, "Efficient
   neural network robustness certification with general activation functions"): each ReLU
   between pre-activation bounds l < 0 < u is bounded above by u(z − l)/(u − l) and below by
   αz (α = 1 if u > −l, else 0), and the output is back-substituted to a linear function of
   the input whose extremes over the box are exact. CROWN's bounds are intersected with
   IBP's, so they are never looser. With ``"crown"`` every layer's bounds come from CROWN in
   turn; ``"crown-ibp"`` (the default of ``ltlcert certify``) back-substitutes only the output
   layer, over IBP bounds of the hidden layers (Zhang et al. 2020, "Towards stable and
   efficient training of verifiably robust neural networks"): 10–30× cheaper, since the
   hidden layers' back-substitution multiplies (N, 64, 64) matrices and the output's (N, 2, 64).
3. **Float32 rounding** (:func:`rounding_margin`): the float32 network differs from the exact
   one by at most E_L, propagated as E_k = E_{k−1}|W_k| + γ(n_k)((M_{k−1} + E_{k−1})|W_k| +
   |b_k|), with M the magnitude bound of the layer input and γ(n) = n u/(1 − n u) (Higham,
   *Accuracy and Stability of Numerical Algorithms*, 2002, §3.1) at u = 2⁻²³ — twice float32's
   unit roundoff, which also covers the float64 arithmetic of the bounds themselves.
4. **Output**: tanh is increasing, so the action interval is tanh of the pre-activation
   interval, widened by 10⁻⁶ for float32's tanh and intersected with [−1, 1] (the car clips
   actions to U = [−1, 1]²).

All functions are vectorised over N boxes (torch float64, chunked to bound memory).
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np
import torch

from ltlcert.errors import ConfigError
from ltlcert.rl.networks import dense_forward
from ltlcert.verify.intervals import icos, isin

__all__ = ["ReluNetwork", "observation_box", "interval_bounds", "crown_bounds",
           "rounding_margin", "network_output_bounds", "BOUND_METHODS", "ARITHMETICS"]

BOUND_METHODS = ("ibp", "crown-ibp", "crown")


@dataclass(frozen=True)
class Arithmetic:
    """How a policy's network is evaluated, and the rounding its bounds must cover.

    u : the unit of the forward-error bound γ(n) = n u/(1 − n u) (module docstring, item 3);
    cast : relative widening of the observation for its conversion to this precision;
    tanh_pad : absolute error allowed for the output tanh.
    """

    name: str
    u: float
    cast: float
    tanh_pad: float


#: float32: as the env and ``DDPG.act`` run the actor; u = 2⁻²³ is twice float32's unit
#: roundoff, which also covers the float64 arithmetic of the bounds. float64: the same
#: weights evaluated in float64 (``PolicyController(arithmetic="float64")``); u = 2⁻⁴⁹ is 16×
#: float64's unit roundoff: the network's own rounding (1×) and that of the bound
#: computation, which performs the same dot products on centres and radii (≤ 2×), with margin.
ARITHMETICS = {"float32": Arithmetic("float32", 2.0 ** -23, 2.0 ** -23, 1e-6),
               "float64": Arithmetic("float64", 2.0 ** -49, 2.0 ** -49, 1e-13)}


@dataclass(frozen=True)
class ReluNetwork:
    """One member of an actor: z_k = h_{k−1} W_k + b_k, h_k = ReLU(z_k), out = act(z_L).

    Attributes
    ----------
    weights : tuple of (in_k, out_k) float64 tensors
    biases : tuple of (out_k,) float64 tensors
    out_activation : "tanh" or None
    arithmetic : the precision the network is evaluated in (:data:`ARITHMETICS`); the bounds
        cover its rounding.
    """

    weights: tuple[torch.Tensor, ...]
    biases: tuple[torch.Tensor, ...]
    out_activation: str | None = "tanh"
    arithmetic: Arithmetic = ARITHMETICS["float32"]

    @classmethod
    def from_batched(cls, mlp, member: int = 0, arithmetic: str = "float32") -> "ReluNetwork":
        """Member ``member`` of a :class:`~ltlcert.rl.networks.BatchedMLP` (copied to float64),
        evaluated in ``arithmetic`` ("float32" or "float64")."""
        if not 0 <= member < mlp.n_members:
            raise ConfigError(f"member {member} does not exist: the network has "
                              f"{mlp.n_members} member(s) (0 … {mlp.n_members - 1})")
        if arithmetic not in ARITHMETICS:
            raise ConfigError(f"unknown arithmetic {arithmetic!r}; choose one of "
                              f"{tuple(ARITHMETICS)}")
        weights, biases = mlp.member_float64(member)
        return cls(weights, biases, mlp.out_activation, ARITHMETICS[arithmetic])

    @property
    def in_dim(self) -> int:
        return int(self.weights[0].shape[0])

    @property
    def widths(self) -> list[int]:
        return [int(w.shape[1]) for w in self.weights]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The exact (float64) network on inputs (N, in_dim)."""
        return dense_forward(x, self.weights, self.biases, self.out_activation)


def observation_box(lo: np.ndarray, hi: np.ndarray, fixed: np.ndarray,
                    cast: float = ARITHMETICS["float32"].cast) -> tuple[np.ndarray, np.ndarray]:
    """The observation interval of state boxes.

    Parameters
    ----------
    lo, hi : (N, 3) — the boxes [x] × [y] × [θ] (θ need not be wrapped: cos/sin are periodic).
    fixed : (N, F) — the constant part of the observation (one-hot q, V bits).
    cast : relative widening for the conversion to the network's precision.

    Returns
    -------
    (N, 4 + F) lower and upper observation bounds, widened for the cast.
    """
    clo, chi = icos(lo[:, 2], hi[:, 2])
    slo, shi = isin(lo[:, 2], hi[:, 2])
    olo = np.concatenate([lo[:, :2], clo[:, None], slo[:, None]], axis=1)
    ohi = np.concatenate([hi[:, :2], chi[:, None], shi[:, None]], axis=1)
    olo = olo - cast * np.abs(olo)
    ohi = ohi + cast * np.abs(ohi)
    f = np.asarray(fixed, dtype=np.float64)
    return np.concatenate([olo, f], axis=1), np.concatenate([ohi, f], axis=1)


def _linear_interval(w: torch.Tensor, b: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor):
    mid, rad = (lo + hi) / 2, (hi - lo) / 2
    c, r = mid @ w + b, rad @ w.abs()
    return c - r, c + r


def interval_bounds(net: ReluNetwork, lo: torch.Tensor, hi: torch.Tensor
                    ) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """IBP (Gowal et al. 2018): bounds of every pre-activation z_1 … z_L, each (N, out_k)."""
    out = []
    for k, (w, b) in enumerate(zip(net.weights, net.biases)):
        l, u = _linear_interval(w, b, lo, hi)
        out.append((l, u))
        lo, hi = l.clamp(min=0), u.clamp(min=0)
    return out


def _relaxation(l: torch.Tensor, u: torch.Tensor):
    """CROWN's ReLU relaxation: upper slope/intercept, lower slope (N, n)."""
    active, inactive = l >= 0, u <= 0
    unstable = ~active & ~inactive
    su = torch.where(active, 1.0, torch.where(unstable, u / (u - l).clamp(min=1e-300), 0.0))
    bu = torch.where(unstable, -su * l, 0.0)
    sl = torch.where(active, 1.0, torch.where(unstable & (u > -l), 1.0, 0.0))
    return su, bu, sl


def _back_substitute(net: ReluNetwork, k: int, pre: list, lo: torch.Tensor, hi: torch.Tensor):
    """CROWN bounds of z_k given the bounds ``pre`` of z_0 … z_{k−1} (0-based layers)."""
    n = lo.shape[0]
    w, b = net.weights[k], net.biases[k]
    a_u = w.T.expand(n, -1, -1)
    a_l = a_u
    c_u = b.expand(n, -1).clone()
    c_l = c_u.clone()
    for j in range(k - 1, -1, -1):
        su, bu, sl = _relaxation(*pre[j])
        pos_u, neg_u = a_u.clamp(min=0), a_u.clamp(max=0)
        pos_l, neg_l = a_l.clamp(min=0), a_l.clamp(max=0)
        c_u = c_u + (pos_u * bu[:, None, :]).sum(-1)
        c_l = c_l + (neg_l * bu[:, None, :]).sum(-1)
        a_u = pos_u * su[:, None, :] + neg_u * sl[:, None, :]
        a_l = pos_l * sl[:, None, :] + neg_l * su[:, None, :]
        wj, bj = net.weights[j], net.biases[j]
        c_u, c_l = c_u + a_u @ bj, c_l + a_l @ bj
        a_u, a_l = a_u @ wj.T, a_l @ wj.T
    mid, rad = ((lo + hi) / 2)[:, :, None], ((hi - lo) / 2)[:, :, None]
    upper = c_u + (a_u @ mid)[..., 0] + (a_u.abs() @ rad)[..., 0]
    lower = c_l + (a_l @ mid)[..., 0] - (a_l.abs() @ rad)[..., 0]
    return lower, upper


def crown_bounds(net: ReluNetwork, lo: torch.Tensor, hi: torch.Tensor,
                 hidden: str = "crown") -> list[tuple[torch.Tensor, torch.Tensor]]:
    """CROWN (Zhang et al. 2018) ∩ IBP bounds of every pre-activation, each (N, out_k).

    ``hidden="ibp"``: only the output layer is back-substituted (CROWN-IBP)."""
    ibp = interval_bounds(net, lo, hi)
    pre = [ibp[0]]      # one linear layer: the interval is exact
    last = len(net.weights) - 1
    for k in range(1, len(net.weights)):
        if hidden == "ibp" and k < last:
            pre.append(ibp[k])
            continue
        l, u = _back_substitute(net, k, pre, lo, hi)
        pre.append((torch.maximum(l, ibp[k][0]), torch.minimum(u, ibp[k][1])))
    return pre


def _bound_fn(method: str):
    if method not in BOUND_METHODS:
        raise ConfigError(f"unknown bound method {method!r}; choose one of {BOUND_METHODS}")
    if method == "ibp":
        return interval_bounds
    if method == "crown-ibp":
        return lambda net, lo, hi: crown_bounds(net, lo, hi, hidden="ibp")
    return crown_bounds


def rounding_margin(net: ReluNetwork, lo: torch.Tensor, hi: torch.Tensor, pre: list
                    ) -> torch.Tensor:
    """E_L (N, out): how far the float32 network's last pre-activation can be from the exact
    one, for inputs in [lo, hi] (module docstring, item 3)."""
    mag = torch.maximum(lo.abs(), hi.abs())
    err = torch.zeros_like(mag)
    for k, (w, b) in enumerate(zip(net.weights, net.biases)):
        n = w.shape[0] + 1
        u = net.arithmetic.u
        gamma = n * u / (1 - n * u)
        aw = w.abs()
        err = err @ aw + gamma * ((mag + err) @ aw + b.abs())
        mag = pre[k][1].clamp(min=0)
    return err


def _chunk_size(net: ReluNetwork) -> int:
    widest = max(net.widths + [net.in_dim])
    return max(1, int(4e6 // (widest * widest)))


def network_output_bounds(net: ReluNetwork, lo: np.ndarray, hi: np.ndarray,
                          method: str = "crown") -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the float32 network's output over input boxes.

    Parameters
    ----------
    net : ReluNetwork
    lo, hi : (N, in_dim) input boxes (already widened for any cast of the inputs).
    method : "ibp", "crown-ibp" or "crown".

    Returns
    -------
    (N, out) lower and upper bounds; with a tanh output they lie in [−1, 1].
    """
    return _bounds(net, lo, hi, method, jacobian=False)


def _bounds(net: ReluNetwork, lo, hi, method: str, jacobian: bool) -> tuple[np.ndarray, ...]:
    """The chunked loop behind both public bound functions (shapes as documented there)."""
    bound = _bound_fn(method)
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    if lo.ndim != 2 or lo.shape != hi.shape or lo.shape[1] != net.in_dim:
        raise ConfigError(f"input boxes must be (N, {net.in_dim}), got {lo.shape}/{hi.shape}")
    if (lo > hi).any():
        raise ConfigError("an input box has lo > hi")
    n_out = net.widths[-1]
    res: list[list[np.ndarray]] = [[np.zeros((0, n_out))], [np.zeros((0, n_out))]]
    if jacobian:
        res += [[np.zeros((0, n_out, net.in_dim))], [np.zeros((0, n_out, net.in_dim))],
                [np.zeros((0, n_out))]]
    step = _chunk_size(net) * (1 if method == "crown" else 4)
    with torch.no_grad():
        for i in range(0, len(lo), step):
            tl, th = torch.from_numpy(lo[i:i + step]), torch.from_numpy(hi[i:i + step])
            pre = bound(net, tl, th)
            e = rounding_margin(net, tl, th, pre)
            zl, zh = pre[-1][0] - e, pre[-1][1] + e
            if net.out_activation == "tanh":
                pad = net.arithmetic.tanh_pad
                zl = (zl.tanh() - pad).clamp(min=-1.0)
                zh = (zh.tanh() + pad).clamp(max=1.0)
                e = e + pad             # tanh is 1-Lipschitz
            vals = [zl, zh]
            if jacobian:
                mid, rad = jacobian_bounds(net, pre)
                vals += [mid - rad, mid + rad, e]
            for lst, val in zip(res, vals):
                lst.append(val.numpy())
    return tuple(np.concatenate(r) for r in res)


def _interval_diag(mid: torch.Tensor, rad: torch.Tensor, dmid: torch.Tensor, drad: torch.Tensor):
    """(M ± R) · diag(m ± r) column-wise, midpoint–radius (Rump 1999)."""
    rad = mid.abs() * drad[:, None, :] + rad * (dmid.abs() + drad)[:, None, :]
    return mid * dmid[:, None, :], rad


def jacobian_bounds(net: ReluNetwork, pre: list) -> tuple[torch.Tensor, torch.Tensor]:
    """Interval of the exact network's (Clarke) Jacobian ∂out/∂in over a box, from the
    pre-activation bounds ``pre`` of that box: ReLU' ∈ {0}, {1} or [0, 1] (unstable, or
    within 10⁻⁹ of 0), tanh' = 1 − tanh² over the last pre-activation interval.

    Returns midpoint and radius, each (N, out, in).
    """
    zl, zh = pre[-1]
    if net.out_activation == "tanh":
        near = torch.where((zl <= 0) & (zh >= 0), 0.0, torch.minimum(zl.abs(), zh.abs()))
        far = torch.maximum(zl.abs(), zh.abs())
        dhi, dlo = 1 - near.tanh() ** 2, 1 - far.tanh() ** 2
        dmid, drad = (dhi + dlo) / 2, (dhi - dlo) / 2
    else:
        dmid, drad = torch.ones_like(zl), torch.zeros_like(zl)
    w = net.weights[-1].T
    mid, rad = dmid[:, :, None] * w, drad[:, :, None] * w.abs()
    for k in range(len(net.weights) - 2, -1, -1):
        l, u = pre[k]
        active, inactive = l > 1e-9, u < -1e-9
        m = torch.where(active, 1.0, torch.where(inactive, 0.0, 0.5))
        r = torch.where(active | inactive, 0.0, 0.5)
        mid, rad = _interval_diag(mid, rad, m, r)
        wt = net.weights[k].T
        mid, rad = mid @ wt, rad @ wt.abs()
    return mid, rad


def network_bounds_with_jacobian(net: ReluNetwork, lo: np.ndarray, hi: np.ndarray,
                                 method: str = "crown"):
    """:func:`network_output_bounds` plus the interval Jacobian of the exact network and the
    largest distance of the float32 output from it.

    Returns
    -------
    out_lo, out_hi : (N, out) — as :func:`network_output_bounds`;
    jac_lo, jac_hi : (N, out, in) — ∂out/∂in of the exact network over each box;
    err : (N, out) — |float32 output − exact output| ≤ err over each box.
    """
    return _bounds(net, lo, hi, method, jacobian=True)
