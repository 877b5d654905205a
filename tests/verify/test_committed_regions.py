"""The committed region certificate (experiments/results/certify/regions/) is re-verified by
the standalone checker: every set re-proved without the search, sampled states simulated."""

from pathlib import Path

from ltlcert.verify.check import check_certificate_file

ROOT = Path(__file__).resolve().parents[2]
CERT = ROOT / "experiments/results/certify/regions/example1-uniform-s1-2-66373200-m1/certify.json"


def test_the_committed_region_certificate_is_verified(monkeypatch):
    monkeypatch.chdir(ROOT)                 # the file names its run relative to the repository
    res = check_certificate_file(CERT, samples=5000, seed=4)
    assert res["accepted"], res["rejected"]
    assert res["sets"] == res["verified"] == 184
    assert res["samples"] == 5000 and res["violations"] == 0
