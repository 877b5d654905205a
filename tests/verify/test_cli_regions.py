"""``ltlcert certify --engine regions`` and ``ltlcert check-certificate`` end to end on a
tiny trained run (issue 27 item 2): the certificate lists its sets and matches its
JSON Schema, the checker accepts it and rejects it tampered."""

import json
from pathlib import Path

import jsonschema
import pytest

from ltlcert.cli import main

SCHEMA = Path(__file__).resolve().parents[2] / "docs" / "schemas" / "certificate.schema.json"


@pytest.fixture(scope="module")
def certificate(tiny_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("regions_out")
    assert main(["certify", str(tiny_run), "--engine", "regions", "--grid", "20x20x4",
                 "--horizon", "30", "--n-tight", "20", "--budget", "120", "--samples", "3000",
                 "--arithmetic", "float64", "--out-dir", str(out)]) == 0
    return out / "certify.json"


def test_the_certificate_lists_its_sets_and_matches_its_schema(certificate):
    data = json.loads(certificate.read_text())
    jsonschema.validate(data, json.loads(SCHEMA.read_text()))
    reg = data["regions"]
    # the tiles inside b in q1 enter the accepting sink at the first step
    assert any(s["q"] == 1 and s["steps"] == 1 for s in reg["sets"])
    assert reg["check"]["samples"] == 3000 and reg["check"]["violations"] == 0
    assert {r["q"] for r in reg["volumes"]} == {0, 1}
    assert (certificate.parent / "regions.png").exists()


def test_check_certificate_accepts_it_and_rejects_it_tampered(certificate, tmp_path, capsys):
    capsys.readouterr()
    assert main(["check-certificate", str(certificate), "--samples", "2000"]) == 0
    assert "certificate verified" in capsys.readouterr().out
    data = json.loads(certificate.read_text())
    i = next(k for k, s in enumerate(data["regions"]["sets"]) if s["steps"] == 1)
    data["regions"]["sets"][i]["hi"][0] = 5.0       # stretched far outside b
    data["regions"]["sets"][i]["lo"][0] = -5.0
    bad = tmp_path / "certify.json"
    bad.write_text(json.dumps(data))
    assert main(["check-certificate", str(bad), "--samples", "200"]) == 1
    assert "certificate rejected" in capsys.readouterr().out


def test_check_certificate_names_a_file_that_is_not_one(tmp_path, capsys):
    p = tmp_path / "x.json"
    p.write_text('{"schema": "ltlcert.evaluation/1"}')
    assert main(["check-certificate", str(p)]) == 2
    err = capsys.readouterr().err
    assert "not an ltlcert.certificate/1 file" in err and len(err.strip().splitlines()) == 1


#: How far past --budget the command may end: the work between two looks at the clock (a
#: simulation step, a chunk of propagation, the figures beyond the measured reserve).
TOLERANCE = 3.0


@pytest.mark.parametrize("engine", ["regions", "zonotopes", "abstraction"])
def test_the_budget_caps_the_whole_command(tiny_run, tmp_path, engine):
    """Issue 27 item 5: --budget is the command's wall time, writing included; a region
    certificate cut by it still holds what it proved (the checker accepts it)."""
    import time

    from ltlcert.verify.certificate import figure_seconds

    # the command keeps ~32 figure units for its figures (measured at its start): a budget
    # that leaves ~25 s to the rest whatever the machine's load (the evaluation starts and
    # the abstraction are a few seconds of it; each engine's search is cut by the rest)
    budget = round(25.0 + 40.0 * figure_seconds())
    t = time.perf_counter()
    # the abstraction engine's first round on the finer grid outlasts the budget
    grid = "60x60x24" if engine == "abstraction" else "20x20x8"
    assert main(["certify", str(tiny_run), "--engine", engine, "--grid", grid,
                 "--horizon", "30", "--n-tight", "20", "--budget", str(budget),
                 "--samples", "500", "--arithmetic", "float64",
                 "--out-dir", str(tmp_path)]) == 0
    wall = time.perf_counter() - t
    assert wall <= budget + TOLERANCE, wall
    data = json.loads((tmp_path / "certify.json").read_text())
    assert data["settings"]["seconds"] < budget
    if engine == "regions" and data["regions"]["sets"]:
        assert main(["check-certificate", str(tmp_path / "certify.json"),
                     "--samples", "200"]) == 0


def test_a_budget_below_the_evaluation_starts_gives_the_search_nothing(tiny_run, tmp_path):
    """The evaluation starts are always simulated; a budget below them leaves no tile
    simulated, no satisfiable set and no regions.png, and the certificate is still written."""
    assert main(["certify", str(tiny_run), "--engine", "regions", "--budget", "0",
                 "--horizon", "30", "--n-tight", "20", "--out-dir", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "certify.json").read_text())
    s = data["regions"], data["settings"]
    assert s[1]["pairs_not_simulated"] == s[1]["pairs"] and s[1]["pairs_tried"] == 0
    assert s[0]["sets"] == [] and not s[0]["satisfiable"]["computed"]
    assert (tmp_path / "certify.png").exists() and not (tmp_path / "regions.png").exists()
