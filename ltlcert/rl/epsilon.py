"""ε-actions chosen by the critic (docs/design.md §8).

An ε-edge of the LDBA moves only the automaton state. At each step, for every ε-successor q'
of the current q, the critic compares Q(s, q', π(s, q')) with Q(s, q, π(s, q)); the env jumps
to the best q' when that is larger. In training it also jumps, with a small probability, to a
uniformly chosen ε-successor (exploration of the product MDP's ε-action).
"""

from __future__ import annotations

import numpy as np
import torch

from ltlcert.rl.ddpg import DDPG

__all__ = ["choose_epsilon_jumps"]


def choose_epsilon_jumps(agent: DDPG, obs: np.ndarray, member: np.ndarray,
                         options: tuple[np.ndarray, np.ndarray, np.ndarray],
                         rng: np.random.Generator | None = None, explore: float = 0.0,
                         potentials: tuple[np.ndarray, np.ndarray] | None = None
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decide the ε-jumps of one step.

    Parameters
    ----------
    agent : DDPG with S members.
    obs : (N, obs_dim) current observations.
    member : (N,) int, the member whose critic judges env i.
    options : ``env.epsilon_options()`` = (env_idx (K,), q_target (K,), obs_alt (K, obs_dim)).
    rng, explore : with probability ``explore`` an env with options jumps to a uniformly
        random one of them (training only).
    potentials : ``env.epsilon_potentials(...)`` = (Φ now (N,), Φ after each option (K,)) for
        a critic trained on a shaped reward, which estimates Q − Φ: the values compared are
        the critic's plus Φ. None: no shaping.

    Returns
    -------
    env_idx (J,), q_target (J,), greedy (J,) bool — at most one jump per env, ready for
    ``env.apply_epsilon(env_idx, q_target)``; ``greedy`` marks the critic's choices.
    """
    env_idx, q_target, obs_alt = options
    if not len(env_idx):
        return env_idx, q_target, np.zeros(0, dtype=bool)
    S = agent.n_members
    # Every member values every row; we keep row j's value under its own member. S is small.
    cur = agent.value(torch.from_numpy(obs)[None].expand(S, -1, -1))
    cur = cur.numpy()[member, np.arange(len(obs))]
    alt = agent.value(torch.from_numpy(np.ascontiguousarray(obs_alt))[None].expand(S, -1, -1))
    alt = alt.numpy()[member[env_idx], np.arange(len(env_idx))]
    if potentials is not None:
        cur, alt = cur + potentials[0], alt + potentials[1]
    # Best option per env: sort by (env, -value) and keep each env's first row.
    order = np.lexsort((-alt, env_idx))
    first = order[np.r_[True, env_idx[order][1:] != env_idx[order][:-1]]]
    jump = alt[first] > cur[env_idx[first]]
    chosen, greedy = first.copy(), jump.copy()
    if explore > 0 and rng is not None:
        envs = env_idx[first]
        counts = np.bincount(env_idx, minlength=len(obs))[envs]
        starts = np.searchsorted(env_idx[order], envs)
        pick = order[starts + np.minimum((rng.random(len(envs)) * counts).astype(int),
                                         counts - 1)]
        rand = rng.random(len(envs)) < explore
        chosen = np.where(rand, pick, chosen)
        greedy = jump & ~rand
        jump = jump | rand
    sel = chosen[jump]
    return env_idx[sel], q_target[sel], greedy[jump]
