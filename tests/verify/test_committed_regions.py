"""The committed region certificates (experiments/results/certify/regions/*/certify.json, one
per paper config's best policy; experiments/results/certify/smoothness/*/certify.json, one per
seed of example 1 trained without and with the CAPS term) are re-verified by the standalone
checker in CI: every set re-proved without the search, sampled states simulated, zero
violations; and the committed tables are what the certificates say."""

from pathlib import Path

import pytest


ROOT = Path(__file__).resolve().parents[2]
REGIONS = ROOT / "experiments/results/certify/regions"
SMOOTHNESS = ROOT / "experiments/results/certify/smoothness"
CERTS = sorted(REGIONS.glob("*/certify.json"))
SMOOTH_CERTS = sorted(SMOOTHNESS.glob("*/certify.json"))
#: The paper configs: each must have its best policy's region certificate committed.
PAPER = ("example1", "example2", "example3_case1", "example3_case2")


def test_every_paper_config_has_a_committed_region_certificate():
    names = [c.parent.name for c in CERTS]
    for stem in PAPER:
        assert any(n.startswith(stem + "-") for n in names), f"no region certificate of {stem}"


def test_every_seed_of_the_smoothness_comparison_has_a_region_certificate():
    """Issue 27 item 3 measures the term on 6 seeds: a certificate per member of each
    variant's committed example 1 runs, and no certificate of anything else."""
    import json

    expected = set()
    for variant in ("qbc", "smooth"):
        runs = sorted((ROOT / "experiments/results/guided" / variant / "archive/runs")
                      .glob("example1-uniform-*"))
        for run in runs:
            n = json.loads((run / "config.json").read_text())["n_seeds"]
            expected |= {f"guided-{variant}-{run.name}-m{k}" for k in range(n)}
    assert len(expected) >= 12
    assert {c.parent.name for c in SMOOTH_CERTS} == expected


@pytest.mark.parametrize("cert", CERTS + SMOOTH_CERTS,
                         ids=lambda c: f"{c.parent.parent.name}/{c.parent.name}")
def test_a_committed_region_certificate_is_verified(cert, monkeypatch, capsys):
    import json

    from ltlcert.cli import main

    monkeypatch.chdir(ROOT)                 # the file names its run relative to the repository
    n_sets = len(json.loads(cert.read_text())["regions"]["sets"])
    code = main(["check-certificate", str(cert.relative_to(ROOT)), "--samples",
                 "2000" if n_sets else "0", "--seed", "4", "--json"])
    res = json.loads(capsys.readouterr().out)
    assert code == 0 and res["accepted"], res["rejected"]
    assert res["sets"] == res["verified"] == n_sets
    assert res["violations"] == 0


@pytest.mark.parametrize("script, folder", [("regions_table", REGIONS),
                                            ("smoothness_table", SMOOTHNESS)])
def test_the_committed_table_is_what_the_certificates_say(script, folder):
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        script, ROOT / "experiments/scripts" / f"{script}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert (folder / "table.md").read_text() == mod.markdown(mod.rows()), (
        f"run `python experiments/scripts/{script}.py` and commit table.md")


def test_the_readme_bound_on_certified_volume_holds_for_every_committed_certificate():
    """The README's "≤ 2.3% of any state's volume" is the largest certified share of the
    satisfiable volume over every committed region certificate, rounded up."""
    import json
    import math

    shares = [v["certified_of_satisfiable"] for c in CERTS + SMOOTH_CERTS
              for v in json.loads(c.read_text())["regions"]["volumes"]
              if v["certified_of_satisfiable"] is not None]
    bound = math.ceil(1000 * max(shares)) / 10
    assert f"certify ≤ {bound}% of any state's volume" in (ROOT / "README.md").read_text()
