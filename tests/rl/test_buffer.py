"""Replay buffer: ring wraparound, typed batches, and the bootstrapping target."""

import numpy as np
import pytest
import torch

from ltlcert.errors import ConfigError
from ltlcert.rl.buffer import ReplayBuffer
from ltlcert.rl.ddpg import DDPG, Batch, DDPGConfig

S, OD, AD = 2, 3, 2


def _add(buf, value, term=False, trunc=False):
    obs = np.full((S, OD), value, np.float32) + np.arange(S)[:, None] * 100
    return buf.add(obs, np.full((S, AD), value / 10), np.full(S, value), obs + 0.5,
                   np.full(S, term), np.full(S, trunc))


def test_ring_wraparound_keeps_the_last_capacity_transitions():
    buf = ReplayBuffer(S, 5, OD, AD)
    rows = [_add(buf, v) for v in range(7)]
    assert rows == [0, 1, 2, 3, 4, 0, 1]
    assert len(buf) == 5 and buf.pos == 2
    b = buf.view(torch.arange(5).repeat(S, 1))
    assert isinstance(b, Batch)
    assert b.rewards[0].tolist() == [5, 6, 2, 3, 4]          # rows 0, 1 overwritten
    assert b.obs[1, :, 0].tolist() == [105, 106, 102, 103, 104]  # member 1 has its own rows
    assert b.next_obs[0, 0].tolist() == [5.5] * OD
    torch.testing.assert_close(b.actions[0, 0], torch.full((AD,), 0.5))


def test_sample_is_uniform_per_member_and_reproducible():
    buf = ReplayBuffer(S, 50, OD, AD)
    for v in range(10):
        _add(buf, v)
    a = buf.sample(4000, torch.Generator().manual_seed(1))
    b = buf.sample(4000, torch.Generator().manual_seed(1))
    assert torch.equal(a.rewards, b.rewards)
    assert a.rewards.max() == 9 and a.rewards.min() == 0       # only filled rows
    counts = torch.bincount(a.rewards[0].long(), minlength=10).float()
    assert (counts - 400).abs().max() < 100
    assert not torch.equal(a.rewards[0], a.rewards[1])         # members sample apart
    torch.testing.assert_close(a.obs[1, :, 0], a.rewards[1] + 100)


def test_state_dict_round_trip_and_empty_sample():
    buf = ReplayBuffer(S, 8, OD, AD)
    with pytest.raises(ConfigError, match="empty replay buffer"):
        buf.sample(2, torch.Generator())
    for v in range(3):
        _add(buf, v, term=v == 1)
    other = ReplayBuffer(S, 8, OD, AD)
    other.load_state_dict(buf.state_dict())
    assert torch.equal(other.data, buf.data) and other.pos == 3 and other.size == 3
    with pytest.raises(ConfigError, match="incompatible"):
        ReplayBuffer(S, 8, OD + 1, AD).load_state_dict(buf.state_dict())


def test_terminated_cuts_bootstrap_but_truncated_does_not():
    """y = r + γ(1 − terminated)·Q'(s', π'(s')), checked against a hand computation with the
    target networks as plain nn.Sequential modules."""
    cfg = DDPGConfig(hidden=(8, 8), gamma=0.9)
    agent = DDPG(OD, AD, cfg, n_members=S, seed=0)
    buf = ReplayBuffer(S, 4, OD, AD)
    _add(buf, 1.0)                          # ordinary step
    _add(buf, 2.0, term=True)               # entered a trap: no bootstrap
    _add(buf, 3.0, trunc=True)              # time limit: bootstrap from the true next obs
    b = buf.view(torch.arange(3).repeat(S, 1))
    y = agent.td_target(b)
    for k in range(S):
        actor, critic = agent.actor_target.member(k), agent.critic_target.member(k)
        for j, (r, term) in enumerate([(1.0, 0), (2.0, 1), (3.0, 0)]):
            s2 = torch.full((OD,), r + 0.5 + 100 * k)
            with torch.no_grad():
                q2 = critic(torch.cat([s2, actor(s2)]))[0]
            expect = r + 0.9 * (1 - term) * q2
            assert abs(float(y[k, j]) - float(expect)) < 1e-5
    assert float(y[0, 1]) == 2.0


def test_a_per_transition_discount_reaches_the_target():
    """With a discount column, y = r + Γ(1 − terminated) Q'(s', π'(s')) with each row's Γ; a
    buffer without the column keeps its layout (R_p runs and checkpoints unchanged)."""
    cfg = DDPGConfig(hidden=(8, 8), gamma=0.9)
    agent = DDPG(OD, AD, cfg, n_members=S, seed=0)
    plain = ReplayBuffer(S, 4, OD, AD)
    buf = ReplayBuffer(S, 4, OD, AD, discounts=True)
    assert buf.width == plain.width + 1
    obs = np.zeros((S, OD), np.float32)
    for g, term in [(0.5, False), (0.9, False), (0.5, True)]:
        buf.add(obs, np.zeros((S, AD)), np.ones(S), obs + 1, np.full(S, term),
                np.zeros(S, bool), np.full(S, g))
        plain.add(obs, np.zeros((S, AD)), np.ones(S), obs + 1, np.full(S, term),
                  np.zeros(S, bool))
    rows = torch.arange(3).repeat(S, 1)
    b, p = buf.view(rows), plain.view(rows)
    assert p.discounts is None and torch.equal(b.discounts[0], torch.tensor([0.5, 0.9, 0.5]))
    y, y_plain = agent.td_target(b), agent.td_target(p)
    next_q = (y_plain[:, 0] - 1.0) / 0.9           # the same s' in every row
    torch.testing.assert_close(y[:, 0], 1.0 + 0.5 * next_q)
    torch.testing.assert_close(y[:, 1], y_plain[:, 1])    # Γ = γ: the same target
    assert (y[:, 2] == 1.0).all()                         # terminated: no bootstrap
    with pytest.raises(ConfigError, match="discount column"):
        plain.add(obs, np.zeros((S, AD)), np.ones(S), obs, np.zeros(S), np.zeros(S),
                  np.ones(S))
    with pytest.raises(ConfigError, match="discount column"):
        buf.add(obs, np.zeros((S, AD)), np.ones(S), obs, np.zeros(S), np.zeros(S))
