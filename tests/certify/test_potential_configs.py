"""The five configs' abstractions audited with both reward kinds (coarse grid): the potential
reward's optimum never fails above Theorem C's bound and is maximal there; R_p's lure in
example 3 case 1 is gone. Where the bound is 0 (no choice loses satisfaction probability),
failures at small γ are numerical ties (values below the tie tolerance: ``ties_at_failures``).
The patrol's bound is close to 1 and its optimum does fail below it (findings F7)."""

import pytest

from ltlcert.abstraction.grid import Grid
from ltlcert.certify.paper import audit_config
from ltlcert.config import load_config

CONFIGS = ["example1", "example2", "example3_case1", "example3_case2", "example5_patrol"]


def _audit(name, kind, gammas):
    cfg = load_config(f"experiments/{name}.toml")
    return audit_config(cfg, gammas, [cfg.reward.r_g], grid=Grid(10, 10, 6, cfg.workspace.bounds),
                        hold=4, samples=2, reward_kind=kind)


@pytest.mark.parametrize("name", CONFIGS)
def test_both_kinds_on_the_configs(name):
    pot = _audit(name, "potential", (0.7, 0.99, 0.999))
    bound = pot["theorem_C"]["gamma_star"]
    assert bound is not None, pot["theorem_C"]
    if bound > 0.999:                  # the patrol: entering c loses probability; check above
        assert 1 - bound > 1e-7
        pot["sweep"] += _audit(name, "potential", (1 - (1 - bound) / 4,))["sweep"]
    above = [r for r in pot["sweep"] if r["gamma"] > bound]
    assert above and all(r["fail_all"] == 0 and r["not_max_all"] == 0 for r in above)
    if bound == 0.0:                   # no losing choice: every failure is a numerical tie
        assert all(r["fail_all"] == r["ties_at_failures"] for r in pot["sweep"])
    paper = _audit(name, "paper", (0.7, 0.99))
    assert paper["reward_kind"] == "paper" and "theorem_C" not in paper
    if name == "example3_case1":       # R_p's b → c → b lure (findings F5), not a tie
        lure = [r for r in paper["sweep"] if r["gamma"] == 0.7][0]
        assert lure["fail_all"] > lure["ties_at_failures"]
        assert [r for r in pot["sweep"] if r["gamma"] == 0.7][0]["fail_all"] == 0


def test_the_patrol_uses_v_and_a_trap():
    """example5_patrol: m = 2 acceptance sets (V matters), two non-trap automaton states (so
    q_init = "uniform" differs from "fixed"), and c is a trap; a trace that keeps visiting a and
    b succeeds, one that stops after a round or enters c fails (evaluate's criterion)."""
    import numpy as np

    from ltlcert.config import build_task
    from ltlcert.rl.evaluate import success_criterion

    task = build_task(load_config("experiments/example5_patrol.toml"))
    ldba, ann = task.ldba, task.annotated
    assert ldba.n_acc == 2 and int((~np.asarray(ann.trap)).sum()) == 2
    c = 1 << ldba.aps.index("c")
    assert all(ann.trap[ldba.next[q, c]] for q in range(ldba.n_states))
    h = 600
    hits = np.zeros((3, h, 2), bool)
    hits[0, 350, 0] = hits[0, 500, 1] = True          # both sets in the second half
    hits[1, 100, 0] = hits[1, 200, 1] = True          # one round, then it stopped
    hits[2] = hits[0]
    trap = np.zeros((3, h), bool)
    trap[2, 550] = True                               # ... and then entered c
    assert success_criterion(hits, trap).tolist() == [True, False, False]
