"""The abstraction's π* as a controller of the continuous car; counterexample search pieces."""

import json

import numpy as np

from ltlcert.abstraction.grid import Grid
from ltlcert.certify.crossval import abstraction_controller_rollout
from ltlcert.certify.exact import optimal_policy, positive_satisfaction
from ltlcert.certify.paper import config_instance
from ltlcert.certify.reward import shaped_reward
from ltlcert.certify.search import _drop_state, fails_always
from ltlcert.config import build_task, load_config


def test_abstraction_policy_drives_the_car():
    cfg = load_config("experiments/example1.toml")
    task = build_task(cfg)
    inst, ab = config_instance(cfg, Grid(24, 24, 12), hold=4, samples=4, task=task)
    sr = shaped_reward(inst.prod, inst.marks, inst.distance, r_g=task.r_g, r_n=task.r_n,
                       r_d=task.r_d)
    opt = optimal_policy(inst.prod, sr.reward, 0.95)
    assert positive_satisfaction(inst.prod, opt.policy, sr.progress).all()
    starts = np.array([[0.0, -2.5, 0.0], [4.0, -4.0, 1.0], [-4.0, 4.0, -2.0]])
    ok, trapped = abstraction_controller_rollout(inst, ab, opt.policy, task, starts, 400)
    assert ok.all() and not trapped.any()
    # a policy that always stops (last action) never reaches a: the criterion can fail
    stop = inst.prod.row_groups[:-1] + 6
    bad, _ = abstraction_controller_rollout(inst, ab, stop, task, starts, 50)
    assert not bad.any()


LURE_CASE = {"formula": "GF(a & X b)", "r_n": -0.1, "r_d": 0.0,
             "succ": [[{"1": 1.0}, {"2": 1.0}], [{"0": 1.0}], [{"3": 1.0}], [{"4": 1.0}],
                      [{"5": 1.0}], [{"0": 1.0}]],
             "labels": {"a": [0], "b": [2]},
             "positions": [[0, 0], [0, 1], [0, 1.5], [3, 0], [3, 0], [3, 0]]}


def test_fails_always_on_the_lure_and_not_without_it():
    assert fails_always(LURE_CASE)
    no_lure = json.loads(json.dumps(LURE_CASE))
    no_lure["succ"][0] = [{"2": 1.0}]           # remove the lure choice
    assert not fails_always(no_lure)
    assert _drop_state(LURE_CASE, 1) is None     # t0 is needed by the lure choice


def test_random_cases_never_contradict_theorem_a():
    """Wherever (★) of Theorem A holds (bound.gamma < γ) at a satisfiable state, π* satisfies
    φ with positive probability there — checked directly on a fixed set of random cases, and
    on enough of them that the check is not vacuous (most random cases have no covered state)."""
    from ltlcert.certify.bounds import theorem_bound
    from ltlcert.certify.exact import positive_pmax
    from ltlcert.certify.search import _instance, random_case

    covered = 0
    for seed in range(40):
        case = random_case(np.random.default_rng(seed))
        inst = _instance(case)
        prod = inst.prod
        rew = lambda r_g: shaped_reward(prod, inst.marks, inst.distance, r_g=r_g,  # noqa: E731
                                        r_n=inst.r_n, r_d=inst.r_d)
        sat = positive_pmax(prod, rew(1.0).progress)
        for r_g in (1.0, 100.0):
            sr = rew(r_g)
            bound = theorem_bound(prod, sr.is_rg, sr.progress, sr.M, r_g, k_max=50)
            for g in (0.9, 0.999):
                where = sat & (bound.gamma < g)
                if where.any():
                    covered += 1
                    ok = positive_satisfaction(prod, optimal_policy(prod, sr.reward, g).policy,
                                               sr.progress)
                    assert ok[where].all(), (seed, r_g, g)
        if seed < 5:
            fails_always(case, gammas=(0.9, 0.999), r_gs=(1.0, 100.0))   # raises if contradicted
    assert covered >= 10
