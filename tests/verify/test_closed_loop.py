"""Witnesses for the closed-loop step (issue 13, item 4): the boxes ``macro_steps`` and the
mean-value form produce contain the env's successors under the controller's own actions —
random (64, 64)-like actors and the hand-written controllers, RK4 and Euler."""

import numpy as np
import pytest
import torch

from ltlcert.envs.car import car_step
from ltlcert.rl.networks import BatchedMLP
from ltlcert.verify.abstraction import _step
from ltlcert.verify.controllers import HeadingController, PolicyController, PursuitController

N_Q, M = 3, 1


def _actor(seed: int, scale: float) -> BatchedMLP:
    g = torch.Generator().manual_seed(seed)
    net = BatchedMLP(1, 4 + N_Q + M, 2, (32, 32), "tanh")
    for w, b in zip(net.weights, net.biases):
        w.copy_(torch.randn(w.shape, generator=g) * scale / w.shape[1] ** 0.5)
        b.copy_(torch.randn(b.shape, generator=g) * 0.3)
    return net


def _obs(states, q, v):
    return np.concatenate([states[:, :2].astype(np.float32),
                           np.cos(states[:, 2:3]).astype(np.float32),
                           np.sin(states[:, 2:3]).astype(np.float32),
                           np.eye(N_Q, dtype=np.float32)[q],
                           ((v[:, None] >> np.arange(M)) & 1).astype(np.float32)], axis=1)


def _check(ctrl, integrator: str, seed: int, width: float, n: int = 300, per: int = 40):
    rng = np.random.default_rng(seed)
    c = rng.uniform([-4.8, -4.8, -np.pi], [4.8, 4.8, np.pi], (n, 3))
    half = rng.uniform(0.2, 1.0, (n, 3)) * width
    lo = np.clip(c - half, [-5, -5, -10], [5, 5, 10])
    hi = np.clip(c + half, [-5, -5, -10], [5, 5, 10])
    q, v = rng.integers(0, N_Q, n), np.ones(n, dtype=int)
    plo, phi, mlo, mhi = _step(ctrl, lo, hi, q, v, dt=0.1, integrator=integrator,
                               bounds=(-5, 5, -5, 5))
    u = rng.uniform(size=(n, per, 3))
    u[:, 0], u[:, 1] = 0, 1
    s = (lo[:, None] + u * (hi - lo)[:, None]).reshape(-1, 3)
    qq, vv = np.repeat(q, per), np.repeat(v, per)
    a = ctrl.actions(_obs(s, qq, vv), s, qq, vv)
    nxt = car_step(s, a, integrator=integrator)
    rl, rh = np.repeat(plo, per, 0), np.repeat(phi, per, 0)
    ok = ((nxt[:, :2] >= rl[:, :2]) & (nxt[:, :2] <= rh[:, :2])).all(axis=1)
    ok &= np.mod(nxt[:, 2] - rl[:, 2], 2 * np.pi) <= rh[:, 2] - rl[:, 2]
    move = nxt[:, :2] - s[:, :2]
    ok &= ((move >= np.repeat(mlo, per, 0)) & (move <= np.repeat(mhi, per, 0))).all(axis=1)
    assert ok.all(), f"{int((~ok).sum())} of {len(ok)} closed-loop successors outside"
    return len(ok)


@pytest.mark.parametrize("integrator", ["rk4", "euler"])
@pytest.mark.parametrize("seed,scale,width", [(0, 1.0, 0.1), (1, 3.0, 0.05), (2, 1.5, 0.4)])
def test_policy_closed_loop_step_contains_successors(integrator, seed, scale, width):
    ctrl = PolicyController(_actor(seed, scale), N_Q, M, method="crown-ibp")
    _check(ctrl, integrator, seed, width)


@pytest.mark.parametrize("ctrl", [HeadingController({0: 0.3, 1: -2.0}, k=2.0),
                                  PursuitController({0: (1.0, 1.0), 2: (-3.0, 2.0)})],
                         ids=["heading", "pursuit"])
@pytest.mark.parametrize("width", [0.05, 0.5])
def test_hand_written_closed_loop_step_contains_successors(ctrl, width):
    _check(ctrl, "rk4", 5, width)


def test_mean_value_form_is_tighter_than_natural_under_feedback():
    """A box of heading errors shrinks under heading control in the mean-value form."""
    ctrl = HeadingController({0: 0.0}, k=2.0)
    lo, hi = np.array([[0.0, 0.0, -0.2]]), np.array([[0.2, 0.2, 0.2]])
    mv = _step(ctrl, lo, hi, np.array([0]), np.array([1]), dt=0.1, integrator="rk4",
               bounds=(-5, 5, -5, 5))

    class Natural:          # the same law without its Jacobian: natural extension only
        action_bounds = staticmethod(ctrl.action_bounds)

    nat = _step(Natural(), lo, hi, np.array([0]), np.array([1]), dt=0.1, integrator="rk4",
                bounds=(-5, 5, -5, 5))
    assert (mv[1] - mv[0])[0, 2] < 0.4 < (nat[1] - nat[0])[0, 2]


def test_letter_box_contains_every_state_with_that_label():
    from ltlcert.envs.task import make_task
    from ltlcert.envs.workspace import Workspace
    from ltlcert.verify.abstraction import AutomatonTables, box_letters, letter_box

    ws = Workspace((-5, 5, -5, 5), {"a": (-3.5, -2, -3.5, -2), "b": (-2.5, 3.5, 2, 3.5)})
    task = make_task("F(a & F b)", ws)
    tab = AutomatonTables.from_task(task)
    rng = np.random.default_rng(3)
    c = rng.uniform(-4.5, 4.5, (3000, 3))
    lo, hi = c - rng.uniform(0, 1.5, (3000, 3)), c + rng.uniform(0, 1.5, (3000, 3))
    can = box_letters(tab, lo, hi)
    pts = lo[:, None] + rng.uniform(size=(3000, 60, 3)) * (hi - lo)[:, None]
    lab = ws.letters(pts.reshape(-1, 3)[:, :2], task.ldba.aps).reshape(3000, 60)
    for sigma in range(4):
        rlo, rhi = letter_box(tab, lo, hi, sigma)
        has = lab == sigma
        assert can[has.any(axis=1), sigma].all()          # every carried letter is allowed
        inside = ((pts >= rlo[:, None]) & (pts <= rhi[:, None])).all(axis=2)
        assert inside[has].all()
