"""The three levers of ``[guidance]`` inside the training loop (docs/guidance.md).

:class:`Guided` holds the solved table of ``ltlcert.rl.guidance`` and applies

* **shaping** — its ``potential`` is handed to the :class:`ProductEnv` (the reward itself);
* **demonstrations** — :func:`collect_demonstrations` drives the car with the abstraction
  controller in an env of its own (the training env's settings and shaping, a separate
  stream of starts) and keeps the transitions in a replay buffer; :meth:`Guided.sample`
  draws ``demo_share`` of every minibatch from it (DDPGfD, Vecerik et al. 2017, without
  prioritisation); :meth:`Guided.warm_start` clones the controller into the actor and then
  fits the critic to the demonstrations by TD updates before training starts; with
  ``bc_weight`` > 0 the actor keeps cloning the demonstration rows of every minibatch where the
  critic prefers the demonstrated action (the Q-filter of Nair et al. 2018,
  ``DDPG.update(bc_weight=)``);
* **guided exploration** — :meth:`Guided.explore`: with probability p(t) = explore ·
  (1 − t / explore_steps)⁺ per step and seed, the action taken is the controller's.

The demonstrations are rebuilt, not checkpointed: they are a deterministic function of the
table, the config and the seed, so a resumed run sees the same ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from ltlcert.rl.buffer import ReplayBuffer
from ltlcert.rl.ddpg import DDPG, Batch

__all__ = ["Guided", "collect_demonstrations", "DEMO_SEED_OFFSET"]

#: The demonstration env's stream is the training seed plus this: disjoint from the
#: training env's streams (seed) and from the other members' (seed + k, k < 2**20).
DEMO_SEED_OFFSET = 1 << 40


@dataclass(eq=False)
class Guided:
    """The guidance of one training run: the table, the config's levers, the demos."""

    table: object                       # ltlcert.rl.guidance.Guidance
    shaping: float
    explore_p: float
    explore_steps: int
    demo_share: float
    bc_weight: float = 0.0
    demos: ReplayBuffer | None = field(default=None)

    @classmethod
    def of(cls, cfg, gamma: float) -> "Guided":
        from ltlcert.rl.guidance import build_guidance

        g = cfg.guidance
        return cls(build_guidance(cfg, gamma), g.shaping, g.explore, g.explore_steps,
                   g.demo_share, g.bc_weight)

    @property
    def potential(self):
        """The env's shaping potential ``shaping`` · Φ, or None when shaping is off."""
        from ltlcert.rl.guidance import scaled_potential

        return scaled_potential(self.table, self.shaping)

    def explore_probability(self, t: int) -> float:
        if not self.explore_steps:
            return self.explore_p
        return self.explore_p * max(0.0, 1.0 - t / self.explore_steps)

    def explore(self, actions: np.ndarray, env, t: int, rng: np.random.Generator
                ) -> np.ndarray:
        """The behaviour actions: the controller's where a draw falls below p(t). Draws
        from ``rng`` only while p(t) > 0."""
        p = self.explore_probability(t)
        if p <= 0.0:
            return actions
        take = rng.random(len(actions)) < p
        if take.any():
            actions = actions.copy()
            actions[take] = self.table.action(env.state[take], env.q[take], env.v[take])
        return actions

    def sample(self, buffer: ReplayBuffer, batch_size: int, gen: torch.Generator) -> Batch:
        """A minibatch with round(demo_share · batch_size) rows from the demonstrations."""
        k = int(round(self.demo_share * batch_size)) if self.demos is not None else 0
        if k == 0:
            return buffer.sample(batch_size, gen)
        own = buffer.gather(torch.randint(0, len(buffer), (buffer.n_members, batch_size - k),
                                          generator=gen))
        demo = self.demos.gather(torch.randint(0, len(self.demos),
                                               (self.demos.n_members, k), generator=gen))
        mask = torch.zeros(buffer.n_members, batch_size)
        mask[:, batch_size - k:] = 1.0
        return buffer.batch(torch.cat([own, demo], dim=1))._replace(demo=mask)

    def warm_start(self, agent: DDPG, steps: int, batch_size: int, seed: int) -> None:
        """Behaviour cloning of the controller into the actor, then as many TD updates of the
        critic alone, both on the demonstrations (a generator of their own)."""
        gen = torch.Generator().manual_seed(seed + DEMO_SEED_OFFSET)
        demos = self.demos
        with torch.inference_mode():
            for _ in range(steps):
                b = demos.sample(batch_size, gen)
                agent.clone_step(b.obs, b.actions)
            agent.sync_actor_target()
            for _ in range(steps):
                agent.update(demos.sample(batch_size, gen), metrics=False, train_actor=False)


def collect_demonstrations(env, table, steps: int, seed: int) -> ReplayBuffer:
    """``steps`` transitions per member of the abstraction controller on the car, in an env
    with the training env's settings (q_init, episode rules, reward and shaping) on the
    stream ``seed + DEMO_SEED_OFFSET``."""
    from ltlcert.envs.product_env import ProductEnv

    demo_env = ProductEnv(env.task, env.n_envs, q_init=env.q_init, max_steps=env.max_steps,
                          seed=seed + DEMO_SEED_OFFSET, distance_from=env.distance_from,
                          end_on_acceptance=env.end_on_acceptance, on_regress=env.on_regress,
                          gamma=env.gamma, guidance=env.guidance)
    buffer = ReplayBuffer(env.n_envs, steps, env.obs_dim, env.act_dim,
                          discounts=env.potential_kind)
    obs = demo_env.observe()
    for _ in range(steps):
        actions = table.action(demo_env.state, demo_env.q, demo_env.v)
        obs2, reward, terminated, truncated, info = demo_env.step(actions)
        buffer.add(obs, actions, reward, info["final_obs"], terminated, truncated,
                   info.get("discount"))
        obs = obs2
    return buffer
