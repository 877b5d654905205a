"""End-to-end witnesses of ``ltlcert.verify`` (issue 13, item 4): a hand-written controller
certifies its obvious region, a policy that never moves certifies nothing, an injected
unsound bound is caught by the simulation check, and the fixed points on small graphs."""

import numpy as np
import pytest
import torch

from ltlcert.envs.task import make_task
from ltlcert.envs.workspace import Workspace
from ltlcert.errors import SoundnessError
from ltlcert.rl.networks import BatchedMLP
from ltlcert.verify.certificate import check_starts
from ltlcert.verify.controllers import HeadingController, PolicyController, simulate
from ltlcert.verify.fixpoint import bounded_attractor, buchi
from ltlcert.verify.refine import certify_controller


@pytest.fixture(scope="module")
def strip_task():
    """F a with a tall strip a on the east side: driving east reaches it."""
    ws = Workspace((-5, 5, -5, 5), {"a": (2.0, 4.5, -4.5, 4.5)})
    return make_task("F a", ws)


@pytest.fixture(scope="module")
def east(strip_task):
    ctrl = HeadingController({0: 0.0})
    cert = certify_controller(ctrl, strip_task, grid=(20, 20, 16), hold=20, horizon=200,
                              budget=float("inf"), max_rounds=1)
    return ctrl, cert


def test_heading_controller_certifies_its_obvious_region(strip_task, east):
    ctrl, cert = east
    rng = np.random.default_rng(0)
    # heading within ±0.3 of east, |y| ≤ 3.5, west of a: the car drives straight into a
    pts = np.column_stack([rng.uniform(-4.5, 1.5, 400), rng.uniform(-3.5, 3.5, 400),
                           rng.uniform(-0.3, 0.3, 400)])
    covered = cert.covers(pts)
    assert covered.mean() > 0.9
    assert simulate(ctrl, strip_task, pts[covered], 200).all()
    assert cert.coverage()["certified"] > 0.4
    assert cert.history[1]["certified"] > cert.history[0]["certified"]   # refinement pays


def test_certified_starts_succeed_and_the_check_passes(strip_task, east):
    from ltlcert.envs import initial_states

    ctrl, cert = east
    sets = {"eval300": initial_states(strip_task.workspace, 300, 1)}
    out = check_starts(cert, ctrl, strip_task, sets, 200)
    assert out["eval300"]["certified"] > 50


def test_never_moving_policy_certifies_nothing(strip_task):
    actor = BatchedMLP(1, 4 + 2 + 1, 2, (8,), "tanh")     # all-zero weights: a = tanh(0) = 0
    ctrl = PolicyController(actor, strip_task.ldba.n_states, strip_task.ldba.n_acc)
    cert = certify_controller(ctrl, strip_task, grid=(10, 10, 8), hold=10, horizon=200,
                              budget=0.0)
    assert cert.coverage()["certified"] == 0.0
    assert not cert.covers(np.array([[-4.0, 0.0, 0.0], [1.9, 0.0, 0.0]])).any()


def test_injected_unsound_certificate_fails_loudly(strip_task, east):
    """Certify the east-driving controller, then check the certificate against a car that
    never moves: the simulation check must raise, naming a start."""
    _, cert = east

    class Still(HeadingController):
        def actions(self, obs, states, q, v):
            return np.zeros((len(states), 2))

    sets = {"eval30": np.array([[-4.0, 0.0, 0.0], [-3.0, 1.0, 0.1]])}
    with pytest.raises(SoundnessError, match="certified start"):
        check_starts(cert, Still({0: 0.0}), strip_task, sets, 200)


def test_bounded_attractor_and_transient_sets():
    # 0 → 1 → 2 (accepts); 3 ↔ 4 cycle; 5 → 5 self-loop with progress
    ptr = np.array([0, 1, 2, 2, 3, 4, 5])
    succ = np.array([1, 2, 4, 3, 5])
    fail = np.zeros(6, dtype=bool)
    acc = np.array([0, 0, 3, 0, 0, 0])
    d = bounded_attractor(ptr, succ, fail, acc, 5, 100)
    assert d.tolist()[:3] == [13.0, 8.0, 3.0] and np.isinf(d[3:]).all()
    # with progress along direction 0 and leaves spanning [0, 1] state 5 leaves its set
    prog = np.zeros((6, 1))
    prog[5] = 0.1
    lo, hi = np.zeros((6, 1)), np.ones((6, 1))
    d = bounded_attractor(ptr, succ, fail, acc, 5, 100, prog, lo, hi)
    assert np.isinf(d[3]) and np.isinf(d[4])
    assert d[5] == 5 * (np.floor(1 / (5 * 0.1)) + 1)     # ≤ 3 transitions start in {5}


def test_buchi_nested_fixed_point():
    # 0 ⇄ 1 with the edge 1 → 0 flagged; 2 → 2 unflagged; 3 → 0
    ptr = np.array([0, 1, 2, 3, 4])
    succ = np.array([1, 0, 2, 0])
    flag = np.array([False, True, False, False])
    ok = buchi(ptr, succ, flag, np.zeros(4, dtype=bool))
    assert ok.tolist() == [True, True, False, True]


def test_the_budget_cuts_the_first_round(strip_task):
    """Issue 27 item 5: the abstraction engine's first round (the macro steps of every base
    cell) is computed in chunks against the deadline; what is left counts as failing, so a
    cut certificate certifies a subset of the uncut one and no refinement round follows."""
    import time

    ctrl = HeadingController({0: 0.0})
    kw = dict(grid=(20, 20, 16), hold=20, horizon=200, refute=False, max_rounds=0)
    full = certify_controller(ctrl, strip_task, budget=float("inf"), **kw)
    t = time.perf_counter()
    cut = certify_controller(ctrl, strip_task, budget=0.25 * full.settings["seconds"], **kw)
    assert time.perf_counter() - t < full.settings["seconds"]   # it did stop early
    assert 0 < cut.settings["states_not_computed"] < 20 * 20 * 16
    assert full.settings["states_not_computed"] == 0 and len(cut.history) == 1
    assert not (cut.certified & ~full.certified).any()
    assert cut.coverage()["certified"] < full.coverage()["certified"]


def test_a_cut_round_keeps_what_it_computed(strip_task, monkeypatch):
    """With a stand-in clock that advances a second per look, exactly the chunks started
    before the deadline are computed (independent of the machine's speed)."""
    import ltlcert.verify.refine as refine

    class Clock:
        now = 0.0

        def perf_counter(self):
            self.now += 1.0
            return self.now

    monkeypatch.setattr(refine, "time", Clock())
    monkeypatch.setattr(refine, "CHUNK", 100)
    cert = certify_controller(HeadingController({0: 0.0}), strip_task, grid=(10, 10, 8),
                              hold=20, horizon=200, refute=False, budget=4.5)
    # t0 = 1 and the round starts at 2; the looks at 3, 4 and 5 start a chunk each
    # (5 < 1 + 4.5), the one at 6 does not
    assert cert.settings["states_not_computed"] == 10 * 10 * 8 - 3 * 100


def test_the_heat_map_raster_shows_the_worse_leaf_where_leaves_meet():
    from ltlcert.verify.certificate import _raster
    from ltlcert.verify.partition import Partition

    part = Partition.grid((0.0, 2.0, 0.0, 1.0), (2, 1, 2))   # leaves: x halves × θ halves
    status = np.array([2, 2, 2, 0])
    img = _raster(part, np.arange(4), status, n=8)
    assert (img[:, :4] == 2).all()                 # both θ halves of the west leaf certified
    assert (img[:, 4:] == 0).all()                 # the east leaf's θ halves disagree
    assert not img.mask.any()
    assert _raster(part, np.array([0]), status, n=8).mask[:, 4:].all()   # no leaf: blank
