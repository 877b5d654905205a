"""Witnesses that the network bounds contain the float32 policy's outputs (issue 13, item 4).

Random small actors (BatchedMLP, as trained), random state boxes with random q and V; the
actor is evaluated in float32 on observations built as the env builds them. In all, well over
10⁵ sampled points; zero may fall outside.
"""

import numpy as np
import pytest
import torch
from hypothesis import given, settings, strategies as st

from ltlcert.rl.networks import BatchedMLP
from ltlcert.verify.network_bounds import (ReluNetwork, network_output_bounds,
                                           observation_box)


def _actor(seed: int, in_dim: int, hidden, scale: float) -> BatchedMLP:
    g = torch.Generator().manual_seed(seed)
    net = BatchedMLP(1, in_dim, 2, hidden, "tanh")
    for w, b in zip(net.weights, net.biases):
        w.copy_(torch.randn(w.shape, generator=g) * scale / w.shape[1] ** 0.5)
        b.copy_(torch.randn(b.shape, generator=g) * scale * 0.3)
    return net


def _float32_actions(net: BatchedMLP, states: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """The actions the env would get: observation cast to float32 as ProductEnv._obs does."""
    obs = np.concatenate([states[:, :2].astype(np.float32),
                          np.cos(states[:, 2:3]).astype(np.float32),
                          np.sin(states[:, 2:3]).astype(np.float32),
                          fixed.astype(np.float32)], axis=1)
    with torch.no_grad():
        return net(torch.from_numpy(obs)[None])[0].double().numpy()


def _random_boxes(rng, n: int, width: float):
    centre = rng.uniform([-5, -5, -4], [5, 5, 4], size=(n, 3))
    half = rng.uniform(0, width, size=(n, 3)) * np.array([1, 1, 1.3])
    return centre - half, centre + half


def _check(net: BatchedMLP, seed: int, n_boxes: int, per_box: int, width: float,
           method: str, n_q: int = 3, m: int = 1) -> int:
    rng = np.random.default_rng(seed)
    lo, hi = _random_boxes(rng, n_boxes, width)
    q = rng.integers(0, n_q, n_boxes)
    v = rng.integers(1, 1 << m, n_boxes) if m else np.zeros(n_boxes, int)
    fixed = np.concatenate([np.eye(n_q)[q], (v[:, None] >> np.arange(m)) & 1], axis=1)
    olo, ohi = observation_box(lo, hi, fixed)
    alo, ahi = network_output_bounds(ReluNetwork.from_batched(net), olo, ohi, method)
    assert (alo <= ahi).all()
    u = rng.uniform(size=(n_boxes, per_box, 3))
    pts = lo[:, None] + u * (hi - lo)[:, None]
    pts[:, 0], pts[:, -1] = lo, hi                    # the corners are the hardest points
    a = _float32_actions(net, pts.reshape(-1, 3), np.repeat(fixed, per_box, axis=0))
    a = a.reshape(n_boxes, per_box, 2)
    bad = (a < alo[:, None]) | (a > ahi[:, None])
    assert not bad.any(), f"{int(bad.sum())} of {a.size} outputs outside the {method} bounds"
    return a.shape[0] * a.shape[1]


@settings(max_examples=12)
@given(seed=st.integers(0, 2**31 - 1), hidden=st.sampled_from([(8,), (16, 16), (32, 16, 8)]),
       scale=st.sampled_from([0.5, 2.0, 5.0]), width=st.sampled_from([0.01, 0.3, 2.0]),
       method=st.sampled_from(["ibp", "crown-ibp", "crown"]))
def test_bounds_contain_sampled_outputs(seed, hidden, scale, width, method):
    net = _actor(seed, 8, hidden, scale)
    assert _check(net, seed, 100, 100, width, method) == 10_000   # 12 × 10⁴ ≥ 10⁵ points


def test_bounds_contain_outputs_of_the_trained_size():
    """(64, 64) — the default actor — with several V bits: 2·10⁴ more points per method."""
    net = _actor(7, 4 + 4 + 2, (64, 64), 1.5)
    for method in ("ibp", "crown-ibp", "crown"):
        _check(net, 11, 200, 100, 0.2, method, n_q=4, m=2)


def test_crown_is_never_looser_than_ibp_and_tighter_on_small_boxes():
    net = ReluNetwork.from_batched(_actor(3, 8, (32, 32), 2.0))
    rng = np.random.default_rng(0)
    lo, hi = _random_boxes(rng, 300, 0.05)
    olo, ohi = observation_box(lo, hi, np.tile([1.0, 0, 0, 1], (300, 1)))
    net_lin = ReluNetwork(net.weights, net.biases, None)
    il, ih = network_output_bounds(net_lin, olo, ohi, "ibp")
    cl, ch = network_output_bounds(net_lin, olo, ohi, "crown")
    assert (cl >= il - 1e-12).all() and (ch <= ih + 1e-12).all()
    assert (ch - cl).mean() < 0.8 * (ih - il).mean()


def test_observation_box_is_exact_for_cos_and_sin():
    lo = np.array([[0.0, 0.0, -0.1], [0.0, 0.0, 3.0], [0, 0, -7.0]])
    hi = np.array([[1.0, 1.0, 0.1], [1.0, 1.0, 3.3], [0, 0, 0.0]])
    olo, ohi = observation_box(lo, hi, np.zeros((3, 0)))
    assert ohi[0, 2] == pytest.approx(1.0) and olo[0, 2] == pytest.approx(np.cos(0.1))
    assert olo[1, 2] == pytest.approx(-1.0)               # π inside [3, 3.3]
    assert (olo[2, 2:] == pytest.approx(-1.0)) and (ohi[2, 2:] == pytest.approx(1.0))


def test_bad_inputs_are_named():
    from ltlcert.errors import ConfigError

    net = ReluNetwork.from_batched(_actor(0, 8, (4,), 1.0))
    with pytest.raises(ConfigError, match="bound method"):
        network_output_bounds(net, np.zeros((1, 8)), np.zeros((1, 8)), "lirpa")
    with pytest.raises(ConfigError, match=r"\(N, 8\)"):
        network_output_bounds(net, np.zeros((1, 7)), np.zeros((1, 7)))
    with pytest.raises(ConfigError, match="member 3"):
        ReluNetwork.from_batched(_actor(0, 8, (4,), 1.0), 3)
