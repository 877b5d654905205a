"""Gymnasium environments of the car in the product with an annotated LDBA, id
``ltlcert/Car-v0``: :class:`LtlcertCarEnv` (one car) and :class:`LtlcertCarVectorEnv`
(N cars, the batched :class:`~ltlcert.envs.product_env.ProductEnv`).

``gymnasium.make("ltlcert/Car-v0")`` gives example 1 of the paper; ``config=`` (an
:class:`~ltlcert.config.ExperimentConfig` or the path of a TOML/JSON config) any experiment,
with its episode length, ``q_init``, ``end_on_acceptance``, ``on_regress`` and
``distance_from``; ``task=`` a :class:`~ltlcert.envs.task.Task` built by hand. Keyword
arguments override the config's values. ``gymnasium.make_vec("ltlcert/Car-v0",
num_envs=N, vectorization_mode="vector_entry_point")`` gives the vector env (one numpy
step for all N cars: ~40× the env-steps/s of the scalar env at N = 64). An installed wheel registers the id when gymnasium
is imported (:mod:`ltlcert._gym_plugin`); otherwise ``import ltlcert.envs.gym`` does.
"""

from __future__ import annotations

import os
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ltlcert._gym_plugin import ENV_ID, register_envs
from ltlcert.envs.car import DT, as_action_array
from ltlcert.envs.product_env import (Q_INIT_STRATEGIES, ProductEnv, _numbers,
                                      check_episode_rule)
from ltlcert.envs.task import Task, make_task
from ltlcert.envs.workspace import Workspace
from ltlcert.errors import EnvError

__all__ = ["LtlcertCarEnv", "LtlcertCarVectorEnv", "example1_task", "env_settings",
           "ENV_ID", "RENDER_MODES"]

RENDER_MODES = ("rgb_array",)
#: The scalar env's defaults without a config (the paper's example 1 and Algorithm 2).
_DEFAULTS = {"q_init": "uniform", "max_steps": 200, "distance_from": "s",
             "end_on_acceptance": True, "on_regress": "ignore"}
_INFO_KEYS = ("accepting", "q", "v", "label", "marked", "trap", "round", "regress",
              "distance")


def example1_task() -> Task:
    """Example 1 of the paper: F(a & F b), a = [-3.5,-2]², b = [2,3.5]², r_g = 50, r_n = -0.1."""
    ws = Workspace((-5, 5, -5, 5), {"a": (-3.5, -2, -3.5, -2), "b": (2, 3.5, 2, 3.5)})
    return make_task("F(a & F b)", ws, r_g=50.0, r_n=-0.1, r_d=-10.0)


def env_settings(task: Task | None, config: Any, **given: Any) -> tuple[Task, dict[str, Any]]:
    """The task and the ProductEnv settings of an env made with ``task=`` or ``config=``
    (neither: example 1); ``given`` values that are not None override the config's."""
    if task is not None and config is not None:
        raise EnvError("pass task= or config=, not both")
    if task is not None and not isinstance(task, Task):
        raise EnvError(f"task= must be a Task (ltlcert.envs.task.make_task), got "
                       f"{type(task).__name__}")
    flag = given.get("end_on_acceptance")
    if flag is not None and not isinstance(flag, (bool, np.bool_)):
        raise EnvError(f"end_on_acceptance must be True or False, got {flag!r}")
    if config is None:
        base = dict(_DEFAULTS)
        task = example1_task() if task is None else task
    else:
        from ltlcert.config import ExperimentConfig, build_task, load_config

        cfg = load_config(config) if isinstance(config, (str, os.PathLike)) else config
        if not isinstance(cfg, ExperimentConfig):
            raise EnvError(f"config= must be an ExperimentConfig or the path of a config "
                           f"file, got {type(config).__name__}")
        q_init = given.get("q_init") or cfg.episode.q_init
        base = {"q_init": q_init, "max_steps": cfg.episode.steps_for(q_init),
                "distance_from": cfg.reward.distance_from,
                "end_on_acceptance": cfg.episode.end_on_acceptance,
                "on_regress": cfg.episode.on_regress}
        task = build_task(cfg)
    unknown = set(given) - set(base)
    if unknown:
        raise EnvError(f"unknown env argument(s) {sorted(unknown)}")
    settings = {k: base[k] if given.get(k) is None else given[k] for k in base}
    if config is not None and settings["end_on_acceptance"]:
        check_episode_rule(task)     # as ltlcert train: a config's env trains like it
    if config is not None and cfg.guidance.shaping:
        # the training env's guidance shaping ([guidance] shaping: the exact values of the
        # grid abstraction), solved for the config's discount (ltlcert.rl.guidance)
        from ltlcert.rl.ddpg import DDPGConfig
        from ltlcert.rl.guidance import build_guidance, scaled_potential

        table = build_guidance(cfg, DDPGConfig.from_dict(cfg.ddpg).gamma)
        settings["guidance"] = scaled_potential(table, cfg.guidance.shaping)
    return task, settings


def _check_render_mode(render_mode: str | None) -> str | None:
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise EnvError(f"render_mode must be None or one of {RENDER_MODES}, got "
                       f"{render_mode!r}")
    return render_mode


def _observation_space(env: ProductEnv) -> spaces.Box:
    b = env.task.workspace.bounds
    n, m = env.n_q, env.m
    low = np.concatenate([[b.xmin, b.ymin, -1, -1], np.zeros(n + m)]).astype(np.float32)
    high = np.concatenate([[b.xmax, b.ymax, 1, 1], np.ones(n + m)]).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


class LtlcertCarEnv(gymnasium.Env):
    """The car of the paper in the product with an annotated LDBA, one environment.

    ============  =======================================================================
    Observation   ``Box(float32, (4 + n + m,))``: x, y ∈ workspace bounds; cos θ, sin θ;
                  one-hot automaton state q (n states); V bits (m acceptance sets)
    Action        ``Box(-1, 1, (2,), float32)``: speed v and steering angle φ (rad);
                  clipped to the box; NaN/inf, a wrong shape, None, strings or booleans
                  raise ``EnvError``
    Reward        R_p of the paper (docs/design.md §7): r_d on entering a trap, r_g on a
                  marked edge (under V before the update), else r_n · d(s, E); with
                  ``task.reward_kind = "potential"`` the potential reward of
                  ``ltlcert.automata.reward_kinds`` (``info["discount"]`` = Γ; ``gamma``)
    Start         position uniform in the free workspace (outside every region), heading
                  uniform in [-π, π), q from ``q_init`` ("uniform" over non-trap states —
                  the paper's method — or "fixed" = q_0), V all ones;
                  ``options={"state": (3,), "q": int}`` overrides
    End           terminated when q enters a trap, or (``end_on_acceptance``, default
                  True: the paper's Algorithm 2) on the step that completes an
                  acceptance round (every acceptance set visited once), or on a
                  regression edge with ``on_regress="trap"``; truncated after
                  ``max_steps`` steps (default 200)
    Render        ``render_mode="rgb_array"``: (256, 256, 3) uint8, regions and the car
    ============  =======================================================================

    With ``config=``, ``q_init``, ``max_steps`` (``episode.steps_for(q_init)``),
    ``end_on_acceptance``, ``on_regress`` and ``distance_from`` come from the config unless
    given. ``info`` after a step: ``accepting`` (an accepting edge was taken), ``q``, ``v``,
    ``label``, ``marked``, ``trap``, ``round`` (an acceptance round was completed),
    ``regress`` (a regression edge), ``distance``. All randomness comes from
    ``self.np_random`` (seeded by ``reset(seed=...)``). ``step`` before ``reset`` or after
    the episode ended raises ``EnvError`` (call ``reset()``).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": round(1 / DT)}

    def __init__(self, task: Task | None = None, *, config: Any = None,
                 q_init: str | None = None, max_steps: int | None = None,
                 distance_from: str | None = None, end_on_acceptance: bool | None = None,
                 on_regress: str | None = None, render_mode: str | None = None,
                 gamma: float = 0.99):
        self.task, kw = env_settings(task, config, q_init=q_init, max_steps=max_steps,
                                     distance_from=distance_from,
                                     end_on_acceptance=end_on_acceptance,
                                     on_regress=on_regress)
        self.render_mode = _check_render_mode(render_mode)
        self._env = ProductEnv(self.task, 1, auto_reset=False, gamma=gamma, **kw)
        self.q_init = kw["q_init"]
        self.metadata = {**self.metadata, "render_fps": round(1 / self.task.dt)}
        self.observation_space = _observation_space(self._env)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        rng = self.np_random
        if "state" in options:
            state = _numbers(options["state"], "options['state']", "iuf")
            if state.shape not in ((3,), (1, 3)):
                raise EnvError(f"options['state'] must be (x, y, θ), got shape {state.shape}")
            state = state.reshape(1, 3)
        else:
            xy = self.task.workspace.sample_free(rng, 1)
            state = np.concatenate([xy, rng.uniform(-np.pi, np.pi, (1, 1))], axis=1)
        if "q" in options:
            q = _numbers(options["q"], "options['q']", "iu")
            if q.shape != ():
                raise EnvError(f"options['q'] must be one automaton state, got {q.tolist()}")
            q = int(q)
        else:
            q = int(Q_INIT_STRATEGIES[self.q_init](self.task, rng.random(1))[0])
        obs = self._env.reset(states=state, q=q)
        self._ended = False
        return obs[0], {"q": q, "v": int(self._env.v[0])}

    def step(self, action):
        a = as_action_array(action, (2,)).reshape(1, 2)
        if getattr(self, "_ended", True):
            # gymnasium leaves a step after the end undefined; this env had kept paying r_g
            raise EnvError("the episode has ended (terminated or truncated) or was never "
                           "started: call reset() before step()")
        obs, r, term, trunc, info = self._env.step(a)
        self._ended = bool(term[0] or trunc[0])
        out = {k: info[k][0].item() for k in _INFO_KEYS}
        if "discount" in info:   # reward_kind "potential": the transition's discount Γ
            out["discount"] = float(info["discount"][0])
        return obs[0], float(r[0]), bool(term[0]), bool(trunc[0]), out

    def render(self) -> np.ndarray | None:
        """``render_mode="rgb_array"``: (256, 256, 3) uint8, the workspace and the car."""
        if self.render_mode is None:
            return None
        from ltlcert.envs.render import render_frame

        return render_frame(self.task.workspace, self._env.state)

    def epsilon_options(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_target (K,), obs_alt (K, obs_dim)): the available ε-jumps (docs/design.md §8)."""
        _, tgt, alt = self._env.epsilon_options()
        return tgt, alt

    def apply_epsilon(self, q_target: int) -> np.ndarray:
        """Take the ε-edge to ``q_target``; returns the new observation."""
        return self._env.apply_epsilon([0], [q_target])[0]


class LtlcertCarVectorEnv(VectorEnv):
    """N cars in the product with the annotated LDBA, stepped together by one
    :class:`~ltlcert.envs.product_env.ProductEnv` (no Python loop over the cars).

    Spaces, reward and episode ends are those of :class:`LtlcertCarEnv`, batched:
    observations (N, 4 + n + m) float32, actions (N, 2) in [-1, 1]² (anything else:
    ``EnvError``), rewards (N,) float64. Episode starts come from ProductEnv's counter-based
    streams (seed, car, episode): car i sees the same starts whatever N is, so a vector env
    with the seed of ``ltlcert train`` replays its environment streams.

    **Autoreset: SAME_STEP** (``metadata["autoreset_mode"]``, gymnasium's
    ``AutoresetMode.SAME_STEP``): a car whose episode ends (terminated: a trap, an
    acceptance round with ``end_on_acceptance``, a regression with ``on_regress="trap"``;
    truncated: ``max_steps``) is reset within the same ``step``; the returned observation is
    its new start, ``infos["final_obs"][i]`` (with mask ``infos["_final_obs"]``) its last
    observation, ``infos["final_info"]`` that step's info (mask ``"_final_info"``). This is
    ProductEnv's own order, and what SB3's VecEnv expects.

    ``infos`` after a step: ``accepting``, ``q``, ``v``, ``label``, ``marked``, ``trap``,
    ``round``, ``regress``, ``distance`` ((N,) arrays, each with an all-True ``_key`` mask)
    describe the transition just taken; ``q``/``v`` after ``reset`` the starts.
    ``reset(seed=s)`` restarts every stream; ``reset()`` moves every car to its next
    episode (the first reset without a seed draws one from ``self.np_random``). A list of
    per-car seeds (which gymnasium's API allows) is refused with ``EnvError``: the cars'
    streams derive from one seed.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": round(1 / DT),
                "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 1, task: Task | None = None, *, config: Any = None,
                 q_init: str | None = None, max_steps: int | None = None,
                 distance_from: str | None = None, end_on_acceptance: bool | None = None,
                 on_regress: str | None = None, render_mode: str | None = None):
        self.task, kw = env_settings(task, config, q_init=q_init, max_steps=max_steps,
                                     distance_from=distance_from,
                                     end_on_acceptance=end_on_acceptance,
                                     on_regress=on_regress)
        self.render_mode = _check_render_mode(render_mode)
        self._env = ProductEnv(self.task, num_envs, auto_reset=True, **kw)
        self.num_envs = self._env.n_envs
        self.q_init = kw["q_init"]
        self.metadata = {**self.metadata, "render_fps": round(1 / self.task.dt)}
        self.single_observation_space = _observation_space(self._env)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._seeded = False

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        if isinstance(seed, (list, tuple)):
            raise EnvError(f"LtlcertCarVectorEnv.reset(seed=...) takes one int: every car's "
                           f"starts come from streams (seed, car, episode) of one seed, so a "
                           f"list of {len(seed)} per-car seeds cannot be honoured")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
            raise EnvError(f"seed must be an int or None, got {seed!r}")
        super().reset(seed=seed)
        if options:
            raise EnvError(f"LtlcertCarVectorEnv.reset takes no options, got "
                           f"{sorted(options)}; use ProductEnv.reset for given starts")
        if seed is None and not self._seeded:
            seed = int(self.np_random.integers(2 ** 63))
        self._seeded = True
        obs = self._env.reset(seed)
        return obs, {"q": self._env.q.copy(), "v": self._env.v.copy()}

    def step(self, actions):
        a = as_action_array(actions, (self.num_envs, 2))
        obs, reward, terminated, truncated, info = self._env.step(a)
        ones = np.ones(self.num_envs, dtype=bool)
        infos: dict[str, Any] = {}
        for k in _INFO_KEYS:
            infos[k], infos["_" + k] = info[k], ones
        done = terminated | truncated
        if done.any():
            final = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final[i] = info["final_obs"][i]
            infos["final_obs"], infos["_final_obs"] = final, done
            infos["final_info"] = {k: infos[k] for k in _INFO_KEYS}
            infos["_final_info"] = done
        return obs, reward, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """``render_mode="rgb_array"``: one (256, 256, 3) uint8 frame per car."""
        if self.render_mode is None:
            return None
        from ltlcert.envs.render import render_frame

        return tuple(render_frame(self.task.workspace, s[None]) for s in self._env.state)


def _register() -> None:
    register_envs(gymnasium.envs.registration)


_register()
