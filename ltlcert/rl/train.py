"""The training loop of the paper's Algorithm 2, for S seeds at once.

``train(cfg, method, steps, seed, out_dir)`` runs S = ``n_seeds`` independent DDPG learners,
each with its own environment (env i of one batched :class:`ProductEnv` belongs to member i),
replay buffer slice and networks, in lockstep: each loop iteration is one environment step and
one gradient update per member (``ddpg.updates_per_step``). Member k's networks start from seed
``seed + k``; the environment streams, the exploration noise and the minibatch indices come
from generators seeded with ``seed``, so a run is reproducible from (config, method, seed, S)
— bit for bit, also across an interruption and ``resume``. Two overlaps of these streams are
known and kept, because changing them would change every committed result: the minibatch
generator (``torch.Generator().manual_seed(seed)``) replays the stream member 0's weights were
drawn from (uniform weights there, ``randint`` row indices here: no correlation that matters),
and member k of seed s starts from the same networks as member 0 of seed s + k (its
environment, noise and minibatches differ). So ``--seed 0 --seeds 3`` and ``--seed 1`` share
initial networks; use seeds that are K apart for unrelated batched runs.

The run directory holds

* ``config.json``: the full experiment config, every DDPG value actually used, method, steps,
  seed, S, versions (python, numpy, torch, ltlcert) and the git commit the run started at,
  and ``segments``: each stretch of training (commit, CPU, steps from–to, wall seconds) with
  their ``totals`` — a resumed run keeps its earlier segments;
* ``checkpoint.pt``: networks, Adam moments, replay buffer, every RNG state, the envs' states
  and the loop counters — written atomically every ``ddpg.checkpoint_every`` steps, on
  Ctrl-C (between two steps) and at the end; loaded with ``torch.load(weights_only=True)``;
* ``curves.csv``: one row per finished training episode: ``step`` (env steps of that member
  so far), ``member``, ``seed``, ``episode``, ``return``, ``length``, ``normalized_reward`` and
  ``success``. The paper's "normalized reward" (Figs. 2b–5b) is not defined there; we take
  the return of an episode divided by its length (the mean reward per step), which matches
  the range of its plots (−0.3 … 0.2 with r_g = 50, r_n = −0.1 and 200-step episodes).
  ``success`` is 1 when the episode completed an acceptance round (``info["round"]``: with
  one acceptance set, as in the paper's examples, an accepting transition; with several, an
  edge of every set still pending in V — runs before 2026-12-17 counted any accepting edge,
  which the patrol's G ¬c set takes at every step; the evaluation criterion of
  :mod:`ltlcert.rl.evaluate` is the one to report); ``q_init`` is the
  automaton state the episode was started in (q_0 for every episode of ``fixed``), so that
  the curves of both methods can be compared on the episodes that start in q_0;
* ``diagnostics.csv``: every :data:`DIAGNOSTICS_EVERY` steps, per member, the statistics of
  that step's update (critic loss, actor loss, mean Q, gradient norms) and the RMS of the
  exploration noise added to the action — what a failed seed is diagnosed from;
* ``progress.csv``: every ``progress_every`` steps (25,000 by default; 50,000 before 2026-12-22), per member, the success
  of the current actor on the config's evaluation states from q_0 (``ltlcert.rl.evaluate``:
  the criterion and horizon of the reported success rate) — the learning curve of Figure 2.
  The evaluation draws from no training stream, so it changes nothing in the run.

The CSV files are written before the checkpoint: a run killed between the two resumes from
the older checkpoint and writes them again, so they never fall behind it. Every file is
written atomically (``ltlcert.outputs.atomic_file``), so a kill at any point leaves a
directory that a plain rerun resumes to the uninterrupted run's files, bit for bit
(tests/rl/test_run_dir.py kills it at every write). ``train`` holds the directory's lock
(``ltlcert.outputs.locked_dir``) throughout: a second writer is refused with the holder's
pid, and the temp files of a killed writer are removed. A checkpoint is resumed when the
config agrees on everything but :data:`RESUME_IGNORES` (step budget, checkpoint interval,
threads, name, description).
"""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from ltlcert.config import build_task, check_seed_range
from ltlcert.console import get_logger
from ltlcert.errors import ConfigError, TrainingError
from ltlcert.outputs import (atomic_file, atomic_write_text, locked_dir, run_metadata,
                             with_schema)
from ltlcert.rl.buffer import ReplayBuffer
from ltlcert.rl.ddpg import DDPG, DDPGConfig, ExplorationNoise
from ltlcert.rl.epsilon import choose_epsilon_jumps
from ltlcert.rl.levers import Guided, collect_demonstrations

__all__ = ["train", "TrainResult", "load_agent", "checkpoint_steps", "CURVE_FIELDS", "DIAGNOSTIC_FIELDS",
           "PROGRESS_FIELDS", "DIAGNOSTICS_EVERY", "PROGRESS_EVERY", "RESUME_IGNORES"]

CURVE_FIELDS = ("step", "member", "seed", "episode", "return", "length",
                "normalized_reward", "success", "q_init")
DIAGNOSTIC_FIELDS = ("step", "member", "seed", "critic_loss", "actor_loss", "q",
                     "critic_grad_norm", "actor_grad_norm", "noise_rms")
PROGRESS_FIELDS = ("step", "member", "seed", "successes", "n", "rate", "reached_accepting")
#: Steps between two rows of diagnostics.csv (per member).
DIAGNOSTICS_EVERY = 1000
#: Default steps between two evaluations of progress.csv.
PROGRESS_EVERY = 25_000
METHODS = ("fixed", "uniform")

log = get_logger(__name__)


@dataclass
class TrainResult:
    """What :func:`train` returns: the run directory, the trained agent, the curve rows."""

    run_dir: Path
    agent: DDPG
    curves: list[list[float]]
    steps: int


# -- files --------------------------------------------------------------------------------
def _atomic_torch_save(obj: Any, path: Path) -> None:
    with atomic_file(path) as tmp:
        torch.save(obj, tmp)


def _csv(fields: tuple[str, ...], rows: list[list[float]], floats: tuple[str, ...]) -> str:
    """CSV text of float rows: the ``floats`` columns exactly (repr), the others as ints."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(fields)
    is_float = [f in floats for f in fields]
    for r in rows:
        w.writerow([repr(float(v)) if f else int(v) for v, f in zip(r, is_float)])
    return buf.getvalue()


#: The CSV files of a run: name → (columns, float columns, the _Loop attribute with the rows).
_TABLES = {
    "curves.csv": (CURVE_FIELDS, ("return", "normalized_reward"), "curves"),
    "diagnostics.csv": (DIAGNOSTIC_FIELDS, DIAGNOSTIC_FIELDS[3:], "diagnostics"),
    "progress.csv": (PROGRESS_FIELDS, ("rate",), "progress"),
}


# -- state that a checkpoint must carry -----------------------------------------------------
_ENV_FIELDS = ("state", "q", "v", "t", "_episode")


def _env_state(env) -> dict[str, Any]:
    d = {k: torch.from_numpy(np.array(getattr(env, k))) for k in _ENV_FIELDS}
    d["seed"] = int(env.seed)
    return d


def _set_env_state(env, d: dict[str, Any]) -> None:
    for k in _ENV_FIELDS:
        setattr(env, k, d[k].numpy().copy())
    env.seed = int(d["seed"])


def _rng_state(rng: np.random.Generator) -> dict[str, Any]:
    # PCG64's 128-bit integers survive weights_only pickling as strings.
    s = rng.bit_generator.state
    return {"state": str(s["state"]["state"]), "inc": str(s["state"]["inc"]),
            "has_uint32": int(s["has_uint32"]), "uinteger": int(s["uinteger"])}


def _set_rng_state(rng: np.random.Generator, d: dict[str, Any]) -> None:
    rng.bit_generator.state = {"bit_generator": "PCG64",
                               "state": {"state": int(d["state"]), "inc": int(d["inc"])},
                               "has_uint32": d["has_uint32"], "uinteger": d["uinteger"]}


# -- the loop -------------------------------------------------------------------------------
@dataclass
class _Loop:
    """Everything that changes from step to step, besides agent, buffer and env."""

    t: int
    obs: np.ndarray            # (S, obs_dim) current observations
    ep_return: np.ndarray      # (S,)
    ep_success: np.ndarray     # (S,) bool
    episodes: np.ndarray       # (S,) finished episodes per member
    just_reset: np.ndarray     # (S,) bool: obs is an episode start
    last_row: int              # buffer row of the previous transition (ε patching)
    ep_q0: np.ndarray          # (S,) automaton state each current episode started in
    curves: list[list[float]]
    diagnostics: list[list[float]]
    progress: list[list[float]]
    noise_rms: np.ndarray      # (S,) RMS of the noise added at the last step


def _setup(cfg, method: str, steps: int, seed: int, n_seeds: int):
    from ltlcert.envs.product_env import ProductEnv, check_episode_rule

    if method not in METHODS:
        raise ConfigError(f"method must be one of {METHODS}, got {method!r}")
    if n_seeds < 1 or steps < 1:
        raise ConfigError(f"steps and seeds must be ≥ 1, got steps={steps}, seeds={n_seeds}")
    check_seed_range(seed, n_seeds, "seed")
    dcfg = DDPGConfig.from_dict(cfg.ddpg)
    cpus = os.cpu_count() or 1
    if dcfg.threads > cpus:   # a million threads exhausted the machine's limit: exit 139
        raise ConfigError(f"ddpg.threads = {dcfg.threads} exceeds this machine's {cpus} CPUs; "
                          f"use at most {cpus}")
    task = build_task(cfg)
    if cfg.episode.end_on_acceptance:     # a recurrence task may not end on its first round
        check_episode_rule(task)
    guided = Guided.of(cfg, dcfg.gamma) if cfg.guidance.active else None
    env = ProductEnv(task, n_seeds, q_init=method, max_steps=cfg.episode.steps_for(method),
                     seed=seed, distance_from=cfg.reward.distance_from,
                     end_on_acceptance=cfg.episode.end_on_acceptance,
                     on_regress=cfg.episode.on_regress, gamma=dcfg.gamma,
                     guidance=guided.potential if guided else None)
    agent = DDPG(env.obs_dim, env.act_dim, dcfg, n_members=n_seeds, seed=seed)
    buffer = ReplayBuffer(n_seeds, min(dcfg.buffer_size, steps), env.obs_dim, env.act_dim,
                          discounts=env.potential_kind)
    if guided is not None and cfg.guidance.demo_steps:
        guided.demos = collect_demonstrations(env, guided.table, cfg.guidance.demo_steps, seed)
    return dcfg, task, env, agent, buffer, guided


def train(cfg, method: str | None = None, steps: int | None = None, seed: int | None = None,
          out_dir: str | os.PathLike | None = None, *, resume: bool = True, n_seeds: int = 1,
          progress: bool = False, callback: Callable[[int], None] | None = None,
          progress_every: int = PROGRESS_EVERY) -> TrainResult:
    """Train S = ``n_seeds`` DDPG policies on the product MDP of ``cfg`` (Algorithm 2).

    Parameters
    ----------
    cfg : ExperimentConfig (``ltlcert.config.load_config``); ``cfg.ddpg`` is validated here.
    method : "fixed" (q_init = q_0, the standard method) or "uniform" (the paper's);
        default ``cfg.episode.q_init``. The episode length is ``cfg.episode.steps_for(method)``.
    steps : env steps per member; default ``cfg.training.steps``.
    seed : default ``cfg.training.seed``; member k uses network seed ``seed + k``.
    out_dir : run directory (created); default ``runs/<name>-<method>-s<seed>``.
    resume : continue from ``out_dir/checkpoint.pt`` if present (same config required). A
        larger ``steps`` extends the run exactly as if it had been asked for from the start;
        a run already trained ``steps`` or more is returned as it is, nothing rewritten.
    progress : show a tqdm bar with the recent return and success rate.
    callback : called as ``callback(t)`` after every step t (tests use it to interrupt).
    progress_every : steps between two evaluations written to ``progress.csv`` (0: none).

    Returns
    -------
    TrainResult

    Raises
    ------
    ConfigError for a bad ``[ddpg]`` table or an incompatible checkpoint; TrainingError when
    the actor produces NaN/inf actions (diverged).
    """
    method = method or cfg.episode.q_init
    steps = int(cfg.training.steps if steps is None else steps)
    seed = int(cfg.training.seed if seed is None else seed)
    dcfg, task, env, agent, buffer, guided = _setup(cfg, method, steps, seed, n_seeds)
    # One writer per run directory: a second train (or evaluate) on it is refused, so two
    # runs never mix their config.json and checkpoint; the lock also clears temp files that
    # a killed writer left.
    with locked_dir(out_dir or f"runs/{cfg.name}-{method}-s{seed}", "run directory") as run_dir:
        meta = {"experiment": cfg.to_dict(), "ddpg": dcfg.to_dict(), "method": method,
                "steps": steps, "seed": seed, "n_seeds": n_seeds,
                "episode_steps": cfg.episode.steps_for(method)}
        torch.set_num_threads(dcfg.threads)
        rng = np.random.default_rng(seed)
        gen = torch.Generator().manual_seed(seed)
        noise = ExplorationNoise(dcfg, (n_seeds, env.act_dim), rng)
        loop = _Loop(0, env.reset(seed), np.zeros(n_seeds), np.zeros(n_seeds, bool),
                     np.zeros(n_seeds, np.int64), np.ones(n_seeds, bool), -1, env.q.copy(), [],
                     [], [], np.zeros(n_seeds))
        probe = _ProgressProbe(cfg, task, seed, progress_every)
        ckpt = run_dir / "checkpoint.pt"
        if resume and ckpt.exists():
            _check_same_run(run_dir, meta)
            state = _read_checkpoint(run_dir)
            done = int(state["loop"]["t"])
            if done >= steps:              # already trained as far: touch nothing, not even config
                agent.load_state_dict(state["agent"])
                return TrainResult(run_dir, agent, state["loop"]["curves"].tolist(), done)
            loop = _load(state, agent, buffer, env, rng, gen, noise)
        elif not resume:
            _discard_old_run(run_dir)
        if loop.t == 0 and guided is not None and cfg.guidance.bc_steps:
            guided.warm_start(agent, cfg.guidance.bc_steps, dcfg.batch_size, seed)
        segments = _Segments(run_dir, meta, loop.t)
        segments.write(loop.t)
        log.info("training %s (%s) to %d steps × %d seed(s) in %s%s", cfg.name, method, steps,
                 n_seeds, run_dir, f", resumed at step {loop.t}" if loop.t else "")

        def save() -> None:
            _save(ckpt, run_dir, agent, buffer, env, rng, gen, noise, loop)
            segments.write(loop.t)       # after the checkpoint: it never claims more steps
        bar = _progress(progress, steps, loop.t)
        try:
            with _DeferredInterrupt() as stop:
                while loop.t < steps:
                    with torch.inference_mode():       # no autograd anywhere: cheaper dispatch
                        _step(loop, agent, buffer, env, rng, gen, noise, dcfg, seed, guided)
                    probe(loop, agent)
                    if dcfg.checkpoint_every and loop.t % dcfg.checkpoint_every == 0:
                        save()
                    if bar is not None and (loop.t % 1000 == 0 or loop.t == steps):
                        _show(bar, loop)
                    if callback is not None:
                        callback(loop.t)
                    if stop.requested:
                        save()
                        raise KeyboardInterrupt
        finally:
            if bar is not None:
                bar.close()
        save()
        return TrainResult(run_dir, agent, loop.curves, loop.t)


class _DeferredInterrupt:
    """Ctrl-C (SIGINT) ends the loop between two steps, never inside one, so the checkpoint
    written on the way out is consistent. Outside the main thread (no signal handlers there)
    an interrupt is not caught: the last periodic checkpoint is the resume point."""

    def __enter__(self) -> "_DeferredInterrupt":
        self.requested = False
        try:
            self._old = signal.signal(signal.SIGINT, self._handler)
        except ValueError:
            self._old = None
        return self

    def _handler(self, signum, frame) -> None:
        self.requested = True

    def __exit__(self, *exc) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def _step(loop: _Loop, agent: DDPG, buffer: ReplayBuffer, env, rng: np.random.Generator,
          gen: torch.Generator, noise: ExplorationNoise, dcfg: DDPGConfig, seed: int,
          guided: "Guided | None" = None) -> None:
    """One environment step of every member, then its gradient update(s)."""
    S = agent.n_members
    members = np.arange(S)
    options = env.epsilon_options() if any(env.task.ldba.eps) else None
    if options is not None and len(options[0]):
        phi = env.epsilon_potentials(*options[:2]) if env.has_potential else None
        idx, tgt, greedy = choose_epsilon_jumps(agent, loop.obs, members, options, rng,
                                                dcfg.epsilon_explore, phi)
        if len(idx):
            obs = env.apply_epsilon(idx, tgt)
            # A greedy jump on arrival makes the previous transition's bootstrap value
            # max(Q(s', q'), Q(s', q)): store the post-jump observation as its next_obs.
            patch = idx[greedy & ~loop.just_reset[idx]]
            if len(patch) and loop.last_row >= 0:
                buffer.set_next_obs(loop.last_row, patch, obs[patch])
            loop.obs = obs

    if loop.t < dcfg.learning_starts:
        actions = rng.uniform(-1.0, 1.0, (S, env.act_dim))
    else:
        pi = agent.act(torch.from_numpy(loop.obs)[:, None])[:, 0].numpy()
        if not np.isfinite(pi).all():
            bad = int(np.flatnonzero(~np.isfinite(pi).all(axis=1))[0])
            raise TrainingError(f"step {loop.t}: the actor of member {bad} (seed {seed + bad}) "
                                f"produced non-finite actions {pi[bad].tolist()}; training "
                                f"diverged — lower ddpg.actor_lr / ddpg.critic_lr")
        eps = noise()
        loop.noise_rms = np.sqrt((eps * eps).mean(axis=1))
        actions = np.clip(pi + eps, -1.0, 1.0)
    if guided is not None:
        actions = guided.explore(actions, env, loop.t, rng)
    obs2, reward, terminated, truncated, info = env.step(actions)
    loop.last_row = buffer.add(loop.obs, actions, reward, info["final_obs"], terminated,
                               truncated, info.get("discount"))
    loop.t += 1
    loop.ep_return += reward
    loop.ep_success |= info["round"]
    done = terminated | truncated
    if done.any():
        _finish_episodes(loop, np.flatnonzero(done), info["episode_step"], seed)
        noise.reset(done)
        loop.ep_q0[done] = env.q[done]       # the new episodes' sampled q_init
    loop.just_reset = done
    loop.obs = obs2
    if len(buffer) >= max(dcfg.learning_starts, 1):
        for u in range(dcfg.updates_per_step):
            log = u == 0 and loop.t % DIAGNOSTICS_EVERY == 0
            batch = (buffer.sample(dcfg.batch_size, gen) if guided is None
                     else guided.sample(buffer, dcfg.batch_size, gen))
            m = agent.update(batch, metrics=log,
                             bc_weight=guided.bc_weight if guided is not None else 0.0)
            if log:
                _record_diagnostics(loop, m, seed)


def _record_diagnostics(loop: _Loop, metrics: dict[str, torch.Tensor], seed: int) -> None:
    cols = [metrics[k].numpy() for k in DIAGNOSTIC_FIELDS[3:-1]]
    for k in range(len(loop.noise_rms)):
        loop.diagnostics.append([loop.t, k, seed + k, *(float(c[k]) for c in cols),
                                 float(loop.noise_rms[k])])


class _ProgressProbe:
    """Success of the current actors on the evaluation states from q_0, every ``every``
    steps (progress.csv). Deterministic rollouts on an env of their own: no training stream
    is touched."""

    def __init__(self, cfg, task, seed: int, every: int):
        from ltlcert.envs import initial_states

        if every < 0:
            raise ConfigError(f"progress_every must be ≥ 0, got {every}")
        self.every, self.task, self.seed = every, task, seed
        self.horizon = cfg.evaluation.horizon
        self.states = initial_states(task.workspace, cfg.evaluation.n_initial,
                                     cfg.evaluation.seed) if every else None

    def __call__(self, loop: _Loop, agent: DDPG) -> None:
        if not self.every or loop.t % self.every:
            return
        from ltlcert.rl.evaluate import evaluate

        res = evaluate(agent, self.task, states=self.states, horizon=self.horizon)
        n = res.success.shape[1]
        for k in range(agent.n_members):
            ok = int(res.success[k].sum())
            loop.progress.append([loop.t, k, self.seed + k, ok, n, ok / n,
                                  int(res.reached_accepting[k].sum())])


def _finish_episodes(loop: _Loop, envs: np.ndarray, lengths: np.ndarray, seed: int) -> None:
    for i in envs:
        n = int(lengths[i])
        loop.curves.append([loop.t, int(i), seed + int(i), int(loop.episodes[i]),
                            float(loop.ep_return[i]), n, float(loop.ep_return[i]) / n,
                            int(loop.ep_success[i]), int(loop.ep_q0[i])])
    loop.episodes[envs] += 1
    loop.ep_return[envs] = 0.0
    loop.ep_success[envs] = False


# -- checkpoints ----------------------------------------------------------------------------
def _save(path: Path, run_dir: Path, agent, buffer, env, rng, gen, noise, loop: _Loop) -> None:
    state = {"agent": agent.state_dict(), "buffer": buffer.state_dict(),
             "env": _env_state(env), "rng": _rng_state(rng), "torch_rng": gen.get_state(),
             "noise": torch.from_numpy(noise.x.copy()),
             "loop": {"t": loop.t, "obs": torch.from_numpy(loop.obs.copy()),
                      "ep_return": torch.from_numpy(loop.ep_return.copy()),
                      "ep_success": torch.from_numpy(loop.ep_success.copy()),
                      "episodes": torch.from_numpy(loop.episodes.copy()),
                      "just_reset": torch.from_numpy(loop.just_reset.copy()),
                      "last_row": loop.last_row,
                      "ep_q0": torch.from_numpy(loop.ep_q0.copy()),
                      "noise_rms": torch.from_numpy(loop.noise_rms.copy()),
                      **{attr: torch.tensor(getattr(loop, attr), dtype=torch.float64
                                            ).reshape(-1, len(fields))
                         for fields, _, attr in _TABLES.values()}}}
    _write_tables(run_dir, loop)       # before the checkpoint: see the module docstring
    _atomic_torch_save(state, path)


def _write_tables(run_dir: Path, loop: _Loop) -> None:
    for name, (fields, floats, attr) in _TABLES.items():
        atomic_write_text(run_dir / name, _csv(fields, getattr(loop, attr), floats))


def _load(state: dict[str, Any], agent, buffer, env, rng, gen, noise) -> _Loop:
    agent.load_state_dict(state["agent"])
    buffer.load_state_dict(state["buffer"])
    _set_env_state(env, state["env"])
    _set_rng_state(rng, state["rng"])
    gen.set_state(state["torch_rng"])
    noise.x = state["noise"].numpy().copy()
    lp = state["loop"]
    return _Loop(int(lp["t"]), lp["obs"].numpy().copy(), lp["ep_return"].numpy().copy(),
                 lp["ep_success"].numpy().copy(), lp["episodes"].numpy().copy(),
                 lp["just_reset"].numpy().copy(), int(lp["last_row"]),
                 lp["ep_q0"].numpy().copy(), lp["curves"].tolist(),
                 lp["diagnostics"].tolist(), lp["progress"].tolist(),
                 lp["noise_rms"].numpy().copy())


class _Segments:
    """The provenance of a run made in several segments (a kill and a resume, a larger
    ``--steps``): ``config.json`` keeps the metadata of the segment the run started with at
    its top level (commit, CPU, versions: "the commit it started at"), and lists every
    segment in ``segments`` — commit, dirty flag, CPU, steps from–to, wall seconds, start
    time — with their sums in ``totals``. A resume keeps the older segments; a fresh start
    (``resume=False``, or no checkpoint) begins a new list. Neither key takes part in the
    resume check (:data:`RESUME_IGNORES`)."""

    def __init__(self, run_dir: Path, meta: dict[str, Any], start: int):
        self.path, self.meta = run_dir / "config.json", meta
        here = run_metadata()
        self.top, self.done = here, []
        if start > 0:             # resuming: the run started earlier, keep what it recorded
            self.top, self.done = _earlier_segments(self.path, start, here)
        self.current = {"git_commit": here["git_commit"], "git_dirty": here["git_dirty"],
                        "cpu": here["cpu"], "steps_from": start, "steps_to": start,
                        "wall_s": 0.0, "started": _now()}
        self.t0 = time.perf_counter()

    def write(self, t: int) -> None:
        self.current.update(steps_to=t, wall_s=round(time.perf_counter() - self.t0, 2))
        seg = [*self.done, self.current]
        totals = {"segments": len(seg), "steps": sum(s["steps_to"] - s["steps_from"]
                                                     for s in seg),
                  "wall_s": round(sum(s["wall_s"] or 0.0 for s in seg), 2)}
        data = with_schema("run_config", {**self.meta, **self.top, "segments": seg,
                                          "totals": totals})
        atomic_write_text(self.path, json.dumps(data, indent=2) + "\n")


#: The run_metadata keys kept at the top level of config.json (the run's first segment).
_TOP_KEYS = ("versions", "git_commit", "git_dirty", "platform", "cpu")


def _earlier_segments(path: Path, start: int, here: dict[str, Any]
                      ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """(top-level metadata, segments) of a run being resumed at step ``start``, from its
    config.json. A config.json of an older version (no segments) becomes one segment of
    unknown wall time; a last segment that a kill left short of the checkpoint is extended
    to it (the checkpoint proves those steps)."""
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return here, []
    top = {k: old[k] for k in _TOP_KEYS if k in old} or here
    segs = old.get("segments")
    if not isinstance(segs, list) or not all(isinstance(x, dict) for x in segs):
        segs = [{"git_commit": old.get("git_commit"), "git_dirty": old.get("git_dirty"),
                 "cpu": old.get("cpu"), "steps_from": 0, "steps_to": start, "wall_s": None,
                 "started": None}]
    if segs and isinstance(segs[-1].get("steps_to"), int) and segs[-1]["steps_to"] < start:
        segs[-1] = {**segs[-1], "steps_to": start}
    return top, segs


def _now() -> str:
    from datetime import datetime, timezone

    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _discard_old_run(run_dir: Path) -> None:
    """Starting over: the old checkpoint and curves must go before config.json is rewritten,
    or a later plain (resuming) run would continue the old checkpoint under the new config."""
    for name in ("checkpoint.pt", *_TABLES):
        (run_dir / name).unlink(missing_ok=True)


#: config.json keys that may change between a run and its resumption: they change no
#: number of the run (networks, buffer, curves, diagnostics, progress). A larger step budget
#: extends a run exactly; the others say how often to checkpoint, how many torch threads
#: to use (a speed setting: torch promises no bitwise equality across thread counts, so a
#: run resumed with another count is reproducible from its segments, not from the config
#: alone) and how the config is labelled; ``segments`` and ``totals`` are the provenance of
#: the run's segments (:class:`_Segments`), which a resume extends.
#: Every other key — also the evaluation settings that progress.csv depends on — must agree.
RESUME_IGNORES = (("steps",), ("experiment", "training", "steps"), ("segments",), ("totals",),
                  ("ddpg", "checkpoint_every"), ("ddpg", "threads"),
                  ("experiment", "ddpg", "checkpoint_every"), ("experiment", "ddpg", "threads"),
                  ("experiment", "name"), ("experiment", "description"))


def _check_same_run(run_dir: Path, meta: dict[str, Any]) -> None:
    """Resuming under another configuration would silently mix two experiments; only the
    keys of :data:`RESUME_IGNORES` may differ."""
    try:
        old = json.loads((run_dir / "config.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise TrainingError(f"{run_dir}: has a checkpoint but no readable config.json "
                            f"({e}); delete the checkpoint or choose another --out") from e
    new = json.loads(json.dumps(meta))
    for skip in RESUME_IGNORES:
        for d in (new, old):
            node = d
            for k in skip[:-1]:
                node = node.get(k, {}) if isinstance(node, dict) else {}
            if isinstance(node, dict):
                node.pop(skip[-1], None)
    where = _first_difference({k: old.get(k) for k in new}, new)
    if where is not None:
        key, was, now = where
        raise TrainingError(f"{run_dir}: its checkpoint was made with a different {key} "
                            f"({was!r}, now {now!r}); use another --out, or --no-resume "
                            f"to start over")


def _first_difference(a: Any, b: Any, prefix: str = ""):
    """(dotted key, a's value, b's value) of the first difference of two JSON trees."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            d = _first_difference(a.get(k), b.get(k), f"{prefix}{k}.")
            if d is not None:
                return d
        return None
    return None if a == b else (prefix.rstrip("."), a, b)


#: The config.json keys that load_agent and its callers (evaluate, plot, crossval) read.
_META_KEYS = ("experiment", "ddpg", "method", "steps", "seed", "n_seeds")


def load_agent(run_dir: str | os.PathLike) -> tuple[DDPG, dict[str, Any]]:
    """The trained agent of a run directory and its ``config.json`` contents.

    ``run_dir`` may also be a committed policy (a directory with ``policy.npz`` and
    ``config.json``, or the ``policy.npz`` file itself: :mod:`ltlcert.rl.policy`); a run
    directory's ``checkpoint.pt`` is preferred when both are there.

    Raises ConfigError naming the run directory when config.json or checkpoint.pt is
    missing, unreadable, incomplete or does not fit the other."""
    from ltlcert.rl.policy import POLICY_FILE, load_policy

    run_dir = Path(run_dir)
    if run_dir.name == POLICY_FILE and run_dir.is_file():
        run_dir = run_dir.parent
    meta = _read_meta(run_dir)
    if not (run_dir / "checkpoint.pt").exists() and (run_dir / POLICY_FILE).exists():
        return load_policy(run_dir, meta), meta
    # memory-mapped: only the agent's tensors are read (and copied into the agent), not the
    # replay buffer that makes up most of the file
    state = _read_checkpoint(run_dir, mmap=True)
    try:
        dcfg = DDPGConfig.from_dict(meta["ddpg"])
    except ConfigError as e:
        raise ConfigError(f"{run_dir}/config.json: {e}") from e
    try:
        agent = DDPG(int(state["loop"]["obs"].shape[1]), 2, dcfg,
                     n_members=int(meta["n_seeds"]), seed=int(meta["seed"]))
        agent.load_state_dict(state["agent"])
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, RuntimeError) as e:
        raise ConfigError(f"{run_dir}: checkpoint.pt does not fit its config.json "
                          f"({_one_line(e)})") from e
    return agent, meta


def checkpoint_steps(run_dir: str | os.PathLike) -> int:
    """The steps a run directory's checkpoint.pt has trained (memory-mapped: its replay
    buffer is not read). ConfigError as for :func:`load_agent`."""
    state = _read_checkpoint(Path(run_dir), mmap=True)
    try:
        return int(state["loop"]["t"])
    except (KeyError, TypeError, ValueError) as e:
        raise ConfigError(f"{Path(run_dir) / 'checkpoint.pt'}: not a checkpoint of ltlcert "
                          f"train ({_one_line(e)})") from e


def _read_meta(run_dir: Path) -> dict[str, Any]:
    try:
        meta = json.loads((run_dir / "config.json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ConfigError(f"{run_dir}: not a training run directory "
                          f"(config.json: {_one_line(e)})") from e
    if not isinstance(meta, dict):
        raise ConfigError(f"{run_dir}/config.json: expected a JSON object, got "
                          f"{type(meta).__name__}")
    missing = [k for k in _META_KEYS if k not in meta]
    if missing:
        raise ConfigError(f"{run_dir}/config.json: missing key(s) {', '.join(missing)}; "
                          f"not written by ltlcert train?")
    if not isinstance(meta["experiment"], dict) or not isinstance(meta["ddpg"], dict):
        raise ConfigError(f"{run_dir}/config.json: 'experiment' and 'ddpg' must be objects")
    return meta


def _read_checkpoint(run_dir: Path, mmap: bool = False) -> dict[str, Any]:
    ckpt = run_dir / "checkpoint.pt"
    if not ckpt.exists():
        raise ConfigError(f"{run_dir}: no checkpoint.pt (nor policy.npz); train first "
                          f"(ltlcert train)")
    try:
        state = torch.load(ckpt, weights_only=True, mmap=mmap)
    except Exception as e:   # torch.load raises many types (pickle, zip, OS, Runtime) on junk
        raise ConfigError(f"{ckpt}: not a readable checkpoint ({_one_line(e)}); delete it "
                          f"and train again") from e
    if not isinstance(state, dict):
        raise ConfigError(f"{ckpt}: not a checkpoint of ltlcert train")
    return state


def _one_line(e: BaseException) -> str:
    """The first line of an exception's message (torch's are often several lines)."""
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0] if text else ''}"


# -- progress -------------------------------------------------------------------------------
def _progress(enabled: bool, steps: int, start: int):
    if not enabled:
        return None
    from ltlcert.console import bar

    return bar(steps, desc="train", unit="step", enabled=True, initial=start, smoothing=0.05)


def _show(bar, loop: _Loop) -> None:
    recent = loop.curves[-20:]
    if recent:
        bar.set_postfix(ret=f"{np.mean([r[4] for r in recent]):.1f}",
                        succ=f"{np.mean([r[7] for r in recent]):.2f}", refresh=False)
    bar.update(loop.t - bar.n)
