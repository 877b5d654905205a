"""Stable-Baselines3 on the batched env: :class:`SB3VecEnv` adapts
:class:`~ltlcert.envs.gym.LtlcertCarVectorEnv` (a gymnasium ``VectorEnv``) to SB3's own
``VecEnv`` interface, which SB3's algorithms require (SB3 does not take gymnasium vector
envs). Both reset finished environments in the same step, so nothing is buffered:
``terminal_observation`` and ``TimeLimit.truncated`` come from the vector env's
``final_obs`` and truncation flags.

Example
-------
>>> import gymnasium, ltlcert.envs.gym                                  # doctest: +SKIP
>>> from stable_baselines3 import DDPG                                  # doctest: +SKIP
>>> venv = gymnasium.make_vec("ltlcert/Car-v0", num_envs=8,
...                           vectorization_mode="vector_entry_point")  # doctest: +SKIP
>>> DDPG("MlpPolicy", SB3VecEnv(venv)).learn(10_000)                    # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

__all__ = ["SB3VecEnv"]


class SB3VecEnv(VecEnv):
    """SB3's VecEnv over a gymnasium VectorEnv with SAME_STEP autoreset."""

    def __init__(self, venv):
        self.venv = venv
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space,
                         venv.single_action_space)

    def reset(self) -> np.ndarray:
        seed = self._seeds[0]            # VecEnv.seed(s) sets s, s+1, …: the env takes one
        obs, _ = self.venv.reset(seed=seed)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        done = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(done):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self):
        frames = self.venv.render()
        return list(frames) if frames is not None else [None] * self.num_envs

    # The cars share one env object: attributes and methods are those of the vector env.
    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.venv, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self.venv, method_name)(*args, **kwargs)
                for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
