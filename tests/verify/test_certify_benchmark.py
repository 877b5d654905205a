"""benchmarks/certify.py's anchor (issue 27 item 6) runs and scores every engine against the
true region of the heading network (the script must not rot; its figures are in
docs/certification-regions.md)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_the_anchor_scores_every_engine_against_the_true_region(capsys):
    spec = importlib.util.spec_from_file_location("certify_bench",
                                                  ROOT / "benchmarks" / "certify.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rows = mod.anchor(budget=2.0, samples=1000, grid=(4, 4, 8), horizon=80)
    assert [r["engine"] for r in rows] == ["boxes", "zonotopes", "regions"]
    true = rows[0]["true"]
    assert 0.5 * 1000 < true < 1000          # most of the box, not all, succeeds
    for r in rows:
        assert r["true"] == true and r["violations"] == 0    # certified ⊆ true
        assert 0.0 <= r["ratio"] <= 1.0 and r["seconds"] > 0
    mod.print_anchor(rows, 2.0, 1000)
    out = capsys.readouterr().out.splitlines()
    assert out[-5].startswith("| engine |") and all(r.startswith("| ") for r in out[-3:])
