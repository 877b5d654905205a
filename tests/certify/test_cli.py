"""The abstract / audit commands end to end (crossval is exercised by the reproduce job)."""

import json

from ltlcert.cli import main


def test_audit_example_json(capsys):
    assert main(["audit", "--example", "detour", "--gammas", "0.5,0.9", "--rg", "10",
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    fails = {r["gamma"]: r["fail_initial"] for r in res["sweep"]}
    assert fails[0.5] > 0 and fails[0.9] == 0
    assert res["gamma_star_empirical"] == {"10.0": 0.9}


def test_abstract_writes_drn(tmp_path, capsys):
    out = tmp_path / "a.drn"
    assert main(["abstract", "experiments/example1.toml", "--grid", "6x6x4", "--out", str(out),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["states"] == 144 and out.read_text().startswith("// Exported by ltlcert")


def test_bad_arguments_give_one_line_errors(capsys):
    assert main(["audit"]) == 2
    assert "needs CONFIG or --example" in capsys.readouterr().err
    assert main(["abstract", "experiments/example1.toml", "--grid", "6x6"]) == 2
    assert "NXxNYxNT" in capsys.readouterr().err
    assert main(["audit", "--example", "lure", "--gammas", "0.9,x"]) == 2
    assert "--gammas" in capsys.readouterr().err


def _one_line_error(capsys, message):
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_empty_lists_and_config_with_example_are_refused(capsys):
    cases = [
        (["audit", "--example", "lure", "--gammas", ""], "--gammas must list at least one"),
        (["audit", "--example", "lure", "--rg", ""], "--rg must list at least one"),
        (["audit", "experiments/example1.toml", "--rg", " , "], "--rg must list at least one"),
        (["audit", "experiments/example1.toml", "--example", "lure"],
         "give CONFIG or --example, not both"),
    ]
    for argv, message in cases:
        assert main(argv) == 2
        _one_line_error(capsys, message)


def test_abstract_bad_seed_and_out_are_one_line_errors(tmp_path, capsys):
    (tmp_path / "d").mkdir()
    cases = [
        (["--seed", "-1"], "seed must be an integer with 0 ≤ seed < 2**63, got -1"),
        (["--out", str(tmp_path / "nodir" / "x.drn")], "nodir' does not exist"),
        (["--out", str(tmp_path / "d")], "d: is a directory"),
    ]
    for extra, message in cases:
        assert main(["abstract", "experiments/example1.toml", "--grid", "2x2x2",
                     "--samples", "1", *extra]) == 2
        _one_line_error(capsys, message)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["d"]     # no stray temp file


def _has_run_metadata(data):
    assert set(data["versions"]) >= {"python", "numpy", "ltlcert"}
    assert "git_commit" in data and "platform" in data


def test_audit_json_records_versions_commit_and_full_config(tmp_path, capsys):
    assert main(["audit", "experiments/example1.toml", "--grid", "4x4x2", "--samples", "1",
                 "--gammas", "0.9", "--rg", "10", "--out-dir", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "audit_example1.json").read_text())
    _has_run_metadata(data)
    exp = data["experiment"]
    assert {"dt", "integrator"} <= set(exp["dynamics"]) and {"r_n", "r_d"} <= set(exp["reward"])
    assert main(["audit", "--example", "detour", "--gammas", "0.9", "--rg", "10",
                 "--out-dir", str(tmp_path)]) == 0
    _has_run_metadata(json.loads((tmp_path / "audit_detour.json").read_text()))
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
