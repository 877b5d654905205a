"""benchmarks/time_to_success.py's reading of learning records (ltlcert.reproduce.time_to_success)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from ltlcert.reproduce.time_to_success import (PATROL_GOAL, format_table, group_times,
                                               seed_times, target_rate, variant_of)

ROOT = Path(__file__).resolve().parents[2]


def _run(tmp: Path, name: str, config: str, method: str, rates: dict[int, list[float]],
         guidance: dict | None = None, wall_s: float | None = 600.0, every: int = 25_000):
    d = tmp / name
    d.mkdir(parents=True)
    exp = {"name": config, "reward": {"r_g": 1.0}}
    if guidance:
        exp["guidance"] = guidance
    steps = every * max(len(r) for r in rates.values())
    meta = {"experiment": exp, "method": method, "steps": steps}
    if wall_s is not None:
        meta["totals"] = {"wall_s": wall_s}
    (d / "config.json").write_text(json.dumps(meta))
    rows = ["step,member,seed,successes,n,rate,reached_accepting"]
    for k, (seed, rs) in enumerate(rates.items()):
        rows += [f"{every * (i + 1)},{k},{seed},{round(r * 30)},30,{r},0"
                 for i, r in enumerate(rs)]
    (d / "progress.csv").write_text("\n".join(rows) + "\n")
    return d


def test_first_step_at_target_and_never(tmp_path):
    d = _run(tmp_path, "a", "example1", "uniform",
             {0: [0.1, 0.5, 0.84, 0.2], 1: [0.0, 0.0, 0.0, 0.0], 2: [0.9, 0.1, 0.1, 0.1]})
    got = {s.seed: (s.step, s.minutes) for s in seed_times(d)}
    assert target_rate("example1", "uniform") == pytest.approx(25 / 30)
    assert got[0] == (75_000, pytest.approx(75_000 * 600 / 100_000 / 60))
    assert got[1] == (None, None)
    assert got[2][0] == 25_000          # first reach counts, not where it ends
    g, = group_times([(d, "x")])
    assert g.median_step == 75_000 and g.never == [1]


def test_median_counts_never_as_infinite(tmp_path):
    d = _run(tmp_path, "p", "example5_patrol", "uniform",
             {0: [0.0, 0.9], 1: [0.0, 0.0], 2: [0.0, 0.0]})
    assert target_rate("example5_patrol", "fixed") == PATROL_GOAL
    g, = group_times([(d, "x")])
    assert math.isinf(g.median_step) and g.never == [1, 2]


def test_variants_side_by_side_with_ratio(tmp_path):
    base = _run(tmp_path, "b", "example2", "uniform", {0: [0, 0, 0, 0.7], 1: [0, 0, 0, 0.7]})
    guided = _run(tmp_path, "g", "example2", "uniform", {0: [0.7], 1: [0, 0.7]},
                  guidance={"shaping": 1.0, "grid": [40, 40, 24]})
    assert variant_of(json.loads((guided / "config.json").read_text())) == "shaping=1"
    table = format_table(group_times([(base, "reproduction"), (guided, "guided")]))
    lines = [l for l in table.splitlines() if l.startswith("| example2")]
    assert "reproduction: unguided" in lines[0] and "guided: shaping=1" in lines[1]
    assert lines[1].rstrip().endswith("| 0.38× |")        # 37,500 / 100,000


def test_script_reads_the_committed_records():
    out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "time_to_success.py")],
                         capture_output=True, text=True, check=True, cwd=ROOT).stdout
    assert "| example1 | uniform | reproduction: unguided |" in out
    assert "| example5_patrol |" in out


@pytest.mark.parametrize("guidance, label", [
    ({"explore": 0.5, "explore_steps": 200000}, "explore=0.5→0/200,000"),
    ({"explore": 0.5}, "explore=0.5"),
    ({"explore": 200000, "explore_steps": 0}, "controller always"),
    ({"explore": 200000, "explore_steps": 1, "shaping": 1.0}, "shaping=1"),
    ({"demo_steps": 20000, "demo_share": 0.25, "bc_steps": 2000, "bc_weight": 0.5},
     "demos=20,000@0.25+bc2,000+qfilter0.5"),
    ({}, "unguided")])
def test_variant_labels_say_what_acted(guidance, label):
    exp = {"reward": {}, **({"guidance": guidance} if guidance else {})}
    assert variant_of({"experiment": exp}) == label
