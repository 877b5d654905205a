"""Every JSON output carries ``"schema": "ltlcert.<kind>/<version>"`` from one helper
(issue 15 item 8; docs/schemas.md lists them), has a JSON Schema in docs/schemas/, and every
committed JSON file matches the schema of its kind (issue 28 item 8)."""

import json
import re
import subprocess
from fnmatch import fnmatch
from pathlib import Path

import jsonschema
import pytest

from ltlcert.cli import main
from ltlcert.outputs import SCHEMA_DIR, SCHEMAS, with_schema

ROOT = Path(__file__).resolve().parents[1]
SCHEMA_ID = "https://github.com/ltlcert/ltlcert/docs/schemas/{}.schema.json"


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
def test_cli_json_outputs_carry_their_schema(kind, argv, tmp_path, capsys, schema_check):
    argv = [_tiny_drn(tmp_path) if a == "DRN" else a for a in argv]
    assert main(argv) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["schema"] == f"ltlcert.{kind}/{SCHEMAS[kind]}"
    assert schema_check(data) == kind


def test_every_kind_has_a_json_schema():
    files = {p.name.removesuffix(".schema.json") for p in (ROOT / SCHEMA_DIR).glob("*.json")}
    assert files == set(SCHEMAS)
    for kind, version in SCHEMAS.items():
        schema = json.loads((ROOT / SCHEMA_DIR / f"{kind}.schema.json").read_text())
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["$id"] == SCHEMA_ID.format(kind)
        assert schema["properties"]["schema"] == {"const": f"ltlcert.{kind}/{version}"}
        assert "schema" in schema["required"]


# -- the committed JSON files ------------------------------------------------------------------
#: Files written before the "schema" field existed: their kind, from the name (first match).
LEGACY = [("*/runs/*/config.json", "run_config"), ("*/run_configs/*.json", "run_config"),
          ("*_config.json", "run_config"), ("*/certify.json", "certificate"),
          ("*/summary.json", "summary"), ("*/run.json", "reproduce_run"),
          ("*/audit_*.json", "audit"), ("*_eval30.json", "evaluation"),
          ("*_eval1000.json", "evaluation"), ("proofs/counterexamples/ce*.json",
                                              "counterexample")]
#: Not outputs (docs/schemas.md): a reproduction's internal job state, the schemas themselves.
NOT_OUTPUTS = ["*/jobs/*/result.json", "*/jobs/*/done.json", f"{SCHEMA_DIR}/*.schema.json"]
#: Measurements of experiments/scripts/, no ltlcert output: listed, so that no other goes
#: unchecked.
SCRIPT_MEASUREMENTS = {
    "experiments/results/rewards/action_gaps.json": "action_gaps.py",
    "experiments/results/patrol/trap/patrol_returns.json": "patrol_returns.py",
    "experiments/results/patrol/trap/crossval_time_scale.json": "crossval_time_scale.py",
    "experiments/results/episode-rules/lure_without_on_regress_1M_s0-2.json":
        "a list of evaluations (experiments/results/episode-rules/README.md)",
}
#: Kinds that no command writes to a file (printed by --json only): tests/test_json_outputs.py
#: and the test above validate them.
PRINTED_ONLY = {"abstraction", "mdp_values", "automaton", "crossval", "certificate_check",
                "train_result", "plot", "demo", "reproduce_result"}


def _committed_json() -> list[str]:
    """The repository's JSON files: ``git ls-files`` in a checkout, else every file."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "*.json"], cwd=ROOT, check=True,
                             capture_output=True).stdout.decode()
        files = [f for f in out.split("\0") if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
    return files or [str(p.relative_to(ROOT)) for p in ROOT.rglob("*.json")
                     if ".venv" not in p.parts and "runs" != p.relative_to(ROOT).parts[0]]


def _kind_of(path: str, data) -> tuple[str | None, bool]:
    """(kind, legacy) of a committed file; kind None: not an output of ltlcert."""
    if any(fnmatch(path, pat) for pat in NOT_OUTPUTS) or path in SCRIPT_MEASUREMENTS:
        return None, False
    if isinstance(data, dict) and "schema" in data:
        return data["schema"].removeprefix("ltlcert.").split("/")[0], False
    kind = next((k for pat, k in LEGACY if fnmatch(path, pat)), None)
    assert kind is not None, (f"{path}: a JSON file without a \"schema\" field and of no "
                              f"known kind; write it with ltlcert.outputs.with_schema")
    return kind, True


@pytest.fixture(scope="module")
def committed():
    by_kind: dict[str, list[tuple[str, object, bool]]] = {}
    for path in _committed_json():
        data = json.loads((ROOT / path).read_text(encoding="utf-8"))
        kind, legacy = _kind_of(path, data)
        if kind is not None:
            assert kind in SCHEMAS, f"{path}: unknown kind {kind!r}"
            by_kind.setdefault(kind, []).append((path, data, legacy))
    return by_kind


@pytest.mark.parametrize("kind", sorted(SCHEMAS))
def test_committed_json_files_match_the_schema_of_their_kind(kind, committed, schema_check):
    files = committed.get(kind, [])
    if kind in PRINTED_ONLY:
        assert not files, f"{kind} is written to files now: drop it from PRINTED_ONLY"
        return
    assert files, f"no committed file of kind {kind}"
    bad = []
    for path, data, legacy in files:
        try:
            schema_check(data, kind if legacy else None)
        except jsonschema.ValidationError as e:
            bad.append(f"{path}: {'/'.join(map(str, e.absolute_path))}: {e.message[:200]}")
    assert not bad, "\n".join(bad[:20])


def test_the_committed_certificates_and_run_configs_are_all_checked(committed):
    """The kinds with many committed files: every one of them is found."""
    assert len(committed["certificate"]) >= 100 and len(committed["run_config"]) >= 70
    assert any(legacy for _, _, legacy in committed["certificate"])


def test_audit_file_has_its_schema(tmp_path, capsys):
    assert main(["audit", "--example", "lure", "--gammas", "0.9", "--rg", "10",
                 "--out-dir", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "audit_lure.json").read_text())["schema"] == \
        "ltlcert.audit/1"
    out = capsys.readouterr().out
    assert "{" not in out and "r_g  proof: γ* ≤" in out    # a table, not a Python dict


def test_a_schema_rejects_a_broken_output(schema_check):
    summary = json.loads((ROOT / "experiments/results/summary.json").read_text())
    schema_check(summary)
    stem = next(k for k in summary if k != "schema")
    broken = json.loads(json.dumps(summary))
    broken[stem]["uniform"]["success_mean"] = 1.5
    with pytest.raises(jsonschema.ValidationError, match="1.5 is greater than the maximum"):
        schema_check(broken)
    # another version of the kind is not this schema's (the kind is read from the field)
    with pytest.raises(jsonschema.ValidationError, match="'ltlcert.summary/1' was expected"):
        schema_check({**summary, "schema": "ltlcert.summary/2"}, "summary")
