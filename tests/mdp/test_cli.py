"""``ltlcert mdp pmax`` / ``ltlcert mdp discounted`` on DRN files."""

import json

import numpy as np

from ltlcert.cli import main
from ltlcert.mdp import pmax, random_mdp, solve_discounted, write_drn


def model_file(tmp_path):
    mdp = random_mdp(40, aps=("a", "b"), rewards=("r",), absorbing=0.2, seed=4)
    write_drn(mdp, tmp_path / "m.drn")
    return mdp, str(tmp_path / "m.drn")


def test_pmax_json(tmp_path, capsys):
    mdp, path = model_file(tmp_path)
    assert main(["mdp", "pmax", path, "--ltl", "F(a & F b)", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["states"] == 40 and len(out["values"]) == 40
    np.testing.assert_allclose(out["values"], pmax(mdp, "F(a & F b)").values, atol=1e-12)
    assert out["initial_value"] == out["values"][0] and out["error_bound"] <= 1e-6


def test_discounted_json_every_method(tmp_path, capsys):
    mdp, path = model_file(tmp_path)
    exact = solve_discounted(mdp, "r", 0.9, method="pi").values
    for method in ("vi", "pi", "lp"):
        assert main(["mdp", "discounted", path, "--reward", "r", "--gamma", "0.9",
                     "--method", method, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)        # nothing else on stdout
        np.testing.assert_allclose(out["values"], exact, rtol=1e-8)
        assert out["method"] == method and out["error_bound"] <= 1e-7


def test_text_output(tmp_path, capsys):
    _, path = model_file(tmp_path)
    assert main(["mdp", "discounted", path, "--reward", "r", "--gamma", "0.5"]) == 0
    assert "value of initial state 0" in capsys.readouterr().out


def test_errors_are_one_line_exit_2(tmp_path, capsys):
    _, path = model_file(tmp_path)
    bad = tmp_path / "bad.drn"
    bad.write_text("@type: MDP\n@nr_states\n1\n@model\nstate 0\n\taction 0\n\t\t0 : 0.5\n")
    cases = [
        (["mdp", "discounted", path, "--reward", "r", "--gamma", "1"], "gamma must lie in"),
        (["mdp", "discounted", path, "--reward", "x", "--gamma", ".5"], "unknown reward model"),
        (["mdp", "pmax", path, "--ltl", "F goal"], "label 'goal'"),
        (["mdp", "pmax", str(bad), "--ltl", "F a"], "bad.drn, line 6: the probabilities"),
    ]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_bad_file_and_tol_are_one_line_errors(tmp_path, capsys):
    _, path = model_file(tmp_path)
    bom = tmp_path / "bom.drn"
    bom.write_bytes(b"\xff\xfe" + open(path, "rb").read())
    cases = [
        (["mdp", "pmax", str(bom), "--ltl", "F a"], "bom.drn: not a UTF-8 text file"),
        (["mdp", "discounted", path, "--reward", "r", "--gamma", ".5", "--tol", "nan"],
         "tol must be a finite positive number, got nan"),
    ]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and "Traceback" not in err
