"""Experiment configs: the paper's values, validation naming keys, round trips."""

import json
import tomllib
from pathlib import Path

import pytest

from ltlcert.config import (ExperimentConfig, config_from_dict, dump_toml, load_config,
                            parse_override, save_config)
from ltlcert.envs.task import make_task
from ltlcert.envs.workspace import Workspace
from ltlcert.errors import ConfigError

EXP = Path(__file__).resolve().parents[1] / "experiments"
NAMES = ["example1", "example2", "example3_case1", "example3_case2"]


def base():
    return tomllib.loads((EXP / "example1.toml").read_text())


def test_paper_values():
    c = {n: load_config(EXP / f"{n}.toml") for n in NAMES}
    assert c["example1"].task.formula == "F(a & F b)"
    assert dict(c["example1"].workspace.regions) == {"a": (-3.5, -2, -3.5, -2),
                                                     "b": (2, 3.5, 2, 3.5)}
    assert dict(c["example2"].workspace.regions)["d"] == (2, 3.5, -3, -1.5)
    assert c["example2"].episode.steps_for("fixed") == 600
    assert c["example2"].episode.steps_for("uniform") == 200
    assert c["example1"].episode.steps_for("fixed") == 200
    for n in ("example3_case1", "example3_case2"):
        assert c[n].task.formula == "F(a & F d) | F(b & (!c U d))"
        assert (c[n].reward.r_g, c[n].reward.r_n, c[n].reward.r_d) == (100, -0.1, -10)
    assert dict(c["example3_case1"].workspace.regions)["c"] == (-1, 1.5, -1, 3.5)
    assert dict(c["example3_case2"].workspace.regions)["c"] == (-4.5, -2.5, 0, 3)
    for cfg in c.values():
        assert cfg.training.steps == 1_000_000 and cfg.dynamics == cfg.dynamics.__class__()
        assert (cfg.evaluation.n_initial, cfg.evaluation.horizon) == (30, 600)
        assert cfg.workspace.bounds == (-5, 5, -5, 5)
    assert c["example3_case1"].evaluation.starts == ((-2, 1.5, 0), (-2, -4, 0))
    assert all(cfg.episode.end_on_acceptance for cfg in c.values())   # Algorithm 2


def test_end_on_acceptance_default_and_override(tmp_path):
    d = base()
    del d["episode"]["end_on_acceptance"]
    assert config_from_dict(d).episode.end_on_acceptance is True
    cfg = load_config(EXP / "example1.toml", dict([parse_override(
        "episode.end_on_acceptance=false")]))
    assert cfg.episode.end_on_acceptance is False
    assert load_config(save_config(cfg, tmp_path / "c.toml")) == cfg


@pytest.mark.parametrize("name", NAMES)
def test_round_trip_toml_and_json(tmp_path, name):
    cfg = load_config(EXP / f"{name}.toml")
    assert config_from_dict(cfg.to_dict()) == cfg
    assert config_from_dict(tomllib.loads(dump_toml(cfg.to_dict()))) == cfg
    for suffix in (".toml", ".json"):
        p = save_config(cfg, tmp_path / f"run{suffix}")
        assert load_config(p) == cfg
    assert json.loads((tmp_path / "run.json").read_text())["name"] == name


def test_round_trip_with_ddpg_table(tmp_path):
    d = base()
    d["ddpg"] = {"lr_actor": 1e-4, "hidden": [400, 300], "noise": {"kind": "ou", "sigma": 0.2},
                 "use_bn": False}
    cfg = config_from_dict(d)
    assert cfg.ddpg["noise"]["kind"] == "ou"
    assert load_config(save_config(cfg, tmp_path / "c.toml")) == cfg


@pytest.mark.parametrize("path,value,message", [
    ("reward.r_g", -1, r"reward\.r_g must be > 0, got -1$"),
    ("reward.r_n", 0.5, r"reward\.r_n must be ≤ 0, got 0\.5"),
    ("reward.r_d", -0.01, r"reward\.r_d must be ≤ reward\.r_n"),
    ("reward.r_g", "big", r"reward\.r_g must be a finite number, got 'big'"),
    ("reward.r_g", float("nan"), r"reward\.r_g must be a finite number"),
    ("reward.distance_from", "x", r"reward\.distance_from must be one of 's', 's_next'"),
    ("episode.max_steps", 0, r"episode\.max_steps must be in \[1, 100,000\] steps, got 0"),
    ("episode.max_steps", 10**18, r"episode\.max_steps must be in \[1, 100,000\] steps"),
    ("episode.max_steps_fixed", 10**6, r"episode\.max_steps_fixed must be in \[1, 100,000\]"),
    ("evaluation.horizon", 10**9, r"evaluation\.horizon must be in \[1, 100,000\] steps"),
    ("episode.max_steps", 2.5, r"episode\.max_steps must be an integer, got 2\.5"),
    ("episode.max_steps_fixed", True, r"episode\.max_steps_fixed must be an integer"),
    ("episode.q_init", "random", r"episode\.q_init must be one of 'fixed', 'uniform'"),
    ("episode.end_on_acceptance", 1, r"episode\.end_on_acceptance must be true or false, "
     r"got 1"),
    ("dynamics.integrator", "midpoint", r"dynamics\.integrator must be one of"),
    ("dynamics.dt", 0, r"dynamics\.dt must be in \[0\.001, 1\.0\] seconds .*got 0$"),
    ("dynamics.dt", 1e300, r"dynamics\.dt must be in \[0\.001, 1\.0\] seconds"),
    ("dynamics.dt", 1e-6, r"dynamics\.dt must be in \[0\.001, 1\.0\] seconds"),
    ("evaluation.n_initial", -3, r"evaluation\.n_initial must be ≥ 1"),
    ("evaluation.starts", [[0, 0]], r"evaluation\.starts\[0\] must be a list of 3 numbers"),
    ("workspace.bounds", [5, -5, -5, 5], r"workspace\.bounds must be \[xmin, xmax"),
    ("workspace.regions", {"a": [0, 1, 0]}, r"workspace\.regions\.a must be a list of 4"),
    ("workspace.regions", {"A": [0, 1, 0, 1]}, r"workspace\.regions\.A: a region name"),
    ("task.formula", "F(a &", r"task\.formula does not parse"),
    ("task.formula", 3, r"task\.formula must be a string"),
    ("ddpg", 3, r"'ddpg' must be a table"),
    ("name", "../../tmp/x", r"name '\.\./\.\./tmp/x': use letters, digits"),
    ("name", ".hidden", r"name '\.hidden': use letters"),
    ("workspace.regions", {"a": [6, 7, 0, 1], "b": [2, 3.5, 2, 3.5]},
     r"workspace\.regions\.a: the box lies outside the workspace bounds"),
    ("evaluation.starts", [[0, 0, 0], [3, 3, 0]],     # b = [2, 3.5]²
     r"evaluation\.starts\[1\]: \(3\.0, 3\.0\) lies inside region 'b' .*free workspace"),
    ("evaluation.starts", [[2, 2, 0]],                # on b's corner: regions are closed
     r"evaluation\.starts\[0\]: \(2\.0, 2\.0\) lies inside region 'b'"),
    ("evaluation.starts", [[0, 0, 0], [9, 0, 0]],
     r"evaluation\.starts\[1\]: \(9\.0, 0\.0\) lies outside the workspace"),
    # TOML reads integers of any length; one beyond float's range was an OverflowError
    # (found by the 10-minute fuzz run)
    ("reward.r_d", -10 ** 400, r"reward\.r_d must be a finite number, got -1000.*402 characters"),
])
def test_bad_values_name_the_key(path, value, message):
    d = base()
    sec, key = path.split(".") if "." in path else (None, path)
    if sec is None:
        d[key] = value
    else:
        d[sec][key] = value
    with pytest.raises(ConfigError, match=message):
        config_from_dict(d)


@pytest.mark.parametrize("path,message", [
    ("reward.rg", r"unknown key 'reward\.rg' \(did you mean 'r_g'\?\)"),
    ("rewards", r"unknown key 'rewards' \(did you mean 'reward'\?\)"),
    ("episode.maxsteps", r"unknown key 'episode\.maxsteps' \(did you mean 'max_steps'\?\)"),
    ("evaluation.zzz", r"unknown key 'evaluation\.zzz' \(known: n_initial, horizon"),
])
def test_unknown_keys(path, message):
    d = base()
    if "." in path:
        sec, key = path.split(".")
        d[sec][key] = 1
    else:
        d[path] = {}
    with pytest.raises(ConfigError, match=message):
        config_from_dict(d)


def test_missing_region_fails_before_training():
    d = base()
    d["task"]["formula"] = "F(a & F e)"
    with pytest.raises(ConfigError, match=r"task\.formula names region\(s\) 'e' .*regions: a, b"):
        config_from_dict(d)
    # make_task checks before translating (the translator is never reached).
    ws = Workspace((-5, 5, -5, 5), {"a": (0, 1, 0, 1)})
    with pytest.raises(ConfigError, match="'b', 'c'"):
        make_task("F(a & F(b | c))", ws)


def test_overrides_and_missing():
    cfg = load_config(EXP / "example1.toml", {"reward.r_g": 100, "ddpg.batch": 64})
    assert cfg.reward.r_g == 100.0 and cfg.ddpg == {"batch": 64}
    with pytest.raises(ConfigError, match=r"unknown key 'reward\.rg'"):
        load_config(EXP / "example1.toml", {"reward.rg": 1})
    assert parse_override("reward.r_g=100") == ("reward.r_g", 100)
    assert parse_override("episode.q_init = fixed") == ("episode.q_init", "fixed")
    assert parse_override("evaluation.starts=[[0,0,0]]")[1] == [[0, 0, 0]]
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        parse_override("reward.r_g")
    d = base()
    del d["task"]
    with pytest.raises(ConfigError, match="missing key 'task.formula'"):
        config_from_dict(d)
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(EXP / "nope.toml")


def test_bad_toml_and_frozen(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text("[task\nformula = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(p)
    cfg = load_config(EXP / "example1.toml")
    assert isinstance(cfg, ExperimentConfig)
    with pytest.raises(AttributeError):
        cfg.reward.r_g = 1.0


def test_on_regress_is_validated_and_kept_out_of_default_dicts():
    import pytest

    from ltlcert.config import load_config
    from ltlcert.errors import ConfigError

    cfg = load_config("experiments/example3_case1.toml")
    assert cfg.episode.on_regress == "trap" and cfg.to_dict()["episode"]["on_regress"] == "trap"
    # The default is not written, so configs (and job keys) from before the key stay the same.
    assert "on_regress" not in load_config("experiments/example1.toml").to_dict()["episode"]
    with pytest.raises(ConfigError, match="episode.on_regress"):
        load_config("experiments/example1.toml", {"episode.on_regress": "halt"})


@pytest.mark.parametrize("name, text, message", [
    ("a.toml", "task = 5\n", r"'task' must be a table, got int 5 in .*a\.toml"),
    ("a.json", '{"task": null}', r"'task' must be a table, got NoneType None"),
    ("a.json", "[1, 2]", r"top level\) must be a table, got list"),
    ("a.json", '"x"', r"top level\) must be a table, got str 'x'"),
])
def test_non_table_top_level_or_task_names_the_key(tmp_path, name, text, message):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_config(p)


def test_override_replacing_task_by_a_number_names_the_key(tmp_path, capsys):
    from ltlcert.cli import main

    with pytest.raises(ConfigError, match="'task' must be a table"):
        load_config(EXP / "example1.toml", dict([parse_override("task=5")]))
    with pytest.raises(ConfigError, match="top level"):   # overrides on a list top level
        p = tmp_path / "l.json"
        p.write_text("[1]")
        load_config(p, {"reward.r_g": 1})
    bad = tmp_path / "bad.toml"
    bad.write_text("task = 5\n")
    assert main(["reproduce", "--configs", str(bad), "--dry-run"]) == 2
    assert "'task' must be a table" in capsys.readouterr().err


def test_non_utf8_config_names_the_file(tmp_path, capsys):
    from ltlcert.cli import main

    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xff\xfename = 'x'\n")
    with pytest.raises(ConfigError, match=r"bom\.toml: not a UTF-8 text file"):
        load_config(p)
    assert main(["abstract", str(p)]) == 2
    assert "not a UTF-8 text file" in capsys.readouterr().err


def test_saved_configs_get_the_umask_mode_not_mkstemps_0600(tmp_path):
    import os
    import stat

    old = os.umask(0o027)
    try:
        p = save_config(load_config("experiments/example1.toml"), tmp_path / "c.json")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == 0o640


def test_output_dir_creates_directories_and_names_a_file_in_the_way(tmp_path):
    from ltlcert.outputs import output_dir

    assert output_dir(tmp_path / "a" / "b", "--out").is_dir()
    f = tmp_path / "f"
    f.write_text("")
    for p in (f, f / "sub"):
        with pytest.raises(ConfigError, match=f"^--out {p}: {f} is a file, not a directory$"):
            output_dir(p, "--out")
    assert output_dir(tmp_path / "c", "--work", create=False) == tmp_path / "c"
    assert not (tmp_path / "c").exists()


def test_reward_kind_is_validated_and_kept_out_of_default_dicts():
    """reward.kind = "paper" (the default) is not written, so finished runs keep their job
    keys; "potential" round-trips with its shaping scale; bad values name the key."""
    base = load_config("experiments/example1.toml")
    assert base.reward.kind == "paper"
    assert "kind" not in base.to_dict()["reward"] and "shaping" not in base.to_dict()["reward"]
    pot = load_config("experiments/example1.toml", {"reward.kind": "potential",
                                                    "reward.shaping": 2})
    d = pot.to_dict()
    assert d["reward"]["kind"] == "potential" and d["reward"]["shaping"] == 2.0
    assert config_from_dict(d) == pot
    for over, message in [({"reward.kind": "shaped"}, "reward.kind must be one of"),
                          ({"reward.kind": "potential", "reward.shaping": -1},
                           "reward.shaping must be ≥ 0, got -1"),
                          ({"reward.shaping": 1.0}, "reward.shaping applies to reward.kind"),
                          ({"reward.kind": "potential", "reward.shaping": "x"},
                           "reward.shaping must be a finite number")]:
        with pytest.raises(ConfigError, match=message):
            load_config("experiments/example1.toml", over)
    with pytest.raises(ConfigError, match="episode.on_regress = 'trap'.*set episode.on_regress"):
        load_config("experiments/example3_case1.toml", {"reward.kind": "potential"})
    ok = load_config("experiments/example3_case1.toml", {"reward.kind": "potential",
                                                          "episode.on_regress": "ignore"})
    assert ok.episode.on_regress == "ignore"
