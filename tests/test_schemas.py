"""Every JSON output carries ``"schema": "ltlcert.<kind>/<version>"`` from one helper
(issue 15 item 8; docs/schemas.md lists them)."""

import json
import re
from pathlib import Path

import pytest

from ltlcert.cli import main
from ltlcert.outputs import SCHEMAS, with_schema

ROOT = Path(__file__).resolve().parents[1]


def test_with_schema_puts_the_versioned_kind_first():
    out = with_schema("evaluation", {"a": 1, "schema": "old"})
    assert list(out) == ["schema", "a"] and out["schema"] == "ltlcert.evaluation/1"
    with pytest.raises(KeyError, match="unknown JSON output kind 'evaluaton'"):
        with_schema("evaluaton", {})


def test_every_kind_is_documented():
    doc = (ROOT / "docs" / "schemas.md").read_text()
    documented = set(re.findall(r"^## `ltlcert\.(\w+)/(\d+)`", doc, re.M))
    assert documented == {(k, str(v)) for k, v in SCHEMAS.items()}


def _tiny_drn(tmp_path):
    from ltlcert.mdp import random_mdp, write_drn

    write_drn(random_mdp(12, aps=("a",), rewards=("r",), seed=0), tmp_path / "m.drn")
    return str(tmp_path / "m.drn")


@pytest.mark.parametrize("kind, argv", [
    ("automaton", ["translate", "F(a & F b)", "--format", "json"]),
    ("audit", ["audit", "--example", "lure", "--gammas", "0.9", "--rg", "10", "--json"]),
    ("abstraction", ["abstract", "experiments/example1.toml", "--grid", "4x4x4",
                     "--samples", "1", "--json"]),
    ("mdp_values", ["mdp", "pmax", "DRN", "--ltl", "F a", "--json"]),
    ("mdp_values", ["mdp", "discounted", "DRN", "--reward", "r", "--gamma", "0.9", "--json"]),
])
def test_cli_json_outputs_carry_their_schema(kind, argv, tmp_path, capsys):
    argv = [_tiny_drn(tmp_path) if a == "DRN" else a for a in argv]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["schema"] == f"ltlcert.{kind}/{SCHEMAS[kind]}"


def test_audit_file_has_its_schema(tmp_path, capsys):
    assert main(["audit", "--example", "lure", "--gammas", "0.9", "--rg", "10",
                 "--out-dir", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "audit_lure.json").read_text())["schema"] == \
        "ltlcert.audit/1"
    out = capsys.readouterr().out
    assert "{" not in out and "r_g  proof: γ* ≤" in out    # a table, not a Python dict
