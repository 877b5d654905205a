"""The deployed controller (``ltlcert.rl.policy.deployed_policy``, issue 27 item 4) is, bit
for bit, the float64 controller that ``ltlcert certify --arithmetic float64`` certifies and
``ltlcert evaluate --arithmetic float64`` evaluates, on the env's own float64 observation."""

import numpy as np
import pytest

from ltlcert.errors import ConfigError

RUN = "experiments/results/archive/runs/example1-uniform-s1-2-66373200"


def test_the_deployed_policy_is_the_certified_one():
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.rl.evaluate import _float64_actor
    from ltlcert.rl.policy import deployed_policy
    from ltlcert.rl.train import load_agent
    from ltlcert.verify.controllers import PolicyController

    pol = deployed_policy(RUN, member=1)
    agent, meta = load_agent(RUN)
    task = build_task(config_from_dict(meta["experiment"]))
    env = ProductEnv(task, 64, q_init="uniform", max_steps=50, seed=5)
    env.reset()
    certified = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc, member=1,
                                 arithmetic="float64")
    evaluated = _float64_actor(agent.actor)
    for _ in range(20):
        obs64 = env.observe(np.float64)
        assert np.array_equal(pol.observation(env.state, env.q, env.v), obs64)
        a = pol(env.state, env.q, env.v)
        assert a.dtype == np.float64
        assert np.array_equal(a, certified.actions(None, env.state, env.q, env.v))
        n = len(obs64)
        both = evaluated(np.concatenate([obs64] * agent.actor.n_members), n)
        assert np.array_equal(a, both[n:2 * n])          # member 1's rows
        env.step(a)
    with pytest.raises(ConfigError, match="member 7 out of range"):
        deployed_policy(RUN, member=7)
