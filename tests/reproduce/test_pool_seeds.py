"""experiments/scripts/pool_seeds.py: pooling disjoint seeds of two reports of one config."""

import json
from pathlib import Path

import pytest

from ltlcert.errors import ConfigError
from ltlcert.reproduce.stats import clopper_pearson

def _entry(seeds, k30, k1000):
    return {"seed_ids": seeds, "steps": 1000, "episode_steps": 200, "horizon": 600,
            "n_states": 30, "n_states_1000": 1000,
            "success_per_seed": [k / 30 for k in k30], "success_successes": sum(k30),
            "success_trials": 30 * len(k30),
            "success_1000_per_seed": [k / 1000 for k in k1000],
            "success_1000_successes": sum(k1000), "success_1000_trials": 1000 * len(k1000)}


def _write(path, seeds, fixed, uniform):
    path.write_text(json.dumps({"example1": {"fixed": _entry(seeds, *fixed),
                                             "uniform": _entry(seeds, *uniform)}}))
    return str(path)


def test_pools_counts_and_per_seed_rates(tmp_path, capsys, script):
    mod = script("pool_seeds")
    a = _write(tmp_path / "a.json", [0, 1], ([30, 0], [990, 3]), ([27, 24], [900, 850]))
    b = _write(tmp_path / "b.json", [2], ([15], [500]), ([30], [999]))
    res = mod.pooled("example1", [a, b])
    f = res["fixed"]
    assert f["seeds"] == [0, 1, 2] and f["success_per_seed"] == [1.0, 0.0, 0.5]
    assert (f["success_successes"], f["success_trials"]) == (45, 90)
    assert f["success_mean"] == pytest.approx(0.5) and f["success_std"] == pytest.approx(0.5)
    assert f["success_ci_pooled"] == clopper_pearson(45, 90)
    assert res["uniform"]["success_1000_successes"] == 2749
    assert mod.main(["example1", a, b]) == 0
    assert "gap ours − standard (success)" in capsys.readouterr().out


def test_overlapping_seeds_and_other_budgets_are_refused(tmp_path, script):
    mod = script("pool_seeds")
    a = _write(tmp_path / "a.json", [0, 1], ([30, 0], [990, 3]), ([27, 24], [900, 850]))
    with pytest.raises(ConfigError, match="overlap"):
        mod.pooled("example1", [a, a])
    other = json.loads(Path(a).read_text())
    for e in other["example1"].values():
        e.update(seed_ids=[5, 6], steps=2000)
    (tmp_path / "c.json").write_text(json.dumps(other))
    with pytest.raises(ConfigError, match="steps = 2000"):
        mod.pooled("example1", [a, str(tmp_path / "c.json")])
    with pytest.raises(ConfigError, match="no config 'example9'"):
        mod.pooled("example9", [a])
