"""``ddpg.flush_denormals``: what it changes (denormals become 0 inside updates), what it does
not (acting, evaluation, the default path, old configs), and that a flushed run is still
reproducible bit for bit, also across an interruption."""

import json

import pytest
import torch

from ltlcert.errors import ConfigError
from ltlcert.rl import ddpg as ddpg_mod
from ltlcert.rl.ddpg import DDPG, Batch, DDPGConfig, flushing_denormals
from ltlcert.rl.train import load_agent, train

from tests.rl.test_train import _cfg, _params

TINY = torch.finfo(torch.float32).tiny      # smallest normal float32, 1.18e-38


def _denormals(t: torch.Tensor) -> int:
    return int(((t != 0) & (t.abs() < TINY)).sum())


def _batch(S=2, B=8, obs=5, act=2):
    g = torch.Generator().manual_seed(0)
    return Batch(torch.randn(S, B, obs, generator=g), torch.rand(S, B, act, generator=g) * 2 - 1,
                 torch.randn(S, B, generator=g), torch.randn(S, B, obs, generator=g),
                 torch.zeros(S, B), torch.zeros(S, B))


def _ieee() -> bool:
    """True when the calling thread does IEEE (gradual underflow) arithmetic."""
    return _denormals(torch.tensor([1e-30]) * torch.tensor([1e-10])) == 1


def _agent_with_denormal_critic(flush: bool) -> DDPG:
    agent = DDPG(5, 2, DDPGConfig(hidden=(8, 8), flush_denormals=flush), n_members=2, seed=1)
    w = agent.critic.weights[1]
    w[:, :4] = 3e-39            # what weight decay leaves of a unit that gets no gradient
    return agent


@pytest.fixture
def one_thread():
    """The flush mode is per CPU thread (``ddpg.flush_denormals`` needs ``threads = 1``, which
    the trainer sets): an update that torch splits over a second intra-op thread would leave
    that thread's denormals, as it did on a loaded 2-core machine."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_flushed_update_leaves_no_denormal_and_restores_ieee_arithmetic(one_thread):
    for flush in (False, True):
        agent = _agent_with_denormal_critic(flush)
        assert _denormals(agent._critics.params) > 0
        agent.update(_batch())
        left = sum(_denormals(t) for t in (agent._critics.params, agent.critic_opt.exp_avg,
                                           agent.critic_opt.exp_avg_sq))
        assert (left == 0) == flush
        assert _ieee()                   # the mode never outlives the update


def test_default_path_never_touches_the_cpu_mode(monkeypatch):
    def refuse(on):
        raise AssertionError("set_flush_denormal called with flush_denormals off")

    monkeypatch.setattr(torch, "set_flush_denormal", refuse)
    _agent_with_denormal_critic(False).update(_batch())


def test_mode_is_restored_when_the_update_raises(monkeypatch):
    agent = _agent_with_denormal_critic(True)
    monkeypatch.setattr(agent, "_update", lambda *a: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        agent.update(_batch())
    assert _ieee()


def test_acting_keeps_ieee_arithmetic():
    agent = _agent_with_denormal_critic(True)
    for i, w in enumerate((3e-39, 1.0, 1e30)):
        agent.actor.weights[i][:] = w
        agent.actor.biases[i][:] = 0.0
    obs = torch.ones(2, 1, 5)
    # 8 · (8 · 5 · 3e-39) · 1e30 ≈ 9.6e-7 survives only where the denormal weights count.
    torch.testing.assert_close(agent.act(obs), torch.full((2, 1, 2), 9.6e-7))
    with flushing_denormals():
        assert (agent.act(obs) == 0).all()


def test_cpu_without_the_mode_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(torch, "set_flush_denormal", lambda on: False)
    with pytest.raises(ddpg_mod.TrainingError, match="no flush-to-zero mode"):
        with flushing_denormals():
            pass


def test_config_round_trip_and_validation():
    assert "flush_denormals" not in DDPGConfig().to_dict()     # old run names stay valid
    on = DDPGConfig.from_dict({"flush_denormals": True})
    assert on.to_dict()["flush_denormals"] is True
    assert DDPGConfig.from_dict(on.to_dict()) == on
    with pytest.raises(ConfigError, match="ddpg.flush_denormals must be bool"):
        DDPGConfig.from_dict({"flush_denormals": "yes"})
    with pytest.raises(ConfigError, match="needs ddpg.threads = 1"):
        DDPGConfig.from_dict({"flush_denormals": True, "threads": 2})


def test_flushed_run_is_reproducible_and_resumes_bit_for_bit(tmp_path):
    cfg = _cfg("F G a", False, flush_denormals=True, epsilon_explore=0.2)
    full = train(cfg, "uniform", 330, 0, tmp_path / "full")
    again = train(cfg, "uniform", 330, 0, tmp_path / "again")
    assert torch.equal(_params(full.agent), _params(again.agent))

    def crash(t):
        if t == 250:
            raise RuntimeError("simulated kill")

    with pytest.raises(RuntimeError, match="simulated kill"):
        train(cfg, "uniform", 330, 0, tmp_path / "cut", callback=crash)
    resumed = train(cfg, "uniform", 330, 0, tmp_path / "cut")
    assert torch.equal(_params(full.agent), _params(resumed.agent))
    assert (tmp_path / "full/curves.csv").read_text() == (tmp_path / "cut/curves.csv").read_text()
    meta = json.loads((tmp_path / "full/config.json").read_text())
    assert meta["ddpg"]["flush_denormals"] is True
    assert load_agent(tmp_path / "full")[0].cfg.flush_denormals
    assert _ieee()
    # The flag is part of the run: resuming it without the flag is refused.
    with pytest.raises(Exception, match="flush_denormals"):
        train(_cfg("F G a", False, epsilon_explore=0.2), "uniform", 400, 0, tmp_path / "full")
