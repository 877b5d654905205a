"""A gymnasium wrapper of one product environment: ``LtlcertCarEnv``, id ``ltlcert/Car-v0``.

``gymnasium.make("ltlcert/Car-v0")`` (after ``import ltlcert.envs.gym``) gives example 1 of the
paper; pass ``task=`` (a :class:`~ltlcert.envs.task.Task`) for any other.
"""

from __future__ import annotations


import gymnasium
import numpy as np
from gymnasium import spaces

from ltlcert.envs.product_env import Q_INIT_STRATEGIES, ProductEnv
from ltlcert.envs.task import Task, make_task
from ltlcert.envs.workspace import Workspace

__all__ = ["LtlcertCarEnv", "example1_task", "ENV_ID"]

ENV_ID = "ltlcert/Car-v0"


def example1_task() -> Task:
    """Example 1 of the paper: F(a & F b), a = [-3.5,-2]², b = [2,3.5]², r_g = 50, r_n = -0.1."""
    ws = Workspace((-5, 5, -5, 5), {"a": (-3.5, -2, -3.5, -2), "b": (2, 3.5, 2, 3.5)})
    return make_task("F(a & F b)", ws, r_g=50.0, r_n=-0.1, r_d=-10.0)


class LtlcertCarEnv(gymnasium.Env):
    """The car of the paper in the product with an annotated LDBA, one environment.

    ============  =======================================================================
    Observation   ``Box(float32, (4 + n + m,))``: x, y ∈ workspace bounds; cos θ, sin θ;
                  one-hot automaton state q (n states); V bits (m acceptance sets)
    Action        ``Box(-1, 1, (2,), float32)``: speed v and steering angle φ (rad);
                  NaN/inf raise ``EnvError``
    Reward        R_p of the paper (DESIGN.md §3): r_d on entering a trap, r_g on a
                  marked edge (under V before the update), else r_n · d(s, E); with
                  ``task.reward_kind = "potential"`` the potential reward of
                  ``ltlcert.automata.reward_kinds`` (``info["discount"]`` = Γ; ``gamma``)
    Start         position uniform in the free workspace (outside every region), heading
                  uniform in [-π, π), q from ``q_init`` ("uniform" over non-trap states —
                  the paper's method — or "fixed" = q_0), V all ones;
                  ``options={"state": (3,), "q": int}`` overrides
    End           terminated when q enters a trap, or (``end_on_acceptance``, default
                  True: the paper's Algorithm 2) on the step that completes an
                  acceptance round (every acceptance set visited once); truncated after
                  ``max_steps`` steps (default 200)
    ============  =======================================================================

    ``info`` after a step: ``accepting`` (an accepting edge was taken), ``q``, ``v``,
    ``label``, ``marked``, ``trap``, ``round`` (an acceptance round was completed),
    ``distance``. All randomness comes from
    ``self.np_random`` (seeded by ``reset(seed=...)``).
    """

    metadata = {"render_modes": []}

    def __init__(self, task: Task | None = None, *, q_init: str = "uniform",
                 max_steps: int = 200, distance_from: str = "s",
                 end_on_acceptance: bool = True, gamma: float = 0.99):
        self.task = example1_task() if task is None else task
        self._env = ProductEnv(self.task, 1, q_init=q_init, max_steps=max_steps,
                               distance_from=distance_from, auto_reset=False,
                               end_on_acceptance=end_on_acceptance, gamma=gamma)
        self.q_init = q_init
        b = self.task.workspace.bounds
        n, m = self._env.n_q, self._env.m
        low = np.concatenate([[b.xmin, b.ymin, -1, -1], np.zeros(n + m)]).astype(np.float32)
        high = np.concatenate([[b.xmax, b.ymax, 1, 1], np.ones(n + m)]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        rng = self.np_random
        if "state" in options:
            state = np.asarray(options["state"], dtype=np.float64).reshape(1, 3)
        else:
            xy = self.task.workspace.sample_free(rng, 1)
            state = np.concatenate([xy, rng.uniform(-np.pi, np.pi, (1, 1))], axis=1)
        if "q" in options:
            q = int(options["q"])
        else:
            q = int(Q_INIT_STRATEGIES[self.q_init](self.task, rng.random(1))[0])
        obs = self._env.reset(states=state, q=q)
        return obs[0], {"q": q, "v": int(self._env.v[0])}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(1, 2)
        obs, r, term, trunc, info = self._env.step(a)
        out = {k: info[k][0].item() for k in
               ("accepting", "q", "v", "label", "marked", "trap", "round", "distance")}
        if "discount" in info:   # reward_kind "potential": the transition's discount Γ
            out["discount"] = float(info["discount"][0])
        return obs[0], float(r[0]), bool(term[0]), bool(trunc[0]), out

    def epsilon_options(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_target (K,), obs_alt (K, obs_dim)): the available ε-jumps (DESIGN.md §3)."""
        _, tgt, alt = self._env.epsilon_options()
        return tgt, alt

    def apply_epsilon(self, q_target: int) -> np.ndarray:
        """Take the ε-edge to ``q_target``; returns the new observation."""
        return self._env.apply_epsilon([0], [q_target])[0]


def _register() -> None:
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="ltlcert.envs.gym:LtlcertCarEnv")


_register()
