"""How steep a controller is where it is used: a lower bound on its local gain.

Interval and linear-relaxation bounds of a controller over a box are at least as wide as the
actions it really takes there. If nearby states a distance δ apart get actions that differ
by Δ, no box of width δ around them can be certified with an action bound narrower than Δ,
whatever the bound method. :func:`local_gain` measures |π(s + δu) − π(s)|_∞ / δ at every
state of simulated closed-loop trajectories (u a random unit direction in (x, y, θ)): an
*empirical lower bound* of the local Lipschitz constant along the trajectories, which tells
why a trained policy's certificate stays empty where a smooth law's does not.
"""

from __future__ import annotations

import numpy as np

__all__ = ["local_gain"]


def local_gain(controller, task, states: np.ndarray, horizon: int, delta: float = 1e-3,
               seed: int = 0, deadline: float = np.inf) -> dict:
    """Percentiles of the gain lower bound along the trajectories from ``states`` (q₀, V
    full), over every step of the horizon (the simulation's, as ``simulate``'s), or over
    the steps simulated before ``time.perf_counter()`` passes ``deadline``.

    Returns ``{"delta", "steps", "median", "p90", "p99", "max", "share_above_10",
    "cut_by_budget"}`` — ``share_above_10`` is the share of steps where a δ-move changes an
    action by more than 10·δ; ``cut_by_budget``: the deadline stopped the trajectories.
    """
    import time

    from ltlcert.envs.product_env import ProductEnv

    rng = np.random.default_rng(seed)
    states = np.asarray(states, dtype=float)
    n = len(states)
    env = ProductEnv(task, n, q_init="fixed", max_steps=horizon, auto_reset=False)
    obs = env.reset(states=states, q=task.ldba.initial)
    gains = []
    alive = np.ones(n, dtype=bool)
    cut = False
    for t in range(horizon):
        if t and time.perf_counter() > deadline:
            cut = True
            break
        s, q, v = env.state.copy(), env.q.copy(), env.v.copy()
        u = rng.normal(size=(n, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        a0, _ = controller.action_bounds(s, s, q, v)
        s1 = s + delta * u
        a1, _ = controller.action_bounds(s1, s1, q, v)
        g = np.abs(np.clip(a1, -1, 1) - np.clip(a0, -1, 1)).max(axis=1) / delta
        gains.append(g[alive])
        a = controller.actions(obs, env.state, env.q, env.v)
        obs, _, term, _, _ = env.step(np.asarray(a, dtype=np.float64))
        alive &= ~np.asarray(term, dtype=bool)
        if not alive.any():
            break
    g = np.concatenate(gains)
    return {"delta": delta, "steps": int(len(g)), "median": float(np.median(g)),
            "p90": float(np.percentile(g, 90)), "p99": float(np.percentile(g, 99)),
            "max": float(g.max()), "share_above_10": float((g > 10).mean()),
            "cut_by_budget": cut}
