"""The critic's choice of ε-jumps (ltlcert.rl.epsilon, docs/design.md §8), on a stand-in critic
whose values are known: Q(obs) = w_member · obs."""

import numpy as np
import pytest
import torch

from ltlcert.rl.epsilon import choose_epsilon_jumps

N_Q = 4          # obs = one-hot q (the rest of a real observation does not matter here)


class LinearCritic:
    """An agent whose critic of member k values an observation as w[k] · obs."""

    def __init__(self, w):
        self.np = np.asarray(w, dtype=np.float32)               # (S, N_Q)
        self.w = torch.from_numpy(self.np)
        self.n_members = len(self.np)

    def value(self, obs):                                        # (S, N, D) -> (S, N)
        return (obs * self.w[:, None, :]).sum(-1)


def _obs(qs):
    return np.eye(N_Q, dtype=np.float32)[qs]


def _options(pairs):
    """(env, q_target) pairs -> env.epsilon_options()'s triple, sorted by env as the env
    lists them."""
    env = np.array([e for e, _ in pairs], dtype=np.int64)
    tgt = np.array([t for _, t in pairs], dtype=np.int64)
    return env, tgt, _obs(tgt)


# Member 0 values q0 < q2 < q1 < q3; member 1 values q2 below q0.
W = [[1.0, 5.0, 3.0, 9.0], [4.0, 0.0, 2.0, 0.0]]


def test_the_best_better_option_is_taken_judged_by_each_envs_own_member():
    agent = LinearCritic(W)
    obs = _obs([0, 0, 0, 3])
    member = np.array([0, 1, 0, 0])
    # env 0: options q2 (3) and q1 (5) against q0 (1): the best one, q1, not the first.
    # env 1: option q2 is worth 2 to its member 1, less than q0's 4: no jump (member 0
    #        would have jumped). env 2: no options. env 3: q1 (5) is below q3 (9).
    options = _options([(0, 2), (0, 1), (1, 2), (3, 1)])
    idx, tgt, greedy = choose_epsilon_jumps(agent, obs, member, options)
    assert idx.tolist() == [0] and tgt.tolist() == [1] and greedy.tolist() == [True]


def test_a_tie_does_not_jump():
    agent = LinearCritic([[2.0, 2.0, 0.0, 0.0]])
    idx, _, _ = choose_epsilon_jumps(agent, _obs([0]), np.zeros(1, np.int64),
                                     _options([(0, 1)]))
    assert len(idx) == 0


def test_no_options_and_explore_without_rng_are_greedy_only():
    agent = LinearCritic(W)
    idx, tgt, greedy = choose_epsilon_jumps(agent, _obs([0]), np.zeros(1, np.int64),
                                            _options([]))
    assert (len(idx), len(tgt), greedy.dtype) == (0, 0, np.bool_)
    options = _options([(0, 2), (0, 1)])
    a = choose_epsilon_jumps(agent, _obs([0]), np.zeros(1, np.int64), options, None, 1.0)
    assert a[1].tolist() == [1] and a[2].tolist() == [True]


def test_exploration_jumps_uniformly_among_each_envs_options():
    agent = LinearCritic(W)
    obs, member = _obs([3, 3, 0]), np.zeros(3, np.int64)
    options = _options([(0, 0), (0, 1), (0, 2), (2, 1)])   # env 0: three worse options
    rng = np.random.default_rng(0)
    picks = {0: [], 2: []}
    for _ in range(600):
        idx, tgt, greedy = choose_epsilon_jumps(agent, obs, member, options, rng, 0.5)
        for e, t, g in zip(idx, tgt, greedy):
            picks[int(e)].append((int(t), bool(g)))
    # env 0 never jumps greedily (every option is worse) but explores half the time,
    # uniformly over its three options; env 2's one option is better: it always jumps, as
    # the critic's choice half the time and at random the other half.
    targets = np.bincount([t for t, _ in picks[0]], minlength=3)
    assert not any(g for _, g in picks[0])
    assert 300 - 45 < targets.sum() < 300 + 45
    assert all(abs(c - targets.sum() / 3) < 40 for c in targets)
    assert len(picks[2]) == 600 and {t for t, _ in picks[2]} == {1}
    assert 300 - 45 < sum(g for _, g in picks[2]) < 300 + 45


@pytest.mark.parametrize("explore", [0.0, 0.3])
def test_every_jump_is_an_offered_option_and_at_most_one_per_env(explore):
    rng = np.random.default_rng(1)
    agent = LinearCritic(rng.normal(size=(2, N_Q)))
    for _ in range(50):
        n = 6
        obs, member = _obs(rng.integers(0, N_Q, n)), rng.integers(0, 2, n)
        pairs = sorted({(int(e), int(t)) for e, t in
                        zip(rng.integers(0, n, 8), rng.integers(0, N_Q, 8))})
        options = _options(pairs)
        idx, tgt, greedy = choose_epsilon_jumps(agent, obs, member, options, rng, explore)
        assert len(set(idx.tolist())) == len(idx)
        assert set(zip(idx.tolist(), tgt.tolist())) <= set(pairs)
        for e, t, g in zip(idx, tgt, greedy):
            if g:   # a greedy jump goes to the member's best option, which beats staying
                w = agent.np[member[e]]
                best = max(w[q] for f, q in pairs if f == e)
                assert w[t] == best > w @ obs[e]
