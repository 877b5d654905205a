"""gymnasium.make_vec("ltlcert/Car-v0", vectorization_mode="vector_entry_point"): a VectorEnv
backed by ProductEnv with SAME_STEP autoreset; config= and render_mode="rgb_array"; SB3's
DDPG trains on it (issue 15 item 5)."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, VectorEnv

from ltlcert.config import load_config
from ltlcert.envs.gym import ENV_ID, LtlcertCarEnv, LtlcertCarVectorEnv
from ltlcert.envs.product_env import ProductEnv
from ltlcert.errors import EnvError

EX3 = "experiments/example3_case1.toml"


def _make_vec(n, **kw):
    return gymnasium.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kw)


def test_make_vec_gives_the_batched_env_with_same_step_autoreset():
    venv = _make_vec(5, max_steps=7)
    assert isinstance(venv, LtlcertCarVectorEnv) and isinstance(venv, VectorEnv)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    assert venv.num_envs == 5 and venv.observation_space.shape == (5, 4 + 3 + 1)
    assert venv.action_space.shape == (5, 2) and venv.single_action_space.shape == (2,)
    obs, info = venv.reset(seed=3)
    assert venv.observation_space.contains(obs) and info["q"].shape == (5,)


def test_it_steps_exactly_as_product_env_and_resets_in_the_same_step():
    venv = _make_vec(6, config=EX3, q_init="uniform", max_steps=9)
    ref = ProductEnv(venv.task, 6, q_init="uniform", max_steps=9, seed=11,
                     end_on_acceptance=True, on_regress="trap")
    obs, _ = venv.reset(seed=11)
    np.testing.assert_array_equal(obs, ref.observe())
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(40):
        a = rng.uniform(-1, 1, (6, 2)).astype(np.float32)
        obs, r, term, trunc, info = venv.step(a)
        o2, r2, te2, tr2, i2 = ref.step(a.astype(np.float64))
        np.testing.assert_array_equal(obs, o2)
        np.testing.assert_array_equal(r, r2)
        assert (term == te2).all() and (trunc == tr2).all() and (info["q"] == i2["q"]).all()
        done = term | trunc
        if done.any():
            ended += done.sum()
            assert (info["_final_obs"] == done).all() and (info["_final_info"] == done).all()
            for i in np.flatnonzero(done):
                np.testing.assert_array_equal(info["final_obs"][i], i2["final_obs"][i])
                assert not np.array_equal(obs[i], info["final_obs"][i])   # a new start
            assert all(info["final_obs"][i] is None for i in np.flatnonzero(~done))
        else:
            assert "final_obs" not in info
    assert ended >= 6 and (venv._env.t < 9).all()


def test_reset_reproducible_and_next_episodes_without_seed():
    venv = _make_vec(3)
    a = venv.reset(seed=5)[0]
    b = venv.reset()[0]                    # each car's next episode
    np.testing.assert_array_equal(a, venv.reset(seed=5)[0])
    assert not np.array_equal(a, b)
    fresh = [_make_vec(3).reset()[0] for _ in range(2)]   # unseeded: np_random draws a seed
    assert not np.array_equal(*fresh)
    with pytest.raises(EnvError, match="takes no options"):
        venv.reset(options={"state": [0, 0, 0]})


def test_config_sets_the_episode_and_keywords_override_it():
    cfg = load_config(EX3)
    for env in (gymnasium.make(ENV_ID, config=EX3).unwrapped, _make_vec(2, config=cfg)):
        pe = env._env
        assert (pe.on_regress, pe.max_steps, pe.q_init, pe.end_on_acceptance) == \
            ("trap", 200, "uniform", True)
        assert env.task.formula == cfg.task.formula
    pe = _make_vec(2, config=cfg, q_init="fixed", max_steps=50, on_regress="ignore")._env
    assert (pe.q_init, pe.max_steps, pe.on_regress) == ("fixed", 50, "ignore")
    std = load_config("experiments/example2.toml")        # the standard method's 600 steps
    assert LtlcertCarEnv(config=std, q_init="fixed")._env.max_steps == \
        std.episode.steps_for("fixed") == 600
    with pytest.raises(EnvError, match="task= or config=, not both"):
        LtlcertCarEnv(LtlcertCarEnv().task, config=cfg)
    with pytest.raises(EnvError, match="ExperimentConfig or the path"):
        LtlcertCarVectorEnv(2, config=42)


@pytest.mark.filterwarnings("ignore:.*render_mode=.ansi.")
@pytest.mark.parametrize("make", [lambda **kw: gymnasium.make(ENV_ID, **kw).unwrapped,
                                  lambda **kw: _make_vec(3, **kw)])
def test_render_rgb_array(make):
    env = make(render_mode="rgb_array", config=EX3)
    env.reset(seed=0)
    frames = env.render()
    frames = frames if isinstance(frames, tuple) else (frames,)
    assert len(frames) == getattr(env, "num_envs", 1)
    for f in frames:
        assert f.shape == (256, 256, 3) and f.dtype == np.uint8
        assert len(np.unique(f.reshape(-1, 3), axis=0)) >= 5   # walls, regions, car
    assert make(config=EX3).render() is None
    with pytest.raises(EnvError, match="render_mode must be None or one of"):
        make(render_mode="ansi")


def test_the_car_is_drawn_where_it_is():
    env = LtlcertCarEnv(render_mode="rgb_array")
    env.reset(seed=0, options={"state": [-4.0, 4.0, 0.0]})     # top left, no region there
    f = env.render()
    dark = np.argwhere(f.sum(axis=2) < 200)
    assert len(dark) and (dark[:, 0] < 64).all() and (dark[:, 1] < 64).all()


def test_check_env_with_render():
    check_env(gymnasium.make(ENV_ID, render_mode="rgb_array", max_steps=10).unwrapped)


def test_bad_actions_to_the_vector_env_are_env_errors():
    venv = _make_vec(3)
    venv.reset(seed=0)
    for bad, message in [(None, "action is None"), ("go", "dtype <U2"),
                         (np.zeros((3, 3)), r"shape \(3, 2\), got \(3, 3\)"),
                         (np.zeros(2), r"shape \(3, 2\), got \(2,\)"),
                         (np.full((3, 2), np.nan), "not finite")]:
        with pytest.raises(EnvError, match=message):
            venv.step(bad)


def test_sb3_ddpg_trains_on_the_vector_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import DDPG

    from ltlcert.envs.sb3 import SB3VecEnv

    venv = SB3VecEnv(_make_vec(4, max_steps=20))
    model = DDPG("MlpPolicy", venv, learning_starts=40, buffer_size=2000, batch_size=32,
                 policy_kwargs={"net_arch": [16, 16]}, seed=0, device="cpu")
    model.learn(400)
    assert model.num_timesteps >= 400
    assert model.replay_buffer.timeouts[:model.replay_buffer.pos].any()   # truncations seen
    obs = venv.reset()
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (4, 2) and np.isfinite(action).all()
