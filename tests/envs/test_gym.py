"""The gymnasium wrapper passes gymnasium's checker and agrees with ProductEnv."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from ltlcert.envs.gym import ENV_ID, LtlcertCarEnv
from ltlcert.envs.task import Task
from ltlcert.errors import EnvError


def hand_task(hand, name):
    ws, ann = hand(name)
    return Task(name, ann.ldba, ann, ws, 50.0, -0.1, -10.0)


@pytest.mark.parametrize("name", ["ex1", "gfab", "until2", "fga"])
def test_check_env_passes(hand, name):
    env = LtlcertCarEnv(hand_task(hand, name), max_steps=20)
    check_env(env, skip_render_check=True)


def test_episode_semantics(hand):
    env = LtlcertCarEnv(hand_task(hand, "until2"), q_init="fixed", max_steps=5)
    obs, info = env.reset(seed=0, options={"state": [-3.5, 1.5, 0.0]})
    assert env.observation_space.contains(obs) and info == {"q": 0, "v": 1}
    obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
    assert (r, term, trunc, info["trap"]) == (-10.0, True, False, True)
    obs, _ = env.reset(seed=0, options={"state": [0.0, 0.0, 0.0]})
    for t in range(5):
        obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
        assert r == pytest.approx(-0.1 * np.hypot(3.0, 1.5)) and not term and trunc == (t == 4)
    with pytest.raises(EnvError, match="not finite"):
        env.step(np.array([np.nan, 0.0]))


@pytest.mark.parametrize("end", [True, False])
def test_end_on_acceptance(hand, end):
    # Default True (Algorithm 2): starting in example 1's accepting sink ends after one step.
    kw = {} if end else {"end_on_acceptance": False}
    env = LtlcertCarEnv(hand_task(hand, "ex1"), max_steps=5, **kw)
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.0], "q": 2})
    obs, r, term, trunc, info = env.step(np.zeros(2, np.float32))
    assert (r, term, trunc, info["round"], info["accepting"]) == (50.0, end, False, True, True)
    assert env.observation_space.contains(obs)


def test_seeded_reset_is_reproducible(hand):
    env = LtlcertCarEnv(hand_task(hand, "ex1"))
    a = [env.reset(seed=5)[0] for _ in range(2)]
    np.testing.assert_array_equal(a[0], a[1])
    assert not np.array_equal(a[0], env.reset(seed=6)[0])


def test_epsilon_in_wrapper(hand):
    env = LtlcertCarEnv(hand_task(hand, "fga"), q_init="fixed")
    env.reset(seed=0)
    tgt, alt = env.epsilon_options()
    assert tgt.tolist() == [1]
    obs = env.apply_epsilon(1)
    np.testing.assert_array_equal(obs, alt[0])


def test_registered(hand):
    assert ENV_ID in gymnasium.registry
    env = gymnasium.make(ENV_ID, task=hand_task(hand, "ex1"), disable_env_checker=True)
    obs, _ = env.reset(seed=1)
    assert obs.shape == env.observation_space.shape


def test_default_env_is_example1():
    env = gymnasium.make(ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.unwrapped.task.formula == "F(a & F b)"
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4 + env.unwrapped.task.ldba.n_states + 1,)


@pytest.mark.parametrize("action,message", [
    (None, "action is None"),
    ("left", "has dtype <U4"),
    ([0.1, "x"], "has dtype <U"),
    (True, "has dtype bool"),
    (np.array([1j, 0]), "has dtype complex"),
    ([[0.0, 0.0], [0.0]], "is not an array of numbers"),
    (np.zeros(3, np.float32), r"shape \(2,\), got \(3,\)"),
    (np.zeros((1, 2), np.float32), r"shape \(2,\), got \(1, 2\)"),
    (np.zeros((2, 1), np.float32), r"shape \(2,\), got \(2, 1\)"),
    ([np.inf, 0.0], "not finite"),
])
def test_every_bad_action_is_an_env_error(hand, action, message):
    env = LtlcertCarEnv(hand_task(hand, "ex1"))
    env.reset(seed=0)
    with pytest.raises(EnvError, match=message):
        env.step(action)
    env.step([0.5, -0.5])          # a plain list of floats is a valid action


@pytest.mark.parametrize("options,message", [
    ({"state": "here"}, r"options\['state'\] must be real numbers"),
    ({"state": [0.0, 0.0]}, r"options\['state'\] must be \(x, y, θ\), got shape \(2,\)"),
    ({"q": "q0"}, r"options\['q'\] must be integers"),
    ({"q": [0, 1]}, r"options\['q'\] must be one automaton state"),
])
def test_bad_reset_options_are_env_errors(hand, options, message):
    env = LtlcertCarEnv(hand_task(hand, "ex1"))
    with pytest.raises(EnvError, match=message):
        env.reset(seed=0, options=options)


# -- issue 29, item 12: bad arguments are EnvError, and an ended episode needs a reset -------
def test_a_task_that_is_not_a_task_is_refused():
    with pytest.raises(EnvError, match=r"task= must be a Task .*, got object"):
        gymnasium.make(ENV_ID, task=object())              # AttributeError before the fix


@pytest.mark.parametrize("flag", ["yes", 1, None.__class__])
def test_end_on_acceptance_must_be_a_bool(flag):
    with pytest.raises(EnvError, match="end_on_acceptance must be True or False"):
        LtlcertCarEnv(end_on_acceptance=flag)              # "yes" was accepted


def test_step_after_the_end_needs_a_reset():
    env = LtlcertCarEnv(max_steps=3)
    with pytest.raises(EnvError, match="call reset"):
        env.step(np.zeros(2, np.float32))                   # never started
    env.reset(seed=0, options={"state": [0.0, 0.0, 0.0], "q": 2})   # the accepting sink
    _, r, term, trunc, _ = env.step(np.zeros(2, np.float32))
    assert term and r == 50.0
    with pytest.raises(EnvError, match="the episode has ended"):
        env.step(np.zeros(2, np.float32))        # kept paying r_g = 50 before the fix
    env.reset(seed=0)
    env.step(np.zeros(2, np.float32))


def test_vector_env_refuses_per_car_seeds_with_one_line():
    venv = gymnasium.make_vec(ENV_ID, num_envs=4, vectorization_mode="vector_entry_point")
    with pytest.raises(EnvError, match="takes one int"):
        venv.reset(seed=[0, 1, 2, 3])           # a gymnasium error deep in seeding before
    with pytest.raises(EnvError, match="seed must be an int"):
        venv.reset(seed="0")
    obs, _ = venv.reset(seed=3)
    assert obs.shape[0] == 4
