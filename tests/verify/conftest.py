"""Fixtures shared by the certification tests."""

import pytest

from ltlcert.cli import main


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A tiny trained run of example 1 (300 steps, an (8, 8) actor)."""
    run = tmp_path_factory.mktemp("certify") / "run"
    assert main(["train", "experiments/example1.toml", "--method", "uniform", "--steps", "300",
                 "--seed", "3", "--out", str(run), "--no-progress",
                 "--set", "ddpg.hidden=[8,8]", "--set", "ddpg.learning_starts=100",
                 "--set", "ddpg.batch_size=16", "--set", "evaluation.n_initial=6"]) == 0
    return run
