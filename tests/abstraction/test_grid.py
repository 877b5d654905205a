"""Grid abstraction: structure, determinism, and Pmax equal to Storm's on its DRN export."""

import time

import numpy as np
import pytest

from ltlcert.abstraction.grid import Grid, abstract_car, parse_grid
from ltlcert.config import build_task, load_config
from ltlcert.envs.car import car_step
from ltlcert.errors import ConfigError


@pytest.fixture(scope="module")
def task1():
    return build_task(load_config("experiments/example1.toml"))


def test_structure_and_labels(task1):
    g = Grid(6, 5, 4)
    ab = abstract_car(task1.workspace, task1.ldba.aps, g, samples=4, hold=2)
    assert ab.mdp.n_states == 6 * 5 * 4 and ab.mdp.n_choices == 6 * 5 * 4 * 7
    assert (g.cell_of(ab.centres) == np.arange(g.n_cells)).all()
    sums = np.asarray(ab.mdp.transitions.sum(axis=1)).ravel()
    assert np.allclose(sums, 1.0)
    # probabilities are multiples of 1/K (empirical frequencies of K samples)
    assert np.allclose(ab.mdp.transitions.data * 4, np.round(ab.mdp.transitions.data * 4))
    want = task1.workspace.letters(ab.centres[:, :2], task1.ldba.aps)
    got = ab.mdp.label_letters(task1.ldba.aps)
    assert (want == got).all()
    # the stop action (last) keeps every sample in its cell
    stop = ab.mdp.transitions[np.arange(g.n_cells) * 7 + 6]
    assert (stop.indices == np.arange(g.n_cells)).all()


def test_successors_match_simulation(task1):
    g = Grid(10, 10, 8)
    ab = abstract_car(task1.workspace, task1.ldba.aps, g, samples=1, hold=3, seed=3)
    # with K = 1 each row is the cell of one simulated sample: recompute one by hand
    from ltlcert.abstraction.grid import _sample_offsets
    off = (_sample_offsets(1, 3) - 0.5) * g.steps
    cell, a = 437, 1
    x = ab.centres[cell][None] + off
    for _ in range(3):
        x = car_step(x, ab.actions[a][None], bounds=task1.workspace.bounds)
    row = ab.mdp.transitions[cell * 7 + a]
    assert row.indices.tolist() == g.cell_of(x).tolist()


def test_deterministic_and_bad_input(task1):
    g = Grid(5, 5, 3)
    a1 = abstract_car(task1.workspace, task1.ldba.aps, g, samples=3, seed=1)
    a2 = abstract_car(task1.workspace, task1.ldba.aps, g, samples=3, seed=1)
    assert (a1.mdp.transitions != a2.mdp.transitions).nnz == 0
    assert parse_grid("4x5x6") == Grid(4, 5, 6)
    with pytest.raises(ConfigError, match="NXxNYxNT"):
        parse_grid("4x5")
    with pytest.raises(ConfigError, match="grid.nt"):
        Grid(3, 3, 0)


@pytest.mark.parametrize("example,formula", [
    ("example1", "F(a & F b)"),
    ("example3_case1", "F(a & F d) | F(b & (!c U d))"),
])
def test_pmax_equals_storm_on_drn(tmp_path, example, formula):
    import stormpy

    from ltlcert.mdp.checking import pmax
    from ltlcert.mdp.drn import write_drn
    from ltlcert.mdp.storm import storm_formula

    task = build_task(load_config(f"experiments/{example}.toml"))
    ab = abstract_car(task.workspace, task.ldba.aps, Grid(10, 10, 4), samples=4, hold=3)
    path = tmp_path / "abs.drn"
    write_drn(ab.mdp, path)
    model = stormpy.build_model_from_drn(str(path))
    assert model.nr_states == ab.mdp.n_states
    prop = stormpy.parse_properties(f"Pmax=? [ {storm_formula(formula)} ]")[0]
    storm = np.array(stormpy.model_checking(model, prop).get_value_vector())
    ours = pmax(ab.mdp, task.ldba).values
    assert 0 < ours.min() <= ours.max() <= 1
    assert np.abs(ours - storm).max() < 1e-6


def test_paper_grid_under_a_minute(task1):
    t = time.perf_counter()
    ab = abstract_car(task1.workspace, task1.ldba.aps, Grid(40, 40, 24))
    assert time.perf_counter() - t < 60
    assert ab.mdp.n_states == 38400


@pytest.mark.parametrize("seed", [-1, 2 ** 63, 1.5])
def test_bad_seed_is_a_config_error(task1, seed):
    with pytest.raises(ConfigError, match=r"seed must be an integer with 0 ≤ seed < 2\*\*63"):
        abstract_car(task1.workspace, task1.ldba.aps, Grid(2, 2, 2), samples=1, seed=seed)
