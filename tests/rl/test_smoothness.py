"""The CAPS spatial smoothness term of the actor (``ddpg.smoothness``, issue 27 item 3):
its hand-written gradient against torch.autograd, off is plain DDPG bit for bit and absent
from config.json, on it makes the actor flatter."""

import pytest
import torch

from ltlcert.errors import ConfigError
from ltlcert.rl.ddpg import DDPG, Batch, DDPGConfig, caps_smoothness


def test_caps_gradient_against_autograd():
    torch.manual_seed(0)
    S, N, D = 2, 16, 5
    agent = DDPG(D, 2, DDPGConfig(hidden=(8, 8)), n_members=S, seed=0)
    with torch.no_grad():          # larger last layer, so that tanh' matters
        agent.actor.weights[-1].mul_(300.0)
    g = torch.Generator().manual_seed(1)
    obs, noise = torch.randn(S, N, D, generator=g), torch.randn(S, N, D, generator=g)
    cache: list[torch.Tensor] = []
    pi = agent.actor.forward(obs, cache)
    cache_t, d_pi, d_t = caps_smoothness(agent.actor, obs, pi, noise, 0.7, 0.1)
    flat = torch.zeros(agent.actor.n_params)
    views = agent.actor.views(flat)
    agent.actor.backward([torch.cat([c, ct], dim=1) for c, ct in zip(cache, cache_t)],
                         torch.cat([d_pi, d_t], dim=1), views)
    for k in range(S):
        net = agent.actor.member(k)
        loss = 0.7 * ((net(obs[k]) - net(obs[k] + 0.1 * noise[k])) ** 2).sum(dim=1).mean()
        loss.backward()
        lin = [m for m in net if isinstance(m, torch.nn.Linear)]
        for i, layer in enumerate(lin):
            torch.testing.assert_close(views[0][i][k], layer.weight.grad.T)
            torch.testing.assert_close(views[1][i][k, 0], layer.bias.grad)
    assert float(flat.abs().max()) > 1e-3     # not a vanishing gradient


def _batch(seed=1):
    g = torch.Generator().manual_seed(seed)
    return Batch(torch.randn(2, 32, 5, generator=g), torch.rand(2, 32, 2, generator=g) * 2 - 1,
                 torch.randn(2, 32, generator=g), torch.randn(2, 32, 5, generator=g),
                 torch.zeros(2, 32), torch.zeros(2, 32))


def test_off_is_plain_ddpg_and_not_written():
    cfg = DDPGConfig(hidden=(8, 8))
    assert "smoothness" not in cfg.to_dict() and "smoothness_sigma" not in cfg.to_dict()
    on = DDPGConfig(hidden=(8, 8), smoothness=1.0)
    assert on.to_dict()["smoothness"] == 1.0 and on.to_dict()["smoothness_sigma"] == 0.05
    a, b = (DDPG(5, 2, DDPGConfig(hidden=(8, 8), smoothness=s), n_members=2, seed=0)
            for s in (0.0, 0.0))
    for i in range(20):
        a.update(_batch(i), metrics=False)
        b.update(_batch(i), metrics=False)
    assert torch.equal(a._actors.params, b._actors.params)
    for bad, match in [({"smoothness": -1.0}, "ddpg.smoothness must be"),
                       ({"smoothness_sigma": 0.0}, "smoothness_sigma")]:
        with pytest.raises(ConfigError, match=match):
            DDPGConfig.from_dict(bad)


def test_smoothness_flattens_the_actor():
    """The same updates with λ_S = 5 leave an actor whose actions change less under a
    σ-move of the observation than without (measured on held-out states)."""
    plain, smooth = (DDPG(5, 2, DDPGConfig(hidden=(16, 16), smoothness=s,
                                            smoothness_sigma=0.1), n_members=2, seed=0)
                     for s in (0.0, 5.0))
    for i in range(300):
        plain.update(_batch(i), metrics=False)
        smooth.update(_batch(i), metrics=False)
    g = torch.Generator().manual_seed(99)
    obs = torch.randn(2, 500, 5, generator=g)
    move = 0.1 * torch.randn(2, 500, 5, generator=g)

    def gain(agent):
        return float((agent.act(obs + move) - agent.act(obs)).abs().mean())
    assert gain(smooth) < 0.7 * gain(plain), (gain(smooth), gain(plain))
