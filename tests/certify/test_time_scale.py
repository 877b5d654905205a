"""The audit of DDPG's own objective (``audit_config(..., ddpg_gamma=)``, ``ltlcert audit
--ddpg-gamma``): one abstract step spans ``hold`` Δt steps, so it is discounted by γ**hold and
its distance cost is the discounted sum over the Δt steps it spans. On the patrol this is the
difference between "R_p's optimum satisfies φ everywhere" and "it enters the trap everywhere"
(findings F8)."""

import json

import pytest

from ltlcert.abstraction.grid import Grid
from ltlcert.certify.paper import audit_config
from ltlcert.cli import main
from ltlcert.config import load_config

PATROL = "experiments/example5_patrol.toml"


def _patrol(r_d, **kw):
    cfg = load_config(PATROL, {"reward.r_d": r_d})
    return audit_config(cfg, r_gs=[cfg.reward.r_g], grid=Grid(12, 12, 6, cfg.workspace.bounds),
                        samples=4, quantitative=False, **kw)


def test_the_time_scale_is_the_discounted_sum_over_the_held_steps():
    res = _patrol(-10.0, ddpg_gamma=0.99, hold=4)
    t = res["time_scale"]
    assert t["gamma"] == pytest.approx(0.99 ** 4)
    # Σ_{k<4} γ^k in closed form, (1 − γ⁴)/(1 − γ), against the module's sum.
    assert t["r_n_per_abstract_step"] == pytest.approx(-0.1 * (1 - 0.99 ** 4) / (1 - 0.99))
    assert res["constants"]["r_n"] == pytest.approx(t["r_n_per_abstract_step"])
    assert [r["gamma"] for r in res["sweep"]] == [pytest.approx(0.99 ** 4)]


def test_the_patrol_trap_is_the_optimum_of_ddpgs_objective_at_the_papers_r_d():
    res = _patrol(-10.0, ddpg_gamma=0.99)
    cheap, sat = res["sweep"][0], res["satisfiable"]
    assert sat > 0 and cheap["fail_all"] == sat      # P_π* = 0 wherever Pmax > 0
    # r_d below −|r_n| d_max / (1 − γ) (≈ −83 here): no state fails.
    assert _patrol(-100.0, ddpg_gamma=0.99)["sweep"][0]["fail_all"] == 0
    # The abstract step's own r_n at the same discount weighs the distance cost 4× less and
    # hides the trap: the audit without the time scale passes.
    assert _patrol(-10.0, gammas=[0.99 ** 4])["sweep"][0]["fail_all"] == 0


def test_ddpg_gamma_on_the_command_line(capsys, tmp_path):
    assert main(["audit", PATROL, "--grid", "6x6x4", "--samples", "1", "--rg", "50",
                 "--ddpg-gamma", "0.99", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["time_scale"]["ddpg_gamma"] == 0.99 and len(res["sweep"]) == 1
    assert main(["audit", PATROL, "--grid", "6x6x4", "--samples", "1", "--rg", "50",
                 "--ddpg-gamma", "0.99"]) == 0
    assert "DDPG's objective: γ = 0.99 per Δt step" in capsys.readouterr().out
    for argv, msg in ((["--gammas", "0.9"], "--ddpg-gamma sets the discount"),
                      (["--ddpg-gamma", "1.0"], "--ddpg-gamma must lie in (0, 1)")):
        args = ["audit", PATROL, "--grid", "6x6x4", "--samples", "1"] + argv
        if "--ddpg-gamma" not in argv:
            args += ["--ddpg-gamma", "0.99"]
        assert main(args) == 2
        assert msg in capsys.readouterr().err


def test_audit_set_overrides_a_config_value(capsys):
    assert main(["audit", PATROL, "--grid", "6x6x4", "--samples", "1", "--rg", "50",
                 "--ddpg-gamma", "0.99", "--set", "reward.r_d=-100", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["constants"]["r_d"] == -100.0
    assert main(["audit", PATROL, "--set", "reward.nope=1"]) == 2
    assert "reward.nope" in capsys.readouterr().err
    assert main(["audit", "--example", "lure", "--set", "reward.r_d=-1"]) == 2
    assert "--example has no config" in capsys.readouterr().err
