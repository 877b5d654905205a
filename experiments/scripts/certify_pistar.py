"""Certify the abstraction's π* run on the car (the cross-validation's controller).

    python experiments/scripts/certify_pistar.py CONFIG [CONFIG ...] [--budget SECONDS]
           [--out DIR]

For each config: the 40×40×24 abstraction of ``ltlcert crossval`` (hold ``AUDIT_HOLD``,
γ = γ_DDPG ** hold, R_p with trap termination), its optimal policy π*, and
``ltlcert.verify.controllers.AbstractionController`` (at every step the action of the cell
holding the car, as ``abstraction_controller_rollout``) certified by reach tubes with the
evaluation starts as priority; ``certify.json``/``certify.png`` in ``OUT/pistar_<config>``.
Every certified start is simulated (``check_starts`` raises on a soundness bug).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def certify_pistar(stem: str, budget: float, out: Path) -> dict:
    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.crossval import CROSSVAL_GRID
    from ltlcert.certify.exact import optimal_policy
    from ltlcert.certify.paper import AUDIT_HOLD, config_instance
    from ltlcert.certify.reward import shaped_reward
    from ltlcert.config import build_task, load_config
    from ltlcert.reproduce.jobs import resolve_config
    from ltlcert.rl.ddpg import DDPGConfig
    from ltlcert.verify.certificate import evaluation_sets, finish_certificate
    from ltlcert.verify.controllers import AbstractionController
    from ltlcert.verify.tubes import certify_tubes

    cfg = load_config(resolve_config(stem))
    task = build_task(cfg)
    grid = Grid(*CROSSVAL_GRID, bounds=tuple(cfg.workspace.bounds))
    inst, ab = config_instance(cfg, grid, hold=AUDIT_HOLD, task=task)
    sr = shaped_reward(inst.prod, inst.marks, inst.distance, r_g=task.r_g, r_n=task.r_n,
                       r_d=task.r_d, trap_semantics="terminate")
    gamma = DDPGConfig.from_dict(cfg.ddpg).gamma ** AUDIT_HOLD
    ctrl = AbstractionController(inst.prod, ab, optimal_policy(inst.prod, sr.reward,
                                                               gamma).policy)
    horizon = int(cfg.evaluation.horizon)
    sets = evaluation_sets(cfg, task)
    cert = certify_tubes(ctrl, task, horizon=horizon, budget=budget,
                         priority=np.concatenate(list(sets.values())),
                         progress=lambda e: print(e, file=sys.stderr, flush=True))
    return finish_certificate(cert, ctrl, task, sets, horizon, out / f"pistar_{cfg.name}",
                              {"controller": "abstraction pi*", "experiment": cfg.name,
                               "engine": "tubes", "grid": list(CROSSVAL_GRID),
                               "hold": AUDIT_HOLD})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="+")
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--out", default="experiments/results/certify")
    a = ap.parse_args(argv)
    for stem in a.configs:
        res = certify_pistar(stem, a.budget, Path(a.out))
        for name, row in res["starts"].items():
            print(f"{stem} π*: {name}: {row['success']}/{row['n']} succeed, "
                  f"{row['certified']} certified")
    return 0


if __name__ == "__main__":
    sys.exit(main())
