"""Trained policies as small, committable files: the networks a result was computed from.

A training run's ``checkpoint.pt`` holds everything needed to resume (replay buffer, Adam
moments, RNG states): hundreds of megabytes. What a reader needs to re-check an evaluation is
only the final online actor π^θ and critic Q^ω of every member — the critic too, because the
closed loop chooses ε-jumps with it (docs/design.md §8). :func:`export_policy` writes them as

* ``policy.npz`` — ``actor_w{l}``/``actor_b{l}`` and ``critic_w{l}``/``critic_b{l}``: layer l's
  weights (S, in, out) and biases (S, 1, out) of the S members, float32, exactly the values of
  the checkpoint (plain numpy arrays: no pickle, nothing executes when they are loaded);
* ``config.json`` — the run's own ``config.json`` (experiment, DDPG values, method, seeds,
  versions, commit).

:func:`load_policy` rebuilds a :class:`~ltlcert.rl.ddpg.DDPG` whose actor and critic compute
bit for bit what the checkpoint's do (targets = online networks, Adam moments zero: it is for
evaluation, not for resuming). ``ltlcert.rl.train.load_agent`` accepts such a directory
wherever it accepts a run directory.

**What is deployed.** :func:`deployed_policy` is the controller to run on the car: member k's
actor evaluated in **float64** on the float64 observation (x, y, cos θ, sin θ, one-hot q, V
bits), through the same :func:`~ltlcert.rl.networks.dense_forward` as the verifier's
network (``ltlcert.verify.network_bounds.ReluNetwork.forward``). It is the controller that
``ltlcert certify --arithmetic float64`` certifies and ``ltlcert evaluate --arithmetic
float64`` evaluates. The float32 actor (``DDPG.act`` on the env's float32 observation) is what
training and the committed evaluation records ran (``make demo`` re-simulates those); a
certificate's ``arithmetic`` field says which of the two it is about.
"""

from __future__ import annotations

import json
import os
import re
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ltlcert.errors import ConfigError
from ltlcert.outputs import atomic_file, atomic_write_text
from ltlcert.rl.ddpg import DDPG, DDPGConfig

__all__ = ["export_policy", "load_policy", "policy_arrays", "is_exported", "read_policy_arrays",
           "POLICY_FILE", "MAX_POLICY_BYTES", "DeployedPolicy", "deployed_policy"]

POLICY_FILE = "policy.npz"
_NETS = ("actor", "critic")


def policy_arrays(agent: DDPG) -> dict[str, np.ndarray]:
    """The arrays ``policy.npz`` holds for ``agent``: its online actor's and critic's
    weights and biases, float32 copies."""
    arrays = {}
    for name in _NETS:
        net = getattr(agent, name)
        for layer, (w, b) in enumerate(zip(net.weights, net.biases)):
            arrays[f"{name}_w{layer}"] = w.detach().numpy().copy()
            arrays[f"{name}_b{layer}"] = b.detach().numpy().copy()
    return arrays


def is_exported(agent: DDPG, meta: dict[str, Any], out_dir: str | os.PathLike) -> bool:
    """Whether ``out_dir`` already holds ``agent``'s policy under ``meta``: a config.json
    equal to ``meta`` and a policy.npz with bit for bit the same arrays. (The run's config
    alone does not say it: it is the same at every checkpoint of the run.)"""
    out = Path(out_dir)
    try:
        if json.loads((out / "config.json").read_text()) != meta:
            return False
        stored = read_policy_arrays(out / POLICY_FILE)
    except (OSError, ValueError):      # ConfigError is a ValueError
        return False
    arrays = policy_arrays(agent)
    return stored.keys() == arrays.keys() and all(
        stored[k].dtype == v.dtype and np.array_equal(stored[k], v) for k, v in arrays.items())


def export_policy(agent: DDPG, meta: dict[str, Any], out_dir: str | os.PathLike) -> Path:
    """Write ``policy.npz`` and ``config.json`` (``meta``: the run's config.json contents)
    into ``out_dir``; returns the directory."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    arrays = policy_arrays(agent)
    with atomic_file(out / POLICY_FILE) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    atomic_write_text(out / "config.json", json.dumps(meta, indent=2) + "\n")
    return out


#: Most bytes the arrays of one policy.npz may hold once decompressed (the committed ones
#: hold a few hundred kB; the paper's networks of 3 seeds are about 2 MB).
MAX_POLICY_BYTES = 256 << 20
_NAME = re.compile(r"(actor|critic)_[wb][0-9]{1,3}\.npy")


def read_policy_arrays(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The arrays of a policy.npz, each member checked from its header *before* it is
    decompressed: a name ``actor_w0``…, dtype float32 (complex, bool and integer weights
    are refused, not cast), 3 dimensions, and all together at most
    :data:`MAX_POLICY_BYTES`; then finite values. ConfigError naming the file and member
    for anything else (not a zip, a bare .npy, a damaged member, a pickle)."""
    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            infos = zf.infolist()
            total = sum(i.file_size for i in infos)
            if total > MAX_POLICY_BYTES:
                raise ConfigError(f"{path}: its members hold {total} bytes decompressed, more "
                                  f"than the {MAX_POLICY_BYTES >> 20} MiB a policy may")
            return {info.filename[:-4]: _member(zf, info, path) for info in infos}
    except ConfigError:
        raise
    except (OSError, ValueError, EOFError, SyntaxError, tokenize.TokenError,
            NotImplementedError, zipfile.BadZipFile, zlib.error) as e:
        # numpy tokenizes a .npy header; zipfile refuses an unknown compression method
        raise ConfigError(f"{path}: not a readable policy file ({type(e).__name__}: "
                          f"{str(e).splitlines()[0] if str(e) else ''})") from None


def _member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: Path) -> np.ndarray:
    where = f"{path}: member {info.filename!r}"
    if not _NAME.fullmatch(info.filename):
        raise ConfigError(f"{where}: not an array of a policy (actor_w0.npy, critic_b1.npy, …)")
    with zf.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        readers = {(1, 0): np.lib.format.read_array_header_1_0,
                   (2, 0): np.lib.format.read_array_header_2_0}
        if version not in readers:
            raise ConfigError(f"{where}: .npy format version {version} is not read")
        shape, fortran, dtype = readers[version](fh)     # the header only: bounded, no data
        if dtype != np.dtype("<f4") or len(shape) != 3:
            raise ConfigError(f"{where}: {dtype} of shape {shape}; a layer is float32 of "
                              f"shape (members, in, out)")
        if int(np.prod(shape)) * 4 > MAX_POLICY_BYTES:
            raise ConfigError(f"{where}: shape {shape} is too large")
        data = fh.read(int(np.prod(shape)) * 4 + 1)
    if len(data) != int(np.prod(shape)) * 4:
        raise ConfigError(f"{where}: {len(data)} bytes of data for shape {shape}")
    array = np.frombuffer(data, dtype="<f4").reshape(shape, order="F" if fortran else "C")
    if not np.isfinite(array).all():
        raise ConfigError(f"{where}: weights that are not finite")
    return array.astype(np.float32)     # native order, writable


def load_policy(policy_dir: str | os.PathLike, meta: dict[str, Any]) -> DDPG:
    """The agent of ``policy_dir/policy.npz`` under the run's ``meta`` (its config.json).

    Raises ConfigError naming the file when it is unreadable or does not fit the config."""
    path = Path(policy_dir) / POLICY_FILE
    arrays = read_policy_arrays(path)
    try:
        dcfg = DDPGConfig.from_dict(meta["ddpg"])
    except ConfigError as e:
        raise ConfigError(f"{Path(policy_dir)}/config.json: {e}") from e
    _check_fits(path, arrays, dcfg, meta)
    try:
        obs_dim = int(arrays["actor_w0"].shape[1])
        agent = DDPG(obs_dim, int(arrays[f"actor_w{len(dcfg.hidden)}"].shape[2]), dcfg,
                     n_members=int(meta["n_seeds"]), seed=int(meta["seed"]))
        with torch.no_grad():
            for name in _NETS:
                net = getattr(agent, name)
                for layer, (w, b) in enumerate(zip(net.weights, net.biases)):
                    for dst, key in ((w, f"{name}_w{layer}"), (b, f"{name}_b{layer}")):
                        src = torch.from_numpy(arrays[key])
                        if tuple(src.shape) != tuple(dst.shape):
                            raise ValueError(f"{key} has shape {tuple(src.shape)}, the "
                                             f"config needs {tuple(dst.shape)}")
                        dst.copy_(src)
            torch._foreach_copy_(agent._target, agent._online)
    except (KeyError, IndexError, TypeError, ValueError, OverflowError, RuntimeError) as e:
        first = str(e).splitlines()[0] if str(e) else type(e).__name__   # torch adds frames
        raise ConfigError(f"{path} does not fit its config.json ({first[:200]})") from e
    return agent


def _check_fits(path: Path, arrays: dict[str, np.ndarray], dcfg: DDPGConfig,
                meta: dict[str, Any]) -> None:
    """The config's members, seed and hidden sizes are the arrays' own, checked before any
    network is allocated (a config.json saying hidden = [10**9] would allocate it)."""
    where = f"{path} does not fit its config.json"
    n, seed = meta.get("n_seeds"), meta.get("seed")
    for key, value in (("n_seeds", n), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2 ** 63:
            raise ConfigError(f"{where}: {key} must be an integer in [0, 2**63), got "
                              f"{str(value)[:40]}")
    for name in _NETS:
        layers = [arrays.get(f"{name}_w{k}") for k in range(len(dcfg.hidden) + 1)]
        if any(w is None for w in layers):
            raise ConfigError(f"{where}: {name} has not {len(dcfg.hidden) + 1} layers "
                              f"(hidden = {list(dcfg.hidden)})")
        sizes = tuple(int(w.shape[2]) for w in layers[:-1])
        if sizes != tuple(dcfg.hidden) or any(int(w.shape[0]) != n for w in layers):
            raise ConfigError(f"{where}: {name} has hidden sizes {list(sizes)} and "
                              f"{int(layers[0].shape[0])} members; the config says "
                              f"{list(dcfg.hidden)[:8]} and {n}")


class DeployedPolicy:
    """Member ``member`` of a trained actor as the deployed, float64 controller (module
    docstring, "What is deployed"): ``policy(states, q, v)`` → (n, 2) actions (v, φ) in
    [−1, 1] for car states (n, 3), automaton states q (n,) and acceptance bits V (n,)."""

    arithmetic = "float64"

    def __init__(self, actor, n_q: int, m: int, member: int = 0):
        from ltlcert.rl.networks import dense_forward

        if not 0 <= member < actor.n_members:
            raise ConfigError(f"member {member} out of range 0..{actor.n_members - 1}")
        if actor.dims[0] != 4 + n_q + m:
            raise ConfigError(f"the actor's observation has {actor.dims[0]} entries, the "
                              f"task's {4 + n_q + m} (4 + {n_q} automaton states + {m} "
                              "acceptance bits)")
        self.weights, self.biases = actor.member_float64(member)
        self.out_activation, self.n_q, self.m, self.member = (actor.out_activation, n_q, m,
                                                             member)
        self._forward = dense_forward

    def observation(self, states, q, v) -> np.ndarray:
        """(n, 4 + n_q + m) float64 observations, as ``ProductEnv.observe(np.float64)``."""
        s = np.asarray(states, dtype=np.float64).reshape(-1, 3)
        q, v = np.asarray(q, dtype=np.int64).reshape(-1), np.asarray(v, dtype=np.int64)
        bits = (v.reshape(-1)[:, None] >> np.arange(self.m)) & 1
        return np.concatenate([s[:, :2], np.cos(s[:, 2:3]), np.sin(s[:, 2:3]),
                               np.eye(self.n_q)[q], bits], axis=1)

    def __call__(self, states, q, v) -> np.ndarray:
        with torch.no_grad():
            return self._forward(torch.from_numpy(self.observation(states, q, v)),
                                 self.weights, self.biases, self.out_activation).numpy()


def deployed_policy(path: str | os.PathLike, member: int = 0) -> DeployedPolicy:
    """The deployed controller of a run or policy directory (what ``load_agent`` accepts)."""
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.rl.train import load_agent

    agent, meta = load_agent(path)
    task = build_task(config_from_dict(meta["experiment"]))
    return DeployedPolicy(agent.actor, task.ldba.n_states, task.ldba.n_acc, member)
