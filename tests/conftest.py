"""Shared pytest configuration: hypothesis profiles sized for CI (2 cores, < 10 minutes), and
the JSON Schema check of the outputs."""

import os

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    derandomize=False,
    print_blob=True,
)
settings.register_profile("dev", deadline=None, max_examples=50)
settings.load_profile(os.environ.get("LTLCERT_HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="module")
def schema_check():
    """``schema_check(data)``: validate a JSON output against the JSON Schema of the kind its
    ``"schema"`` field names (docs/schemas/<kind>.schema.json; ``kind=`` for a file written
    before the field existed); returns the kind. Raises jsonschema's ValidationError."""
    import json
    from pathlib import Path

    import jsonschema
    from referencing import Registry, Resource

    from ltlcert.outputs import SCHEMA_DIR, SCHEMAS

    root = Path(__file__).resolve().parents[1] / SCHEMA_DIR
    schemas = {kind: json.loads((root / f"{kind}.schema.json").read_text(encoding="utf-8"))
               for kind in SCHEMAS}
    registry = Registry().with_resources(
        (s["$id"], Resource.from_contents(s)) for s in schemas.values())
    validators = {k: jsonschema.Draft202012Validator(s, registry=registry)
                  for k, s in schemas.items()}

    def check(data, kind=None):
        if kind is None:
            kind = data["schema"].removeprefix("ltlcert.").split("/")[0]
        else:
            data = {"schema": f"ltlcert.{kind}/{SCHEMAS[kind]}", **data}
        validators[kind].validate(data)
        return kind

    return check


@pytest.fixture(scope="module")
def tiny_run_dir(tmp_path_factory):
    """A run directory of a tiny trained policy (60 steps, an (8, 8) actor, horizon 10)."""
    from ltlcert.config import config_from_dict
    from ltlcert.rl.train import train

    cfg = config_from_dict({
        "name": "tiny", "task": {"formula": "F(a & F b)"},
        "workspace": {"bounds": [-5, 5, -5, 5],
                      "regions": {"a": [-3.5, -2, -3.5, -2], "b": [2, 3.5, 2, 3.5]}},
        "episode": {"max_steps": 20}, "evaluation": {"horizon": 10},
        "ddpg": {"hidden": [8, 8], "learning_starts": 20, "batch_size": 8}})
    out = tmp_path_factory.mktemp("tiny") / "run"
    train(cfg, "fixed", 60, 0, out)
    return out

