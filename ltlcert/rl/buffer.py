"""A preallocated ring replay buffer for S members stepping in lockstep (one transition each
per environment step).

All fields live in one float32 tensor of shape (S, capacity, D), row layout
``[obs | action | reward | next_obs | terminated | truncated]``; a minibatch is one gather
and comes back as a typed :class:`~ltlcert.rl.ddpg.Batch` of views. ``terminated`` (a trap: no
bootstrap) and ``truncated`` (the time limit: bootstrap) are stored apart, and ``next_obs``
is the true next observation (the env's ``info["final_obs"]``), not the auto-reset one, so a
time limit bootstraps from where the car really is. With ``discounts=True`` a last column
holds each transition's discount Γ (the potential reward's state-dependent discount); without
it the layout, and so every R_p run and checkpoint, is unchanged.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import torch

from ltlcert.errors import ConfigError
from ltlcert.rl.ddpg import Batch

__all__ = ["ReplayBuffer"]


class ReplayBuffer:
    """Ring buffer of the last ``capacity`` transitions of each of ``n_members`` members.

    Parameters
    ----------
    n_members, capacity, obs_dim, act_dim : int
    discounts : bool — store a per-transition discount (``add(..., discounts=)``).
    """

    def __init__(self, n_members: int, capacity: int, obs_dim: int, act_dim: int,
                 discounts: bool = False):
        if capacity < 1:
            raise ConfigError(f"replay buffer capacity must be ≥ 1, got {capacity}")
        self.n_members, self.capacity = int(n_members), int(capacity)
        self.obs_dim, self.act_dim = int(obs_dim), int(act_dim)
        o, a = self.obs_dim, self.act_dim
        self._slices = {"obs": slice(0, o), "actions": slice(o, o + a),
                        "rewards": o + a, "next_obs": slice(o + a + 1, 2 * o + a + 1),
                        "terminated": 2 * o + a + 1, "truncated": 2 * o + a + 2}
        self.width = 2 * o + a + 3 + int(bool(discounts))
        self.has_discounts = bool(discounts)
        self.data = torch.zeros(self.n_members, self.capacity, self.width)
        self.pos = 0     # next row to write
        self.size = 0    # rows filled
        self._flat = self.data.view(-1, self.width)
        self._offsets = (torch.arange(self.n_members) * self.capacity)[:, None]

    def __len__(self) -> int:
        return self.size

    def add(self, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
            next_obs: np.ndarray, terminated: np.ndarray, truncated: np.ndarray,
            discounts: np.ndarray | None = None) -> int:
        """Store one transition per member (arrays with leading dim S); returns its row."""
        if (discounts is not None) != self.has_discounts:
            raise ConfigError("this replay buffer was built "
                              f"{'with' if self.has_discounts else 'without'} a discount "
                              f"column; add() got discounts={'None' if discounts is None else '…'}")
        cols = [obs, actions, np.asarray(rewards)[:, None], next_obs,
                np.asarray(terminated)[:, None], np.asarray(truncated)[:, None]]
        if discounts is not None:
            cols.append(np.asarray(discounts)[:, None])
        row = np.concatenate(cols, axis=1, dtype=np.float32)
        pos = self.pos
        self.data[:, pos] = torch.from_numpy(row)
        self.pos = (pos + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        return pos

    def set_next_obs(self, row: int, members: np.ndarray, next_obs: np.ndarray) -> None:
        """Overwrite ``next_obs`` of row ``row`` for some members (after an ε-jump)."""
        self.data[torch.from_numpy(members), row, self._slices["next_obs"]] = \
            torch.from_numpy(np.asarray(next_obs, dtype=np.float32))

    def view(self, rows: torch.Tensor) -> Batch:
        """The batch of the given rows (S, B) (each member its own rows)."""
        return self.batch(self.gather(rows))

    def gather(self, rows: torch.Tensor) -> torch.Tensor:
        """The raw rows (S, B, width) of the given row indices (S, B)."""
        return self._flat.index_select(0, (rows + self._offsets).view(-1)).view(
            self.n_members, -1, self.width)

    def batch(self, x: torch.Tensor) -> Batch:
        """A :class:`Batch` of views into raw rows ``x`` (S, B, width) of this layout."""
        s = self._slices
        return Batch(x[..., s["obs"]], x[..., s["actions"]], x[..., s["rewards"]],
                     x[..., s["next_obs"]], x[..., s["terminated"]], x[..., s["truncated"]],
                     x[..., :self.obs_dim + self.act_dim],
                     x[..., -1] if self.has_discounts else None)

    def sample(self, batch_size: int, generator: torch.Generator) -> Batch:
        """Uniform minibatch with replacement, independently per member (Algorithm 2 l. 15)."""
        if self.size == 0:
            raise ConfigError("cannot sample from an empty replay buffer")
        rows = torch.randint(0, self.size, (self.n_members, batch_size), generator=generator)
        return self.view(rows)

    def state_dict(self) -> dict[str, Any]:
        """Only the filled rows are saved (a fresh buffer of 1e6 rows is mostly empty)."""
        return {"data": self.data[:, :self.size].clone(), "pos": self.pos, "size": self.size}

    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        data = d["data"]
        if data.shape[0] != self.n_members or data.shape[2] != self.width \
                or data.shape[1] > self.capacity:
            raise ConfigError(f"checkpointed replay buffer has shape {tuple(data.shape)}, "
                              f"incompatible with ({self.n_members}, {self.capacity}, "
                              f"{self.width})")
        self.data.zero_()
        self.data[:, :data.shape[1]] = data
        self.size = int(d["size"])
        # A buffer that is not full in this capacity never wrapped (it is only smaller when a
        # shorter run was extended: capacity = min(buffer_size, steps)), so its rows are in
        # age order and the next one goes after them, as in an uninterrupted longer run.
        self.pos = int(d["pos"]) if self.size == self.capacity else self.size
