"""Training loop: determinism, bitwise resume after an interruption, bad input."""

import json
import os
import shutil
import stat

import numpy as np
import pytest
import torch

from ltlcert.config import config_from_dict
from ltlcert.errors import ConfigError, TrainingError
from ltlcert.rl import train as train_mod
from ltlcert.outputs import atomic_write_text
from ltlcert.rl.train import load_agent, train

SMALL = {"hidden": [16, 16], "learning_starts": 50, "batch_size": 16, "buffer_size": 150,
         "checkpoint_every": 100}


def _cfg(formula="F(a & F b)", end_on_acceptance=True, **ddpg):
    return config_from_dict({
        "name": "tiny", "task": {"formula": formula},
        "workspace": {"bounds": [-5, 5, -5, 5],
                      "regions": {"a": [-3.5, -2, -3.5, -2], "b": [2, 3.5, 2, 3.5]}},
        "episode": {"max_steps": 40, "end_on_acceptance": end_on_acceptance},
        "ddpg": {**SMALL, **ddpg}})


def _params(agent):
    sd = agent.state_dict()
    return torch.cat([sd["actors"], sd["critics"]])


def test_same_seed_gives_identical_weights(tmp_path):
    cfg = _cfg()
    a = train(cfg, "uniform", 250, 3, tmp_path / "a", n_seeds=2)
    b = train(cfg, "uniform", 250, 3, tmp_path / "b", n_seeds=2)
    c = train(cfg, "uniform", 250, 4, tmp_path / "c", n_seeds=2)
    assert torch.equal(_params(a.agent), _params(b.agent))
    assert (tmp_path / "a/curves.csv").read_text() == (tmp_path / "b/curves.csv").read_text()
    assert not torch.equal(_params(a.agent), _params(c.agent))
    assert a.agent.actor_opt.t == 250 - 50 + 1          # one update per step once started
    meta = json.loads((tmp_path / "a/config.json").read_text())
    assert meta["ddpg"]["hidden"] == [16, 16] and meta["ddpg"]["gamma"] == 0.99
    assert meta["seed"] == 3 and meta["n_seeds"] == 2 and "torch" in meta["versions"]
    assert "git_commit" in meta and meta["experiment"]["task"]["formula"] == "F(a & F b)"


@pytest.mark.parametrize("formula", ["F G a"])   # ε-edges and a trap: every code path
def test_interrupted_and_resumed_run_equals_uninterrupted(tmp_path, formula, monkeypatch):
    cfg = _cfg(formula, False, epsilon_explore=0.2)   # not co-safety: no end on acceptance
    jumps = []
    real = train_mod.choose_epsilon_jumps

    def spy(*args, **kw):
        out = real(*args, **kw)
        jumps.append((len(out[0]), int(out[2].sum())))
        return out

    monkeypatch.setattr(train_mod, "choose_epsilon_jumps", spy)
    full = train(cfg, "uniform", 330, 0, tmp_path / "full")
    assert sum(j for j, _ in jumps) > 0 and sum(g for _, g in jumps) > 0   # random and greedy

    def crash(t):
        if t == 250:                       # after the checkpoint at 200: 50 steps are lost
            raise RuntimeError("simulated kill")

    with pytest.raises(RuntimeError, match="simulated kill"):
        train(cfg, "uniform", 330, 0, tmp_path / "cut", callback=crash)
    resumed = train(cfg, "uniform", 330, 0, tmp_path / "cut")
    assert torch.equal(_params(full.agent), _params(resumed.agent))
    assert torch.equal(full.agent.critic_opt.exp_avg_sq, resumed.agent.critic_opt.exp_avg_sq)
    assert (tmp_path / "full/curves.csv").read_text() == \
        (tmp_path / "cut/curves.csv").read_text()
    f = torch.load(tmp_path / "full/checkpoint.pt", weights_only=True)
    r = torch.load(tmp_path / "cut/checkpoint.pt", weights_only=True)
    assert torch.equal(f["buffer"]["data"], r["buffer"]["data"])   # wrapped around (150 rows)
    assert len(full.curves) >= 330 // 40                # episodes (some end in the trap)
    agent, meta = load_agent(tmp_path / "cut")
    assert torch.equal(_params(agent), _params(resumed.agent))
    assert meta["method"] == "uniform"


def test_extending_a_run_equals_training_that_long_from_the_start(tmp_path):
    # The replay capacity is min(buffer_size, steps): the extended run's buffer is larger
    # than the checkpointed one, which must continue after its rows, not overwrite row 0.
    cfg = _cfg(buffer_size=1000)
    full = train(cfg, "uniform", 260, 0, tmp_path / "full")
    train(cfg, "uniform", 160, 0, tmp_path / "ext")
    extended = train(cfg, "uniform", 260, 0, tmp_path / "ext")
    assert extended.steps == 260
    assert torch.equal(_params(full.agent), _params(extended.agent))
    f = torch.load(tmp_path / "full/checkpoint.pt", weights_only=True)["buffer"]
    e = torch.load(tmp_path / "ext/checkpoint.pt", weights_only=True)["buffer"]
    assert (f["pos"], f["size"]) == (e["pos"], e["size"]) == (0, 260)     # full: wraps next
    assert torch.equal(f["data"], e["data"])


def test_asking_for_fewer_steps_than_trained_changes_nothing(tmp_path):
    cfg = _cfg()
    train(cfg, "uniform", 160, 0, tmp_path / "r")
    before = {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()}
    again = train(cfg, "uniform", 60, 0, tmp_path / "r")      # the checkpoint holds 160 rows
    assert again.steps == 160
    assert {p.name: p.read_bytes() for p in (tmp_path / "r").iterdir()} == before
    agent, _ = load_agent(tmp_path / "r")
    assert torch.equal(_params(agent), _params(again.agent))


def test_resume_refuses_a_different_configuration(tmp_path):
    train(_cfg(), "uniform", 60, 0, tmp_path / "r")
    with pytest.raises(TrainingError, match=r"different ddpg\.gamma \(0\.99, now 0\.9\)"):
        train(_cfg(gamma=0.9), "uniform", 60, 0, tmp_path / "r")
    train(_cfg(gamma=0.9), "uniform", 60, 0, tmp_path / "r", resume=False)   # explicit restart


def test_nan_actions_are_rejected(tmp_path, monkeypatch):
    def nan_act(self, obs):
        return torch.full(obs.shape[:-1] + (2,), float("nan"))

    monkeypatch.setattr(train_mod.DDPG, "act", nan_act)
    with pytest.raises(TrainingError, match="non-finite actions.*diverged"):
        train(_cfg(learning_starts=0), "fixed", 10, 0, tmp_path / "n")


def test_bad_ddpg_table_fails_before_training(tmp_path):
    with pytest.raises(ConfigError, match=r"ddpg\.lr: unknown key"):
        train(_cfg(lr=1e-3), "fixed", 10, 0, tmp_path / "x")
    assert not (tmp_path / "x").exists()
    with pytest.raises(ConfigError, match="method must be one of"):
        train(_cfg(), "random", 10, 0, tmp_path / "x")


def test_episode_length_per_method(tmp_path):
    data = {"name": "t", "task": {"formula": "F(a & F b)"},
            "workspace": {"bounds": [-5, 5, -5, 5],
                          "regions": {"a": [-3.5, -2, -3.5, -2], "b": [2, 3.5, 2, 3.5]}},
            "episode": {"max_steps": 20, "max_steps_fixed": 60, "end_on_acceptance": False},
            "ddpg": SMALL}
    cfg = config_from_dict(data)
    fixed = train(cfg, "fixed", 120, 0, tmp_path / "f")
    uni = train(cfg, "uniform", 120, 0, tmp_path / "u")
    assert {int(r[5]) for r in fixed.curves} == {60}
    assert {int(r[5]) for r in uni.curves} == {20}
    np.testing.assert_allclose([r[6] for r in uni.curves], [r[4] / 20 for r in uni.curves])
    # end_on_acceptance (Algorithm 2): an episode shorter than the limit completed a round
    # (success); starting in the accepting sink it lasts one step with return r_g.
    data["episode"]["end_on_acceptance"] = True
    ends = train(config_from_dict(data), "uniform", 120, 0, tmp_path / "e").curves
    short = [r for r in ends if int(r[5]) < 20]
    assert short and all(int(r[7]) == 1 for r in short)
    assert any(int(r[5]) == 1 and r[4] == 50.0 for r in short)


def test_ctrl_c_stops_between_steps_and_resumes_exactly(tmp_path):
    import os
    import signal

    cfg = _cfg(checkpoint_every=0)
    before = signal.getsignal(signal.SIGINT)   # SIG_IGN under `cmd &` in a script, else default
    full = train(cfg, "uniform", 160, 0, tmp_path / "full")

    def interrupt(t):
        if t == 90:
            os.kill(os.getpid(), signal.SIGINT)    # delivered mid-loop, honoured after a step

    with pytest.raises(KeyboardInterrupt):
        train(cfg, "uniform", 160, 0, tmp_path / "cut", callback=interrupt)
    state = torch.load(tmp_path / "cut/checkpoint.pt", weights_only=True)
    assert state["loop"]["t"] == 90
    resumed = train(cfg, "uniform", 160, 0, tmp_path / "cut")
    assert torch.equal(_params(full.agent), _params(resumed.agent))
    assert signal.getsignal(signal.SIGINT) is before            # the handler is restored


def test_no_resume_removes_the_old_checkpoint_before_rewriting_config(tmp_path):
    run = tmp_path / "r"
    train(_cfg(), "uniform", 120, 0, run)                  # checkpoint at 100 and 120

    def crash(t):
        if t == 10:                                        # before the new run's first save
            raise RuntimeError("simulated kill")

    with pytest.raises(RuntimeError, match="simulated kill"):
        train(_cfg(gamma=0.9), "uniform", 120, 0, run, resume=False, callback=crash)
    assert json.loads((run / "config.json").read_text())["ddpg"]["gamma"] == 0.9
    assert not (run / "checkpoint.pt").exists() and not (run / "curves.csv").exists()
    # A plain run now starts over under the new config instead of resuming the old weights.
    again = train(_cfg(gamma=0.9), "uniform", 60, 0, run)
    fresh = train(_cfg(gamma=0.9), "uniform", 60, 0, tmp_path / "fresh")
    assert again.steps == 60 and torch.equal(_params(again.agent), _params(fresh.agent))


@pytest.mark.parametrize("seed, n_seeds", [(-1, 1), (10 ** 23, 1), (2 ** 63 - 1, 2)])
def test_seeds_out_of_range_fail_before_training(tmp_path, seed, n_seeds):
    with pytest.raises(ConfigError,
                       match=rf"seed must lie in \[0, 2\*\*63 - seeds\], got {seed}"):
        train(_cfg(), "fixed", 10, seed, tmp_path / "x", n_seeds=n_seeds)
    assert not (tmp_path / "x").exists()


def test_run_directory_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    for out in (f, f / "sub"):
        with pytest.raises(ConfigError, match=rf"run directory {out}: {f} is a file"):
            train(_cfg(), "fixed", 10, 0, out)


def test_written_files_get_the_umask_mode_not_mkstemps_0600(tmp_path):
    old = os.umask(0o022)
    try:
        train(_cfg(), "fixed", 60, 0, tmp_path / "r")
        atomic_write_text(tmp_path / "t.txt", "x")
    finally:
        os.umask(old)
    for p in [tmp_path / "t.txt", *(tmp_path / "r").iterdir()]:
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    run = tmp_path_factory.mktemp("trained") / "run"
    train(_cfg(), "fixed", 60, 0, run)
    return run


def _broken_run(tmp_path, trained, fix):
    run = tmp_path / "run"
    shutil.copytree(trained, run)
    fix(run)
    return run


def _replace_with_dir(p):
    p.unlink()
    p.mkdir()


def _meta_without(key):
    def fix(run):
        meta = json.loads((run / "config.json").read_text())
        del meta[key]
        (run / "config.json").write_text(json.dumps(meta))
    return fix


@pytest.mark.parametrize("fix, message", [
    (lambda r: (r / "checkpoint.pt").write_bytes(b"garbage\x00" * 10),
     r"checkpoint\.pt: not a readable checkpoint"),
    (lambda r: _replace_with_dir(r / "checkpoint.pt"), r"checkpoint\.pt: not a readable"),
    (lambda r: (r / "config.json").write_text("[1, 2]"),
     r"config\.json: expected a JSON object"),
    (lambda r: (r / "config.json").write_text("{"), r"not a training run directory"),
    (lambda r: _replace_with_dir(r / "config.json"), r"not a training run directory"),
    (_meta_without("n_seeds"), r"config\.json: missing key\(s\) n_seeds"),
    (_meta_without("ddpg"), r"config\.json: missing key\(s\) ddpg"),
    (lambda r: (r / "config.json").write_text(json.dumps(
        {**json.loads((r / "config.json").read_text()), "ddpg": {"hidden": [8]}})),
     r"checkpoint\.pt does not fit its config\.json"),
    (lambda r: torch.save({"agent": {}}, r / "checkpoint.pt"),
     r"checkpoint\.pt does not fit its config\.json \(KeyError"),
])
def test_load_agent_names_a_broken_run_directory(tmp_path, trained, fix, message):
    run = _broken_run(tmp_path, trained, fix)
    with pytest.raises(ConfigError, match=message) as e:
        load_agent(run)
    assert str(run) in str(e.value) and "\n" not in str(e.value)


@pytest.mark.parametrize("mode, ends, pays_r_d", [("trap", True, True),
                                                   ("penalize", False, True),
                                                   ("ignore", False, False)])
def test_on_regress_goes_from_the_config_to_the_training_env(mode, ends, pays_r_d):
    # Example 3 case 1: b, then c loses the b-branch of F(b & (!c U d)) — a regression edge.
    # The config's episode.on_regress must reach the env that train() steps.
    from ltlcert.config import load_config

    cfg = load_config("experiments/example3_case1.toml", {"episode.on_regress": mode})
    _, task, env, _, _, _ = train_mod._setup(cfg, "fixed", 10, 0, 1)
    env.reset(states=[[-3.5, 1.5, 0.0]], q=task.ldba.initial)            # in b
    _, r, _, _, info = env.step(np.zeros((1, 2)))
    assert r[0] == cfg.reward.r_g and not info["regress"][0]
    env.reset(states=[[0.0, 1.0, 0.0]], q=int(info["q"][0]))             # then in c
    _, r, term, trunc, info = env.step(np.zeros((1, 2)))
    assert info["regress"][0] and not info["trap"][0]
    assert (bool(term[0]), bool(trunc[0])) == (ends, False)
    assert (r[0] == cfg.reward.r_d) == pays_r_d
    if not pays_r_d:
        assert r[0] == pytest.approx(cfg.reward.r_n * info["distance"][0])
