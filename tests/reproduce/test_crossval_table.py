"""experiments/scripts/crossval_table.py: the README's cross-validation table, seed 0 rows."""

import json


def _member(seed, success, rho):
    return {"seed": seed, "ddpg_success": success, "critic_vs_exact_spearman": rho}


def test_seed_zero_rows_from_the_work_directory(tmp_path, capsys, script):
    run = tmp_path / "work/crossval/example1-fixed-s0-x"
    run.mkdir(parents=True)
    run.joinpath("crossval.json").write_text(json.dumps({"sets": {
        "initial_states": {"abstraction_controller_success": 1.0,
                           "members": [_member(0, 23 / 30, 0.9644)]},
        "map": {"abstraction_controller_success": 0.5,
                "members": [_member(0, 0.59, None)]}}}))
    summary = {"example1": {"fixed": {"crossval": [{"run": "example1-fixed-s0-x", "seed": 0}]},
                            "uniform": {"crossval": [{"run": "elsewhere", "seed": 1}]}}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    assert script("crossval_table").main([str(tmp_path / "work"), str(tmp_path / "summary.json")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[2] == "| example 1 standard | 76.7% / 59.0% | 100% / 50.0% | 0.96 / – |"
    assert len(out) == 3          # the uniform run has no seed-0 row: none invented
