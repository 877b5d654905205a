"""DDPG: the batched, hand-differentiated update against S separate autograd references."""

import copy

import numpy as np
import pytest
import torch

from ltlcert.errors import ConfigError
from ltlcert.rl.ddpg import DDPG, Batch, DDPGConfig, ExplorationNoise, FlatAdam
from ltlcert.rl.networks import BatchedMLP

S, B, OD, AD = 3, 16, 7, 2


def _batch(seed=0, s=S):
    g = torch.Generator().manual_seed(seed)
    return Batch(torch.randn(s, B, OD, generator=g), torch.rand(s, B, AD, generator=g) * 2 - 1,
                 torch.randn(s, B, generator=g),
                 torch.randn(s, B, OD, generator=g),
                 (torch.rand(s, B, generator=g) < 0.3).float(),
                 (torch.rand(s, B, generator=g) < 0.3).float())


def test_member_matches_nn_sequential_forward_and_grads():
    net = BatchedMLP(S, OD, AD, (5, 4), "tanh")
    g = torch.Generator().manual_seed(1)
    for k in range(S):
        net.initialize(k, g, 0.3)
    x = torch.randn(S, B, OD)
    cache = []
    out = net.forward(x, cache)
    grad_out = torch.randn(S, B, AD)
    grads = torch.zeros(net.n_params)
    d_in = net.backward(cache, grad_out * (1 - out * out), net.views(grads), need_input=True)
    gw, gb = net.views(grads)
    for k in range(S):
        ref = net.member(k)
        xk = x[k].clone().requires_grad_(True)
        yk = ref(xk)
        torch.testing.assert_close(yk, out[k], rtol=1e-6, atol=1e-6)
        yk.backward(grad_out[k])
        torch.testing.assert_close(xk.grad, d_in[k], rtol=1e-5, atol=1e-6)
        lins = [m for m in ref if isinstance(m, torch.nn.Linear)]
        for i, lin in enumerate(lins):
            torch.testing.assert_close(lin.weight.grad.T, gw[i][k], rtol=1e-5, atol=1e-6)
            torch.testing.assert_close(lin.bias.grad, gb[i][k, 0], rtol=1e-5, atol=1e-6)


def _reference_update(actor, critic, actor_t, critic_t, aopt, copt, b, k, cfg):
    """Textbook DDPG update of one member with autograd and torch.optim.Adam."""
    with torch.no_grad():
        y = b.rewards[k] + cfg.gamma * (1 - b.terminated[k]) * critic_t(
            torch.cat([b.next_obs[k], actor_t(b.next_obs[k])], -1))[:, 0]
    q = critic(torch.cat([b.obs[k], b.actions[k]], -1))[:, 0]
    copt.zero_grad()
    ((q - y) ** 2).mean().backward()
    copt.step()
    aopt.zero_grad()
    (-critic(torch.cat([b.obs[k], actor(b.obs[k])], -1)).mean()).backward()
    aopt.step()
    with torch.no_grad():
        for tgt, src in ((actor_t, actor), (critic_t, critic)):
            for pt, p in zip(tgt.parameters(), src.parameters()):
                pt.lerp_(p, cfg.tau)


def test_batched_update_equals_separate_reference_networks():
    cfg = DDPGConfig(hidden=(8, 6), tau=0.05, actor_lr=1e-2, critic_lr=1e-2,
                     critic_weight_decay=1e-2)
    agent = DDPG(OD, AD, cfg, n_members=S, seed=3)
    refs = []
    for k in range(S):
        actor, critic = agent.actor.member(k), agent.critic.member(k)
        wd = [p for n, p in critic.named_parameters() if n.endswith("weight")]
        nb = [p for n, p in critic.named_parameters() if n.endswith("bias")]
        refs.append((actor, critic, copy.deepcopy(actor), copy.deepcopy(critic),
                     torch.optim.Adam(actor.parameters(), cfg.actor_lr, fused=True),
                     torch.optim.Adam([{"params": wd, "weight_decay": cfg.critic_weight_decay},
                                       {"params": nb, "weight_decay": 0.0}], cfg.critic_lr,
                                      fused=True)))
    for step in range(5):
        b = _batch(step)
        metrics = agent.update(b)
        for k, ref in enumerate(refs):
            _reference_update(*ref, b, k, cfg)
    assert metrics["critic_loss"].shape == (S,)
    for k, (actor, critic, actor_t, critic_t, _, _) in enumerate(refs):
        for mine, ref in ((agent.actor, actor), (agent.critic, critic),
                          (agent.actor_target, actor_t), (agent.critic_target, critic_t)):
            got = mine.member(k)
            for p, q in zip(got.parameters(), ref.parameters()):
                torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)


def test_members_are_independent_of_batch_size():
    """Member k of a batch starts like a single run with seed + k and learns alike."""
    cfg = DDPGConfig(hidden=(8, 6))
    batched = DDPG(OD, AD, cfg, n_members=S, seed=10)
    single = DDPG(OD, AD, cfg, n_members=1, seed=12)
    torch.testing.assert_close(batched.actor.member(2)[0].weight, single.actor.member(0)[0].weight)
    b = _batch(0)
    batched.update(b)
    single.update(Batch(*(t[2:3] for t in b[:6])))
    for p, q in zip(batched.critic.member(2).parameters(), single.critic.member(0).parameters()):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)


def test_member_copy_acts_and_learns_like_its_batched_member():
    """DDPG.member(k) carries networks, targets and Adam moments: after two updates of the
    batch, one more update of the copy equals one more update of member k in the batch."""
    cfg = DDPGConfig(hidden=(8, 6))
    batched = DDPG(OD, AD, cfg, n_members=S, seed=3)
    batched.update(_batch(0))
    batched.update(_batch(1))
    one = batched.member(1)
    assert one.n_members == 1 and one.actor_opt.t == 2
    obs = _batch(2).obs
    torch.testing.assert_close(one.act(obs[1:2]), batched.act(obs)[1:2], rtol=0, atol=0)
    b = _batch(2)
    batched.update(b)
    one.update(Batch(*(t[1:2] for t in b[:6])))
    for net, net1 in ((batched.critic, one.critic), (batched.actor_target, one.actor_target)):
        for p, q in zip(net.member(1).parameters(), net1.member(0).parameters()):
            torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="out of range"):
        batched.member(S)


def test_flat_adam_matches_torch_adam():
    net = BatchedMLP(2, 3, 2, (4,))
    g = torch.Generator().manual_seed(0)
    for k in range(2):
        net.initialize(k, g, 0.5)
    refs = [net.member(k) for k in range(2)]
    opts = [torch.optim.Adam([{"params": [r[0].weight, r[2].weight], "weight_decay": 0.1},
                              {"params": [r[0].bias, r[2].bias], "weight_decay": 0.0}],
                             1e-2, fused=True) for r in refs]
    opt = FlatAdam(net, 1e-2, weight_decay=0.1)
    grad = torch.zeros(net.n_params)
    for i in range(4):
        grad.copy_(torch.randn(net.n_params, generator=g))
        gw, gb = net.views(grad)
        for k, (r, o) in enumerate(zip(refs, opts)):
            r[0].weight.grad = gw[0][k].T.contiguous()   # (clone() would keep the
            r[2].weight.grad = gw[1][k].T.contiguous()   # transposed strides)
            r[0].bias.grad, r[2].bias.grad = gb[0][k, 0].clone(), gb[1][k, 0].clone()
            o.step()
        opt.step(net.views(grad))
    assert opt.t == 4
    for k, r in enumerate(refs):
        for p, q in zip(net.member(k).parameters(), r.parameters()):
            # Last-bit differences only: the kernel's vector body and scalar tail round
            # apart, and the transposed layout moves elements between them.
            torch.testing.assert_close(p, q, rtol=1e-6, atol=1e-8)


def test_config_rejects_unknown_and_bad_values():
    assert DDPGConfig.from_dict({}) == DDPGConfig()
    assert DDPGConfig.from_dict({"hidden": [64, 64], "gamma": 0.9}).hidden == (64, 64)
    with pytest.raises(ConfigError, match=r"ddpg\.learning_rate: unknown key"):
        DDPGConfig.from_dict({"learning_rate": 1e-3})
    with pytest.raises(ConfigError, match=r"ddpg\.gamma must lie in \[0, 1\)"):
        DDPGConfig.from_dict({"gamma": 1.5})
    with pytest.raises(ConfigError, match=r"ddpg\.batch_size must be int"):
        DDPGConfig.from_dict({"batch_size": 64.5})
    with pytest.raises(ConfigError, match=r"ddpg\.hidden"):
        DDPGConfig.from_dict({"hidden": []})
    with pytest.raises(ConfigError, match=r"ddpg\.noise must be"):
        DDPGConfig.from_dict({"noise": "pink"})
    with pytest.raises(ConfigError, match=r"ddpg\.tau must be > 0"):
        DDPGConfig.from_dict({"tau": float("nan")})


def test_ou_noise_statistics():
    """The discretised OU process has stationary variance σ²dt / (1 − (1 − θdt)²)."""
    cfg = DDPGConfig(noise_sigma=0.2, ou_theta=0.15, ou_dt=1.0)
    noise = ExplorationNoise(cfg, (4000, 2), np.random.default_rng(0))
    for _ in range(200):
        x = noise()
    expect = 0.2 ** 2 / (1 - 0.85 ** 2)
    assert abs(x.var() - expect) < 0.05 * expect
    noise.reset(np.arange(4000) < 2000)
    assert (noise.x[:2000] == 0).all() and (noise.x[2000:] != 0).all()


def test_state_dict_round_trip_and_old_four_flat_format():
    cfg = DDPGConfig(hidden=(8, 6))
    a = DDPG(OD, AD, cfg, n_members=S, seed=0)
    a.update(_batch(0))
    b = DDPG(OD, AD, cfg, n_members=S, seed=99)
    b.load_state_dict(a.state_dict())
    assert torch.equal(b.state_dict()["actors"], a.state_dict()["actors"])
    assert b.critic_opt.t == 1
    old = {"actor_opt": a.actor_opt.state_dict(), "critic_opt": a.critic_opt.state_dict()}
    for name in ("actor", "critic", "actor_target", "critic_target"):
        net = getattr(a, name)
        old[name] = torch.cat([t.reshape(-1) for pair in zip(net.weights, net.biases)
                               for t in pair])
    c = DDPG(OD, AD, cfg, n_members=S, seed=99)
    c.load_state_dict(old)
    assert torch.equal(c.state_dict()["critics"], a.state_dict()["critics"])
    with pytest.raises(ConfigError, match="network sizes or the number of seeds differ"):
        DDPG(OD, AD, cfg, n_members=1).load_state_dict(a.state_dict())
    with pytest.raises(ConfigError, match="missing actor_opt"):
        c.load_state_dict({"actors": 0, "critics": 0})


@pytest.mark.parametrize("key", ["critic_weight_decay", "ou_theta", "gamma",
                                 "epsilon_explore"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_config_rejects_non_finite_floats(key, value):
    # nan passes `nan < 0`-style range checks; inf passes the one-sided ones.
    with pytest.raises(ConfigError, match=rf"ddpg\.{key} must"):
        DDPGConfig.from_dict({key: value})


def test_config_caps_hidden_widths():
    assert DDPGConfig(hidden=(65536,)).hidden == (65536,)
    with pytest.raises(ConfigError,
                       match=r"ddpg\.hidden must be .* \[1, 65536\], got \[100000000\]"):
        DDPGConfig.from_dict({"hidden": [100000000]})


def test_an_integer_beyond_float_range_is_a_config_error():
    # TOML reads integers of any length (found by the 10-minute fuzz run: OverflowError).
    from ltlcert.errors import ConfigError
    from ltlcert.rl.ddpg import DDPGConfig

    with pytest.raises(ConfigError, match="ddpg.tau must be"):
        DDPGConfig(tau=10 ** 400)
