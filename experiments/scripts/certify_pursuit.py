"""Certify the hand-written pursuit law of example 1 with reach tubes (README row).

    python experiments/scripts/certify_pursuit.py [--budget SECONDS] [--out DIR]

Pursuit of a's centre in q₀, then of b's centre (``ltlcert.verify.controllers.
PursuitController``), on example 1's car: ``certify_tubes`` with the evaluation starts (30
with the config's seed, 1,000 with seed + 1) as priority, every certified start simulated
(``check_starts`` raises on a soundness bug); ``certify.json`` and ``certify.png`` in OUT.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    import torch

    from ltlcert.config import build_task, load_config
    from ltlcert.verify.certificate import evaluation_sets, finish_certificate
    from ltlcert.verify.controllers import PursuitController
    from ltlcert.verify.tubes import certify_tubes

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=300.0)
    ap.add_argument("--out", default="experiments/results/certify/pursuit_example1")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    cfg = load_config("experiments/example1.toml")
    task = build_task(cfg)
    q0 = int(task.ldba.initial)
    ctrl = PursuitController({q0: (-2.75, -2.75), int(task.ldba.next[q0][1]): (2.75, 2.75)})
    horizon = int(cfg.evaluation.horizon)
    sets = evaluation_sets(cfg, task)
    cert = certify_tubes(ctrl, task, horizon=horizon, budget=a.budget,
                         priority=np.concatenate(list(sets.values())),
                         progress=lambda e: print(e, file=sys.stderr, flush=True))
    res = finish_certificate(cert, ctrl, task, sets, horizon, Path(a.out),
                             {"controller": "pursuit a then b", "experiment": cfg.name,
                              "engine": "tubes"})
    for name, row in res["starts"].items():
        print(f"{name}: {row['success']}/{row['n']} succeed, {row['certified']} certified")
    print(f"{cert.settings['seconds']:.0f} s; certified volume "
          f"{100 * res['coverage']['certified']:.4f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
