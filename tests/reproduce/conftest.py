"""Shared helpers of the reproduction tests."""

import importlib.util
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).parents[2] / "experiments" / "scripts"


@pytest.fixture
def script():
    """``script("pool_seeds")``: a module of ``experiments/scripts/`` (not a package)."""
    def load(name: str):
        spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod
    return load
