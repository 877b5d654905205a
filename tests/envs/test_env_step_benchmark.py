"""benchmarks/env_step.py runs and reports a rate for both sides (its figures are in the
README; the script must not rot)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_env_step_benchmark_prints_both_rates_and_their_ratio(capsys):
    spec = importlib.util.spec_from_file_location("env_step", ROOT / "benchmarks" / "env_step.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(["--config", str(ROOT / "experiments" / "example1.toml"), "--sizes", "1", "3",
              "--seconds", "0.05"])
    rows = [line.split() for line in capsys.readouterr().out.splitlines()[2:]]
    assert [r[0] for r in rows] == ["1", "3"]
    for _, fast, slow, ratio in rows:
        assert float(fast.replace(",", "")) > 0 and float(slow.replace(",", "")) > 0
        assert ratio.endswith("×")
