"""DDPG (Lillicrap et al. 2015) for S seeds at once — the learner of the paper's Algorithm 2.

The actor π^θ and critic Q^ω are :class:`~ltlcert.rl.networks.BatchedMLP` s over the product
observation (x, y, cos θ, sin θ, one-hot q, V bits); the critic reads (obs, action)
concatenated at its input. :meth:`DDPG.update` is one step of Algorithm 2, lines 15–18:

* target  y = R + γ (1 − terminated) Q^ω'(s', π^θ'(s'))   (a time-limit truncation
  bootstraps: only ``terminated`` — a trap — cuts the return); with a per-transition
  discount Γ in the batch (``Batch.discounts``: the potential reward's γ_B on progress edges,
  ``ltlcert.automata.reward_kinds``) y = R + Γ (1 − terminated) Q^ω'(s', π^θ'(s'));
* critic  ω ← Adam(ω, ∇_ω (1/N) Σ (y − Q^ω(s, a))² + λ‖W‖²/2)  (L2 on weights only);
* actor   θ ← Adam(θ, −∇_θ (1/N) Σ Q^ω(s, π^θ(s)))  (Eq. (policy), with the *updated* critic);
* targets θ' ← τθ + (1 − τ)θ',  ω' ← τω + (1 − τ)ω'.

Every member k of the batch is an independent DDPG run: its loss, gradients, Adam moments and
targets involve only its own slice (the loss is a sum over members of per-member means). The
gradients are written out by hand (two small backward passes, no autograd graph, so
everything runs under ``torch.inference_mode``: ~10% less dispatch overhead) and Adam
is one fused kernel call per network; both are checked against ``torch.autograd`` and
``torch.optim.Adam`` on S separate ``nn.Sequential`` networks in ``tests/rl``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import typing
from dataclasses import dataclass, field
from typing import Any, Iterator, Mapping, NamedTuple

import numpy as np
import torch

from ltlcert.config import is_finite_number, short_repr
from ltlcert.errors import ConfigError, TrainingError
from ltlcert.rl.networks import BatchedMLP

__all__ = ["DDPGConfig", "DDPG", "FlatAdam", "ExplorationNoise", "Batch", "MAX_HIDDEN",
           "caps_smoothness"]

#: Cloning targets are clipped to ±CLONE_LIMIT: the abstraction controller's controls are
#: ±1, which a tanh actor reaches only as its pre-activation diverges, and a saturated tanh
#: passes (almost) no gradient from the critic — a cloned actor would stop learning.
CLONE_LIMIT = 0.9
#: Widest hidden layer accepted: far above any useful size here (the DDPG paper's is 400),
#: low enough that a typo like 100000000 is an error, not an out-of-memory crash.
MAX_HIDDEN = 65536


@dataclass(frozen=True)
class DDPGConfig:
    """Every hyperparameter of DDPG. Defaults: Lillicrap et al. (2015), §7, unless noted
    (network size, warm-up, OU time step, ε exploration, threads).

    The paper under reproduction gives none of these; ``config.json`` of every run records
    all of them.
    """

    gamma: float = 0.99
    """Discount factor γ (DDPG paper: 0.99)."""
    tau: float = 1e-3
    """Soft target update rate τ (DDPG paper: 0.001)."""
    actor_lr: float = 1e-4
    """Adam learning rate of the actor (DDPG paper: 1e-4)."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critic (DDPG paper: 1e-3)."""
    critic_weight_decay: float = 1e-2
    """L2 weight decay λ on the critic's weights, not biases (DDPG paper: 1e-2)."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden layer widths of actor and critic. The DDPG paper's (400, 300) costs ~4.5×
    more per step here (matrix products dominate: ~2 h per 1M-step run on one core); (64, 64)
    keeps a 1M-step run of example 1 under 30 minutes on one core (docs/training.md). Set
    ``hidden = [400, 300]`` in ``[ddpg]`` for the paper's size."""
    batch_size: int = 64
    """Minibatch size N (DDPG paper: 64)."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity per seed (DDPG paper: 1e6)."""
    learning_starts: int = 1_000
    """Env steps of uniform random actions before the first update (not in the DDPG paper,
    which starts at once; SB3 uses 100). Updates start when the buffer holds this many."""
    updates_per_step: int = 1
    """Gradient updates per environment step (Algorithm 2: one)."""
    noise: str = "ou"
    """Exploration noise: "ou" (Ornstein–Uhlenbeck, the DDPG paper), "gaussian" or "none"."""
    noise_sigma: float = 0.2
    """σ of the OU process or standard deviation of Gaussian noise (DDPG paper: 0.2)."""
    ou_theta: float = 0.15
    """Mean reversion θ of the OU process (DDPG paper: 0.15)."""
    ou_dt: float = 1.0
    """Time step of the OU discretisation x ← x − θx·dt + σ√dt·ξ (the DDPG paper gives none;
    1 makes θ and σ per env step; SB3's default 0.01 would shrink the noise tenfold)."""
    final_init: float = 3e-3
    """Last layers start U(±final_init) (DDPG paper: 3e-3)."""
    epsilon_explore: float = 0.05
    """Probability per step and env, in training, of a random ε-jump when one is available
    (docs/design.md §8); otherwise the critic decides."""
    checkpoint_every: int = 50_000
    """Env steps between checkpoints (training loop; 0: only at the end)."""
    threads: int = 1
    """torch intra-op threads. 1 by default: on 2 shared cores a second OpenMP thread that
    waits for a busy core costs far more than it gains (measured: up to 30× slower)."""
    flush_denormals: bool = False
    """Run every update with the CPU's flush-to-zero / denormals-are-zero mode
    (``torch.set_flush_denormal``). The critic's L2 weight decay drives the weights of units
    that get no gradient towards 0 through the float32 denormal range (< 1.2·10⁻³⁸), where
    x86 multiplies are ~100× slower: at 1M steps two thirds of the critic's weights are
    denormal, and a training step costs ~3.7× what it costs with them flushed (docs/training.md,
    "DDPG"). Flushing changes numbers only below 1.2·10⁻³⁸, but it changes bits, so the
    default stays off: the committed runs were trained without it and replay bit for bit.
    The mode is per CPU thread and torch's worker threads do not inherit it, so it needs
    ``threads = 1``. Written to ``config.json`` only when on (run names of older runs
    stay valid)."""
    smoothness: float = 0.0
    """λ_S of the CAPS spatial smoothness term (Mysore et al. 2021) added to the actor's
    loss: λ_S · (1/N) Σ ‖π(s) − π(s̃)‖² with s̃ = s + σξ, ξ ~ N(0, I) over the whole
    observation (:func:`caps_smoothness`). It bounds how fast the action changes near the
    states the actor is trained on, so that its set bounds stay narrow (issue 27 item 3).
    0 (default): off, bit for bit plain DDPG; like ``flush_denormals`` it is written to
    ``config.json`` only when on. The noise has its own generator, which checkpoints do not
    keep: a resumed run with it on draws other noise than an uninterrupted one."""
    smoothness_sigma: float = 0.05
    """σ of the CAPS perturbation s̃ = s + σξ, in observation units (x and y in workspace
    units, cos θ and sin θ, the one-hot and V entries alike). Used only when ``smoothness``
    > 0."""

    def __post_init__(self) -> None:
        _check_positive(self, ("tau", "actor_lr", "critic_lr", "noise_sigma", "ou_dt",
                               "final_init", "smoothness_sigma"), allow_zero=("noise_sigma",))
        _check_finite(self)
        for key in ("batch_size", "buffer_size", "updates_per_step", "threads"):
            if getattr(self, key) < 1:
                raise ConfigError(f"ddpg.{key} must be ≥ 1, got {getattr(self, key)}")
        for key in ("learning_starts", "checkpoint_every"):
            if getattr(self, key) < 0:
                raise ConfigError(f"ddpg.{key} must be ≥ 0, got {getattr(self, key)}")
        if not 0.0 <= self.gamma < 1.0:
            raise ConfigError(f"ddpg.gamma must lie in [0, 1), got {self.gamma}")
        if self.tau > 1.0:
            raise ConfigError(f"ddpg.tau must lie in (0, 1], got {self.tau}")
        if self.critic_weight_decay < 0 or self.ou_theta < 0:
            raise ConfigError("ddpg.critic_weight_decay and ddpg.ou_theta must be ≥ 0")
        if self.smoothness < 0:
            raise ConfigError(f"ddpg.smoothness must be ≥ 0, got {self.smoothness}")
        if not 0.0 <= self.epsilon_explore <= 1.0:
            raise ConfigError(f"ddpg.epsilon_explore must lie in [0, 1], "
                              f"got {self.epsilon_explore}")
        if self.noise not in ("ou", "gaussian", "none"):
            raise ConfigError(f"ddpg.noise must be 'ou', 'gaussian' or 'none', "
                              f"got {self.noise!r}")
        if self.flush_denormals and self.threads != 1:
            raise ConfigError(f"ddpg.flush_denormals needs ddpg.threads = 1, got "
                              f"{self.threads}: the flush mode is per CPU thread and torch's "
                              f"worker threads do not inherit it")
        if not self.hidden or any(not 1 <= h <= MAX_HIDDEN for h in self.hidden):
            raise ConfigError(f"ddpg.hidden must be a non-empty list of widths in "
                              f"[1, {MAX_HIDDEN}], got {list(self.hidden)}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> "DDPGConfig":
        """Build from the raw ``[ddpg]`` table of an experiment config.

        Raises ConfigError naming ``ddpg.<key>`` for unknown keys and ill-typed or
        out-of-range values.
        """
        d = dict(d or {})
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - set(fields))
        if unknown:
            raise ConfigError(f"ddpg.{unknown[0]}: unknown key; known keys: "
                              f"{', '.join(fields)}")
        hints = typing.get_type_hints(cls)
        return cls(**{k: _coerce(f"ddpg.{k}", v, hints[k]) for k, v in d.items()})

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (``hidden`` as a list). ``flush_denormals`` and the
        smoothness keys appear only when on: they came later, and the run names of
        ``ltlcert reproduce`` hash this dict."""
        d = dataclasses.asdict(self)
        d["hidden"] = list(self.hidden)
        if not self.flush_denormals:
            del d["flush_denormals"]
        if not self.smoothness:
            del d["smoothness"], d["smoothness_sigma"]
        return d


def caps_smoothness(actor, obs: torch.Tensor, pi: torch.Tensor, noise: torch.Tensor,
                    weight: float, sigma: float
                    ) -> tuple[list[torch.Tensor], torch.Tensor, torch.Tensor]:
    """The CAPS spatial smoothness term (Mysore et al. 2021), L = weight · (1/N) Σ_n
    ‖π(s_n) − π(s̃_n)‖² per member, s̃ = obs + sigma · noise, and its gradients written out
    by hand: the forward cache of the actor at s̃, and ∂L/∂(pre-tanh output) at s and at s̃
    (both (S, N, act_dim)); ``pi`` = π(obs) (S, N, act_dim)."""
    cache_t: list[torch.Tensor] = []
    pi_t = actor.forward(obs + sigma * noise, cache_t)
    diff = (2.0 * weight / obs.shape[1]) * (pi - pi_t)
    return cache_t, diff * (1.0 - pi * pi), -diff * (1.0 - pi_t * pi_t)


def _coerce(key: str, value: Any, hint: Any) -> Any:
    """Check ``value`` against a field's type (ints accepted for floats), naming ``key``."""
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        if isinstance(value, int) and not is_finite_number(value):   # float() overflows
            raise ConfigError(f"{key} must be a finite number, got {short_repr(value)}")
        return float(value)
    if hint is int and isinstance(value, int) and not isinstance(value, bool):
        return value
    if hint is str and isinstance(value, str):
        return value
    if hint is bool and isinstance(value, bool):
        return value
    if typing.get_origin(hint) is tuple and isinstance(value, (list, tuple)) and all(
            isinstance(v, int) and not isinstance(v, bool) for v in value):
        return tuple(value)
    want = getattr(hint, "__name__", None) or "list of int"
    raise ConfigError(f"{key} must be {want}, got {value!r} ({type(value).__name__})")


def _check_finite(cfg: DDPGConfig) -> None:
    # NaN passes every range check (nan < 0 is False) and inf passes the one-sided ones.
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        finite = isinstance(v, (int, float)) and is_finite_number(v)
        if f.type in (float, "float") and not finite:
            raise ConfigError(f"ddpg.{f.name} must be a finite number, got {v!r}")


def _check_positive(cfg: DDPGConfig, keys: tuple[str, ...], allow_zero=()) -> None:
    for key in keys:
        v = getattr(cfg, key)
        if not (is_finite_number(v) and (v > 0 or (v == 0 and key in allow_zero))):
            raise ConfigError(f"ddpg.{key} must be {'≥' if key in allow_zero else '>'} 0 "
                              f"and finite, got {v}")


@contextlib.contextmanager
def flushing_denormals() -> Iterator[None]:
    """Flush-to-zero and denormals-are-zero on for the calling thread, off again on exit
    (torch has no getter for the mode, so "again" means torch's default, off)."""
    if not torch.set_flush_denormal(True):
        raise TrainingError("ddpg.flush_denormals: this CPU has no flush-to-zero mode "
                            "(torch.set_flush_denormal returned False); set it to false")
    try:
        yield
    finally:
        torch.set_flush_denormal(False)


class Batch(NamedTuple):
    """A minibatch for S members: obs (S, B, obs_dim), actions (S, B, act_dim),
    rewards (S, B), next_obs (S, B, obs_dim), terminated (S, B), truncated (S, B)
    (float 0/1). ``next_obs`` is the true next observation, also at a time limit.
    ``obs_actions`` (S, B, obs_dim + act_dim), optional, is [obs | actions] when the
    producer has it without a copy (the replay buffer stores them side by side).
    ``discounts`` (S, B), optional: each transition's discount Γ; None: ``ddpg.gamma``."""

    obs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_obs: torch.Tensor
    terminated: torch.Tensor
    truncated: torch.Tensor
    obs_actions: torch.Tensor | None = None
    discounts: torch.Tensor | None = None
    demo: torch.Tensor | None = None
    """(S, B) 1.0 on rows that are demonstrations (``ltlcert.rl.levers``), else None."""


def _member_norm(views: tuple[list[torch.Tensor], list[torch.Tensor]]) -> torch.Tensor:
    """(S,) Euclidean norm of each member's slice of a gradient given as ``net.views``."""
    return torch.stack([(g * g).flatten(1).sum(1) for g in (*views[0], *views[1])]
                       ).sum(0).sqrt()


class FlatAdam:
    """Adam (Kingma & Ba 2015) on the flat parameters of a :class:`BatchedMLP`, in place.

    One call of PyTorch's fused multi-tensor Adam kernel (``torch._fused_adam_``, what
    ``torch.optim.Adam(fused=True)`` runs) per weight-decay group, without the optimizer's
    Python bookkeeping: 2–3× faster than eight elementwise passes on this CPU, and the same
    numbers as ``torch.optim.Adam(fused=True)`` on each member's own network (tested). L2
    weight decay (added to the gradient, as in the DDPG paper's critic) applies to weights
    only, not biases.
    """

    def __init__(self, net: BatchedMLP, lr: float, betas=(0.9, 0.999), eps: float = 1e-8,
                 weight_decay: float = 0.0):
        self.lr, self.betas, self.eps = lr, betas, eps
        self.exp_avg = torch.zeros(net.n_params)
        self.exp_avg_sq = torch.zeros(net.n_params)
        self._step = torch.zeros(())
        m_w, m_b = net.views(self.exp_avg)
        v_w, v_b = net.views(self.exp_avg_sq)
        # (params, exp_avg, exp_avg_sq, weight decay, which half of the gradient views)
        self._groups = [(net.weights, m_w, v_w, weight_decay, 0),
                        (net.biases, m_b, v_b, 0.0, 1)]

    @property
    def t(self) -> int:
        """Number of steps taken."""
        return int(self._step)

    def step(self, grads: tuple[list[torch.Tensor], list[torch.Tensor]]) -> None:
        """One Adam step; ``grads`` = ``net.views(flat_gradient)`` (weights, biases)."""
        self._step += 1
        beta1, beta2 = self.betas
        for params, m, v, wd, half in self._groups:
            torch._fused_adam_(params, grads[half], m, v, [], [self._step] * len(params),
                               lr=self.lr, beta1=beta1, beta2=beta2, weight_decay=wd,
                               eps=self.eps, amsgrad=False, maximize=False)

    def state_dict(self) -> dict[str, Any]:
        return {"exp_avg": self.exp_avg, "exp_avg_sq": self.exp_avg_sq, "t": self.t}

    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        self.exp_avg.copy_(d["exp_avg"])
        self.exp_avg_sq.copy_(d["exp_avg_sq"])
        self._step.fill_(int(d["t"]))


class ExplorationNoise:
    """Exploration noise for (S, act_dim) actions drawn from a numpy Generator.

    ``"ou"``: x ← x − θ x dt + σ √dt ξ, ξ ~ N(0, I), reset to 0 when an episode ends;
    ``"gaussian"``: σ ξ; ``"none"``: 0.
    """

    def __init__(self, cfg: DDPGConfig, shape: tuple[int, int], rng: np.random.Generator):
        self.kind, self.sigma = cfg.noise, cfg.noise_sigma
        self.theta, self.dt = cfg.ou_theta, cfg.ou_dt
        self.rng = rng
        self.x = np.zeros(shape)

    def __call__(self) -> np.ndarray:
        if self.kind == "none":
            return np.zeros_like(self.x)
        xi = self.rng.standard_normal(self.x.shape)
        if self.kind == "gaussian":
            return self.sigma * xi
        self.x = self.x - self.theta * self.x * self.dt + self.sigma * math.sqrt(self.dt) * xi
        return self.x

    def reset(self, done: np.ndarray) -> None:
        """Restart the process of the members whose episode ended (done: (S,) bool)."""
        self.x[done] = 0.0


@dataclass
class DDPG:
    """S independent DDPG learners sharing one set of batched tensors.

    Member k's networks are initialised from ``torch.Generator().manual_seed(seed + k)``
    (actor first, then critic), so member k of a batch starts where a single run with seed
    ``seed + k`` starts.
    """

    obs_dim: int
    act_dim: int
    cfg: DDPGConfig = field(default_factory=DDPGConfig)
    n_members: int = 1
    seed: int = 0

    def __post_init__(self) -> None:
        S, h = self.n_members, self.cfg.hidden
        # Each network and its target share one 2S-member stack (online 0..S-1, target
        # S..2S-1): the target pass and the online pass of an update are one product each.
        self._actors = BatchedMLP(2 * S, self.obs_dim, self.act_dim, h, "tanh")
        self._critics = BatchedMLP(2 * S, self.obs_dim + self.act_dim, 1, h)
        self.actor, self.actor_target = self._actors.sliced(0, S), self._actors.sliced(S, 2 * S)
        self.critic, self.critic_target = (self._critics.sliced(0, S),
                                           self._critics.sliced(S, 2 * S))
        for k in range(S):
            g = torch.Generator().manual_seed(self.seed + k)
            self.actor.initialize(k, g, self.cfg.final_init)
            self.critic.initialize(k, g, self.cfg.final_init)
        self._online = self.actor.tensors() + self.critic.tensors()
        self._target = self.actor_target.tensors() + self.critic_target.tensors()
        torch._foreach_copy_(self._target, self._online)       # Algorithm 2, line 2
        self.actor_opt = FlatAdam(self.actor, self.cfg.actor_lr)
        self.critic_opt = FlatAdam(self.critic, self.cfg.critic_lr,
                                   weight_decay=self.cfg.critic_weight_decay)
        self._actor_grad_views = self.actor.views(torch.zeros(self.actor.n_params))
        self._critic_grad_views = self.critic.views(torch.zeros(self.critic.n_params))

    # -- acting -----------------------------------------------------------------------------
    @torch.inference_mode()
    def act(self, obs: torch.Tensor) -> torch.Tensor:
        """Deterministic actions π^θ(obs): obs (S, N, obs_dim) → (S, N, act_dim)."""
        return self.actor(obs)

    @torch.inference_mode()
    def value(self, obs: torch.Tensor) -> torch.Tensor:
        """Q^ω(obs, π^θ(obs)): obs (S, N, obs_dim) → (S, N); ranks ε-jumps (docs/design.md §8)."""
        return self.critic(torch.cat([obs, self.actor(obs)], dim=-1))[..., 0]

    # -- learning ---------------------------------------------------------------------------
    @torch.inference_mode()
    def td_target(self, batch: Batch) -> torch.Tensor:
        """y = R + γ (1 − terminated) Q^ω'(s', π^θ'(s')), (S, N) (Algorithm 2, line 15).

        Truncation (the time limit) does not cut the return: the target bootstraps from the
        true next observation. (:meth:`update` computes the same y inside its fused passes.)
        """
        next_q = self.critic_target(torch.cat(
            [batch.next_obs, self.actor_target(batch.next_obs)], dim=-1))[..., 0]
        return self._bootstrap(batch, next_q)

    def _bootstrap(self, batch: Batch, next_q: torch.Tensor) -> torch.Tensor:
        if batch.discounts is None:   # R_p: exactly the original expression (bitwise runs)
            return batch.rewards + self.cfg.gamma * (1.0 - batch.terminated) * next_q
        return batch.rewards + batch.discounts * (1.0 - batch.terminated) * next_q

    @torch.inference_mode()
    def clone_step(self, obs: torch.Tensor, actions: torch.Tensor, lr: float = 1e-3) -> None:
        """One behaviour-cloning step of the actors: Adam (its own moments, learning rate
        ``lr``) on (1/N) Σ ‖π(s) − a‖² over obs (S, N, obs_dim) and actions (S, N, act_dim),
        a clipped to ±:data:`CLONE_LIMIT`."""
        if getattr(self, "_clone_opt", None) is None:
            self._clone_opt = FlatAdam(self.actor, lr)
        cache: list[torch.Tensor] = []
        pi = self.actor.forward(obs, cache)
        target = actions.clamp(-CLONE_LIMIT, CLONE_LIMIT)
        d_pre = (pi - target) * (2.0 / obs.shape[1]) * (1.0 - pi * pi)   # through tanh
        self.actor.backward(cache, d_pre, self._actor_grad_views)
        self._clone_opt.step(self._actor_grad_views)

    @torch.inference_mode()
    def sync_actor_target(self) -> None:
        """Target actors ← online actors (after a warm start)."""
        torch._foreach_copy_(self.actor_target.tensors(), self.actor.tensors())

    @torch.inference_mode()
    def update(self, batch: Batch, metrics: bool = True, train_actor: bool = True,
               bc_weight: float = 0.0) -> dict[str, torch.Tensor]:
        """One DDPG update of every member (Algorithm 2, lines 15–18). With
        ``cfg.flush_denormals`` it runs in flush-to-zero mode, and only it: acting and
        evaluation keep IEEE arithmetic.

        Parameters
        ----------
        batch : Batch with leading dims (S, N)
        metrics : compute the returned statistics (a few tensor ops; the training loop asks
            only when it logs). Without, the dict is empty.

        Returns
        -------
        dict of (S,) tensors: ``critic_loss`` (mean squared TD error), ``actor_loss``
        (−mean Q(s, π(s))), ``q`` (mean Q(s, a)), ``critic_grad_norm`` and
        ``actor_grad_norm`` (Euclidean norm of each member's loss gradient, before Adam; the
        critic's without the L2 term). Not synchronised to Python floats, so the caller
        decides when to pay for ``.item()``.
        """
        if not self.cfg.flush_denormals:
            return self._update(batch, metrics, train_actor, bc_weight)
        with flushing_denormals():
            return self._update(batch, metrics, train_actor, bc_weight)

    def _update(self, batch: Batch, metrics: bool, train_actor: bool = True,
                bc_weight: float = 0.0) -> dict[str, torch.Tensor]:
        """The update itself (the IEEE or flushed arithmetic is the caller's)."""
        S, n = self.n_members, batch.obs.shape[1]
        # One actor pass: online members on s (for the actor loss, before any update),
        # target members on s' (for y).
        a_cache: list[torch.Tensor] = []
        a_out = self._actors.forward(torch.cat([batch.obs, batch.next_obs]), a_cache)
        pi, next_a = a_out[:S], a_out[S:]
        # One critic pass: online members on (s, a), target members on (s', π'(s')).
        sa = batch.obs_actions
        sa = torch.cat([batch.obs, batch.actions], dim=-1) if sa is None else sa
        c_cache: list[torch.Tensor] = []
        c_out = self._critics.forward(
            torch.cat([sa, torch.cat([batch.next_obs, next_a], dim=-1)]), c_cache)[..., 0]
        q = c_out[:S]
        td = q - self._bootstrap(batch, c_out[S:])
        self.critic.backward([c[:S] for c in c_cache], (td * (2.0 / n)).unsqueeze(-1),
                             self._critic_grad_views)
        critic_norm = _member_norm(self._critic_grad_views) if metrics else None
        self.critic_opt.step(self._critic_grad_views)

        # Actor: −(1/N) Σ Q^ω(s, π(s)) with the updated critic; ∂/∂a through the critic only.
        cache: list[torch.Tensor] = []
        q_pi = self.critic.forward(torch.cat([batch.obs, pi], dim=-1), cache)
        d_in = self.critic.backward(cache, torch.full_like(q_pi, -1.0 / n), None,
                                    need_input=True)
        d_a = d_in[..., self.obs_dim:]
        if bc_weight and batch.demo is not None:
            d_a = d_a + self._filtered_cloning(batch, pi, q, q_pi[..., 0], bc_weight)
        d_pre = d_a * (1.0 - pi * pi)  # through tanh
        cache = [c[:S] for c in a_cache]
        if self.cfg.smoothness:
            cache, d_pre = self._with_smoothness(batch.obs, pi, cache, d_pre)
        self.actor.backward(cache, d_pre, self._actor_grad_views)
        if train_actor:    # False: a critic warm start (ltlcert.rl.levers)
            self.actor_opt.step(self._actor_grad_views)

        torch._foreach_lerp_(self._target, self._online, self.cfg.tau)   # line 18
        if not metrics:
            return {}
        return {"critic_loss": (td * td).mean(dim=1), "actor_loss": -q_pi.mean(dim=(1, 2)),
                "q": q.mean(dim=1), "critic_grad_norm": critic_norm,
                "actor_grad_norm": _member_norm(self._actor_grad_views)}

    def _with_smoothness(self, obs: torch.Tensor, pi: torch.Tensor, cache: list[torch.Tensor],
                         d_pre: torch.Tensor) -> tuple[list[torch.Tensor], torch.Tensor]:
        """The actor's backward pass with the CAPS term added (:func:`caps_smoothness`):
        the perturbed batch's cache and gradient are appended along the batch dimension, so
        one backward pass sums both into the parameters' gradient."""
        if getattr(self, "_smooth_gen", None) is None:
            self._smooth_gen = torch.Generator().manual_seed(self.seed + 0x5E00)
        noise = torch.randn(obs.shape, generator=self._smooth_gen, dtype=obs.dtype)
        cache_t, d_pi, d_t = caps_smoothness(self.actor, obs, pi, noise,
                                             self.cfg.smoothness, self.cfg.smoothness_sigma)
        return ([torch.cat([c, ct], dim=1) for c, ct in zip(cache, cache_t)],
                torch.cat([d_pre + d_pi, d_t], dim=1))

    @staticmethod
    def _filtered_cloning(batch: Batch, pi: torch.Tensor, q_demo: torch.Tensor,
                          q_pi: torch.Tensor, weight: float) -> torch.Tensor:
        """∂/∂π of weight · (1/k) Σ ‖π(s) − a‖² over the k demonstration rows of each member
        whose demonstrated action the critic prefers, Q(s, a) > Q(s, π(s)) (the Q-filter of
        Nair et al. 2018): the actor keeps what the demonstrations do better than it; a
        clipped to ±:data:`CLONE_LIMIT`."""
        keep = batch.demo * (q_demo > q_pi).to(pi.dtype)                     # (S, B)
        k = batch.demo.sum(dim=1, keepdim=True).clamp(min=1.0)               # (S, 1)
        target = batch.actions.clamp(-CLONE_LIMIT, CLONE_LIMIT)
        return (2.0 * weight) * (keep / k).unsqueeze(-1) * (pi - target)

    def member(self, k: int) -> "DDPG":
        """Member ``k`` alone, as a one-member DDPG (a copy: networks, targets and Adam
        moments), for evaluating one seed of a batched run without rolling out the others."""
        if not 0 <= k < self.n_members:
            raise ValueError(f"member {k} out of range 0..{self.n_members - 1}")
        one = DDPG(self.obs_dim, self.act_dim, self.cfg, n_members=1, seed=self.seed + k)
        S = self.n_members
        with torch.no_grad():
            for src, dst in ((self._actors, one._actors), (self._critics, one._critics)):
                for a, b in zip(src.tensors(), dst.tensors()):
                    b[0].copy_(a[k])            # online member k
                    b[1].copy_(a[S + k])        # its target
            for net, opt, net1, opt1 in ((self.actor, self.actor_opt, one.actor, one.actor_opt),
                                         (self.critic, self.critic_opt, one.critic,
                                          one.critic_opt)):
                for name in ("exp_avg", "exp_avg_sq"):
                    w, b = net.views(getattr(opt, name))
                    w1, b1 = net1.views(getattr(opt1, name))
                    for a, c in zip(w + b, w1 + b1):
                        c[0].copy_(a[k])
                opt1._step.copy_(opt._step)
        return one

    # -- persistence ------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Tensors and ints only (loadable with ``torch.load(weights_only=True)``).

        ``actors``/``critics`` hold online members 0..S−1 and their targets S..2S−1."""
        return {"actors": self._actors.params, "critics": self._critics.params,
                "actor_opt": self.actor_opt.state_dict(),
                "critic_opt": self.critic_opt.state_dict()}

    def _from_four_flats(self, d: Mapping[str, Any]) -> dict[str, Any]:
        """Checkpoints of the first commits kept actor, critic and targets as four flats."""
        out, S = dict(d), self.n_members
        for name in ("actor", "critic"):
            stack, online = getattr(self, f"_{name}s"), getattr(self, name)
            flat = torch.empty_like(stack.params)
            dst = stack.views(flat)
            for half, key in enumerate((name, f"{name}_target")):
                if d[key].numel() != online.n_params:
                    raise ConfigError(f"checkpoint's {key} has {d[key].numel()} parameters, "
                                      f"this configuration {online.n_params}")
                src = online.views(d[key])
                for a, b in zip(dst[0] + dst[1], src[0] + src[1]):
                    a[half * S:(half + 1) * S].copy_(b)
            out[f"{name}s"] = flat
        return out

    def load_state_dict(self, d: Mapping[str, Any]) -> None:
        if "actor" in d and "actors" not in d:
            d = self._from_four_flats(d)
        missing = {"actors", "critics", "actor_opt", "critic_opt"} - set(d)
        if missing:
            raise ConfigError(f"not a DDPG checkpoint of this version (missing "
                              f"{', '.join(sorted(missing))})")
        for name in ("actors", "critics"):
            net = getattr(self, f"_{name}")
            if tuple(d[name].shape) != tuple(net.params.shape):
                raise ConfigError(f"checkpoint's {name} have {d[name].numel()} parameters, "
                                  f"this configuration {net.params.numel()}: the network "
                                  f"sizes or the number of seeds differ")
            net.params.copy_(d[name])
        self.actor_opt.load_state_dict(d["actor_opt"])
        self.critic_opt.load_state_dict(d["critic_opt"])
