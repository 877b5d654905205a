"""Success rate of trained policies from a fixed set of initial states (docs/design.md §11).

Each member (seed) of a trained agent is run closed loop — deterministic actor, ε-jumps chosen
greedily by the critic, no exploration — from the same n initial states
(``ltlcert.envs.initial_states(workspace, n, seed)``; 30 and seed 0 by default, identical for
every method), starting in q_0 with V full, for ``horizon`` steps (600 by default, the paper's
longest episode), without resets.

**Success criterion.** A trace succeeds when it never enters a trap and, for a co-safety
formula (all of the paper's examples: the first accepting edge satisfies it), takes an edge
of every acceptance set F_i at least once in the last half of the horizon (steps ⌊H/2⌋ …
H−1). That is the same as "an accepting transition is reached within the horizon": once the
formula is satisfied, the LDBA sits in its accepting sink whose self-loop is in every F_i,
so the last step is accepting too. For a recurrence formula (e.g. the patrol,
GF(a & F b) & G ¬c) a trace must complete at least :data:`RECURRENCE_ROUNDS` = 3 acceptance
rounds (every F_i visited, V reset) within the horizon: a finite-horizon reading of "every
F_i infinitely often" that a patrol which stops, or never got going, fails. ``reached_accepting`` (any accepting edge within H) is reported
alongside, and the tests check that both agree on co-safety examples.

The rate comes with a 95% Clopper–Pearson interval (exact binomial; Clopper & Pearson 1934).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import torch
from scipy.stats import beta

from ltlcert.errors import ConfigError, TrainingError
from ltlcert.rl.ddpg import DDPG
from ltlcert.rl.epsilon import choose_epsilon_jumps
from ltlcert.rl.networks import dense_forward

__all__ = ["evaluate", "EvalResult", "clopper_pearson", "rollout", "success_criterion",
           "completed_rounds", "rounds_needed", "RECURRENCE_ROUNDS"]


def clopper_pearson(k: int, n: int, alpha: float = 0.05) -> tuple[float, float]:
    """Exact (Clopper–Pearson) 1−alpha confidence interval of a binomial proportion k/n.

    lower = Beta(α/2; k, n−k+1) quantile (0 if k = 0), upper = Beta(1−α/2; k+1, n−k)
    quantile (1 if k = n).
    """
    if not (0 <= k <= n and n >= 1):
        raise ConfigError(f"need 0 ≤ k ≤ n and n ≥ 1, got k={k}, n={n}")
    lo = 0.0 if k == 0 else float(beta.ppf(alpha / 2, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1 - alpha / 2, k + 1, n - k))
    return lo, hi


@dataclass
class EvalResult:
    """Closed-loop evaluation of S members from n initial states.

    Attributes
    ----------
    success : (S, n) bool — the criterion of the module docstring.
    reached_accepting : (S, n) bool — some accepting edge within the horizon.
    first_accept : (S, n) int — step of the first accepting edge, −1 if none.
    trapped : (S, n) bool — entered a trap.
    initial_states : (n, 3)
    states : (S, n, H+1, 3) car states along each trace; q : (S, n, H+1) automaton states.
    horizon : int
    satisfied_at_first_acceptance : whether the automaton's first accepting edge satisfies
        the formula (``LDBA.first_acceptance_satisfies``); :meth:`traces` cuts there if so.
    """

    success: np.ndarray
    reached_accepting: np.ndarray
    first_accept: np.ndarray
    trapped: np.ndarray
    initial_states: np.ndarray
    states: np.ndarray
    q: np.ndarray
    horizon: int
    seeds: list[int] = field(default_factory=list)
    satisfied_at_first_acceptance: bool = True

    def rates(self, alpha: float = 0.05) -> list[dict[str, Any]]:
        """Per member: successes k of n, rate, Clopper–Pearson interval."""
        n = self.success.shape[1]
        out = []
        for k, row in enumerate(self.success):
            lo, hi = clopper_pearson(int(row.sum()), n, alpha)
            out.append({"member": k, "seed": self.seeds[k] if self.seeds else k,
                        "successes": int(row.sum()), "n": n, "rate": float(row.mean()),
                        "ci_low": lo, "ci_high": hi,
                        "reached_accepting": int(self.reached_accepting[k].sum())})
        return out

    def records(self) -> list[dict[str, list[int]]]:
        """Per member, the per-state record: success, step of the first accepting edge (−1:
        none), trapped, and the automaton state at the horizon."""
        return [{"success": self.success[k].astype(int).tolist(),
                 "first_accept": self.first_accept[k].tolist(),
                 "trapped": self.trapped[k].astype(int).tolist(),
                 "final_q": self.q[k, :, -1].tolist()} for k in range(len(self.success))]

    def traces(self) -> list[list[dict[str, Any]]]:
        """Per member, per initial state: start, success, first accepting step and the (x, y)
        path rounded to 1e-4 — what the trajectory figures draw. Where the first accepting
        edge satisfies the formula (``satisfied_at_first_acceptance``) the path ends one step
        after it; otherwise (a recurrence task, which must keep accepting) it is the whole
        horizon."""
        cut = self.satisfied_at_first_acceptance
        return [[{"start": s.tolist(), "success": bool(ok), "first_accept": int(k),
                  "xy": np.round(self.states[m, i, :(k + 2 if cut and k >= 0 else None), :2],
                                 4).tolist()}
                 for i, (s, ok, k) in enumerate(zip(self.initial_states, self.success[m],
                                                    self.first_accept[m]))]
                for m in range(len(self.success))]

    @classmethod
    def stack(cls, parts: list["EvalResult"]) -> "EvalResult":
        """The results of single members (same states and horizon) as one result."""
        cat = lambda name: np.concatenate([getattr(p, name) for p in parts])  # noqa: E731
        return cls(success=cat("success"), reached_accepting=cat("reached_accepting"),
                   first_accept=cat("first_accept"), trapped=cat("trapped"),
                   initial_states=parts[0].initial_states, states=cat("states"), q=cat("q"),
                   horizon=parts[0].horizon, seeds=[s for p in parts for s in p.seeds],
                   satisfied_at_first_acceptance=parts[0].satisfied_at_first_acceptance)

    def summary(self, alpha: float = 0.05) -> dict[str, Any]:
        """Per-member rates plus the pooled rate over all members (S·n traces)."""
        k, n = int(self.success.sum()), int(self.success.size)
        lo, hi = clopper_pearson(k, n, alpha)
        return {"horizon": self.horizon, "n_initial": int(self.success.shape[1]),
                "members": self.rates(alpha),
                "pooled": {"successes": k, "n": n, "rate": k / n, "ci_low": lo,
                           "ci_high": hi}, "confidence": 1 - alpha}


ARITHMETICS = ("float32", "float64")


def _float64_actor(actor) -> Callable[[np.ndarray, int], np.ndarray]:
    """The actor's weights evaluated in float64, member by member: (S·n, obs_dim) float64
    observations → (S·n, act_dim) actions, through the same
    :func:`~ltlcert.rl.networks.dense_forward` as
    ``ltlcert.verify.network_bounds.ReluNetwork.forward``, so these are the actions that
    ``ltlcert certify --arithmetic float64`` certifies and simulates."""
    members = [actor.member_float64(k) for k in range(actor.n_members)]

    def act(obs: np.ndarray, n: int) -> np.ndarray:
        with torch.no_grad():
            return np.concatenate([
                dense_forward(torch.from_numpy(obs[k * n:(k + 1) * n]), w, b,
                              actor.out_activation).numpy()
                for k, (w, b) in enumerate(members)])
    return act


def rollout(agent: DDPG, task, states: np.ndarray, horizon: int, *, q0: int | None = None,
            arithmetic: str = "float32", progress: Callable[[int], Any] | None = None
            ) -> dict[str, np.ndarray]:
    """Run every member from every state of ``states`` (n, 3) for ``horizon`` steps.

    ``arithmetic`` is that of the actor: "float32" as the env and ``DDPG.act`` run it, or
    "float64", the same weights on the float64 observation (the controller that
    ``ltlcert certify --arithmetic float64`` certifies). ε-jumps are ranked by the critic in
    float32 either way. ``progress`` is called with 1 after every step (a bar's ``update``).

    Returns arrays with leading dims (S, n): ``states`` (…, H+1, 3), ``q`` (…, H+1),
    ``hits`` (…, H, m) — edge of F_i taken at step t —, ``trap`` (…, H), ``accepting`` (…, H).
    Raises TrainingError if a policy outputs NaN/inf.
    """
    from ltlcert.envs.product_env import ProductEnv

    if arithmetic not in ARITHMETICS:
        raise ConfigError(f"unknown arithmetic {arithmetic!r}; choose one of {ARITHMETICS}")
    act64 = _float64_actor(agent.actor) if arithmetic == "float64" else None
    S, n = agent.n_members, len(states)
    env = ProductEnv(task, S * n, q_init="fixed", max_steps=horizon, auto_reset=False)
    q0 = task.ldba.initial if q0 is None else q0
    obs = env.reset(states=np.tile(np.asarray(states, float), (S, 1)), q=q0)
    member = np.repeat(np.arange(S), n)
    acc = np.asarray(task.ldba.acc, dtype=bool)        # (m, n_q, 2**k)
    traj = np.empty((S * n, horizon + 1, 3))
    qs = np.empty((S * n, horizon + 1), dtype=np.int64)
    hits = np.zeros((S * n, horizon, acc.shape[0]), dtype=bool)
    trap = np.zeros((S * n, horizon), dtype=bool)
    traj[:, 0], qs[:, 0] = env.state, env.q
    for t in range(horizon):
        options = env.epsilon_options()
        phi = env.epsilon_potentials(*options[:2]) if env.potential_kind else None
        idx, tgt, _ = choose_epsilon_jumps(agent, obs, member, options, potentials=phi)
        if len(idx):
            obs = env.apply_epsilon(idx, tgt)
        q_before = env.q
        if act64 is None:
            a = agent.act(torch.from_numpy(obs).view(S, n, -1)).reshape(S * n, -1).numpy()
        else:
            a = act64(env.observe(np.float64), n)
        if not np.isfinite(a).all():
            raise TrainingError("the policy produced non-finite actions; the checkpoint is "
                                "unusable (training diverged)")
        obs, _, _, _, info = env.step(a.astype(np.float64))
        hits[:, t] = acc[:, q_before, info["label"]].T
        trap[:, t] = info["trap"]
        traj[:, t + 1], qs[:, t + 1] = env.state, env.q
        if progress is not None:
            progress(1)
    shape = (S, n)
    return {"states": traj.reshape(*shape, horizon + 1, 3), "q": qs.reshape(*shape, -1),
            "hits": hits.reshape(*shape, horizon, -1), "trap": trap.reshape(*shape, -1),
            "accepting": hits.any(axis=2).reshape(*shape, -1)}


#: Completed acceptance rounds a recurrence trace needs within the horizon to succeed.
RECURRENCE_ROUNDS = 3


def rounds_needed(task) -> int | None:
    """:data:`RECURRENCE_ROUNDS` for a recurrence task (its first accepting edge does not
    satisfy the formula), None for a co-safety task (the late-hit criterion)."""
    return None if task.ldba.first_acceptance_satisfies else RECURRENCE_ROUNDS


def completed_rounds(hits: np.ndarray) -> np.ndarray:
    """(...) int: acceptance rounds completed along traces hits (..., H, m) — V starts full,
    an edge of F_i clears bit i, and a V cleared to 0 counts a round and resets to full
    (the env's ``info["round"]``)."""
    m = hits.shape[-1]
    full = (1 << m) - 1
    bits = (hits.astype(np.int64) << np.arange(m)).sum(axis=-1)       # (..., H)
    v = np.full(bits.shape[:-1], full, dtype=np.int64)
    rounds = np.zeros(bits.shape[:-1], dtype=np.int64)
    for t in range(bits.shape[-1]):
        v = v & ~bits[..., t]
        done = v == 0
        rounds += done
        v = np.where(done, full, v)
    return rounds


def success_criterion(hits: np.ndarray, trap: np.ndarray, rounds: int | None = None
                      ) -> np.ndarray:
    """The success criterion of the module docstring on traces of horizon H.

    Parameters
    ----------
    hits : (..., H, m) bool — an edge of F_i was taken at step t.
    trap : (..., H) bool — the step entered a trap.
    rounds : None (co-safety: the late-hit criterion), or the completed acceptance rounds a
        recurrence trace needs (:func:`rounds_needed`).

    Returns
    -------
    (...) bool: no trap, and every F_i hit at some step t ≥ ⌊H/2⌋ — or, with ``rounds``, at
    least ``rounds`` completed acceptance rounds (:func:`completed_rounds`).
    """
    if rounds is not None:
        return (completed_rounds(hits) >= rounds) & ~trap.any(axis=-1)
    horizon = hits.shape[-2]
    late = hits[..., horizon // 2:, :].any(axis=-2)
    return late.all(axis=-1) & ~trap.any(axis=-1)


def evaluate(agent: DDPG, task, *, n_initial: int = 30, horizon: int = 600, seed: int = 0,
             states: np.ndarray | None = None, seeds: list[int] | None = None,
             arithmetic: str = "float32", progress: Callable[[int], Any] | None = None
             ) -> EvalResult:
    """Success of every member of ``agent`` from a fixed set of initial states.

    Parameters
    ----------
    agent : DDPG (S members).
    task : Task of the experiment.
    n_initial, seed : the set ``initial_states(task.workspace, n_initial, seed)``, unless
        ``states`` (n, 3) is given.
    horizon : closed-loop steps H (the success criterion is in the module docstring).
    seeds : labels of the members for reports (default 0..S−1).
    arithmetic : of the actor, "float32" (the env's) or "float64" (see :func:`rollout`).
    progress : called with 1 after every closed-loop step (see :func:`rollout`).

    Returns
    -------
    EvalResult (with the traces, for plotting).
    """
    from ltlcert.envs import initial_states

    if horizon < 2:
        raise ConfigError(f"evaluation horizon must be ≥ 2, got {horizon}")
    if states is None:
        states = initial_states(task.workspace, n_initial, seed)
    r = rollout(agent, task, states, horizon, arithmetic=arithmetic, progress=progress)
    trapped = r["trap"].any(axis=2)
    acc = r["accepting"]
    first = np.where(acc.any(axis=2), acc.argmax(axis=2), -1)
    return EvalResult(success=success_criterion(r["hits"], r["trap"], rounds_needed(task)),
                      reached_accepting=acc.any(axis=2),
                      first_accept=first, trapped=trapped, initial_states=np.asarray(states),
                      states=r["states"], q=r["q"], horizon=horizon,
                      seeds=list(seeds) if seeds is not None else list(range(agent.n_members)),
                      satisfied_at_first_acceptance=task.ldba.first_acceptance_satisfies)
