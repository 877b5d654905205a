"""``ltlcert certify RUN_OR_POLICY``: prove where a trained policy satisfies φ on the car.

Example: ``ltlcert certify runs/example1-uniform-s0 --budget 600``

Three engines (``ltlcert.verify``): *zonotopes* (default for co-safety formulas) follows
the reachable set of a small box around each evaluation start for the whole horizon as one
zonotope per automaton branch; *tubes* does the same with a union of boxes; *abstraction*
builds the multi-step box abstraction of the closed loop and certifies
the boxes from which every abstract path reaches acceptance (or, for recurrence, the Büchi
fixed point). Both refine within the budget, then simulate every start of the evaluation
sets (the config's n_initial states with its evaluation seed, and 1,000 with seed + 1, as
``ltlcert reproduce``) and fail with exit status 2 if a certified start does not succeed (a
soundness bug).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

__all__ = ["register", "run", "ENGINES"]

ENGINES = ("auto", "zonotopes", "tubes", "abstraction")


def register(subparsers) -> None:
    p = subparsers.add_parser("certify", help="certify where a trained policy satisfies φ",
                              description="Sound abstraction of the closed loop (network "
                                          "bounds, interval successors, fixed points), "
                                          "refined within a budget; every certified "
                                          "evaluation start is simulated (JSON + heat maps).")
    p.add_argument("run", metavar="RUN_OR_POLICY",
                   help="a run directory of ltlcert train (or what load_agent accepts)")
    p.add_argument("--engine", choices=ENGINES, default="auto",
                   help="zonotopes: forward reach tubes of the evaluation starts' boxes, one "
                        "zonotope per automaton branch; tubes: the same as a union of boxes "
                        "(both co-safety only); abstraction: the multi-step box abstraction "
                        "and its fixed points (any formula); auto (default): zonotopes where "
                        "the LDBA has an accepting sink, else abstraction")
    p.add_argument("--arithmetic", choices=("float32", "float64"), default="float32",
                   help="the precision the policy is evaluated in: float32 (default; as the "
                        "env and ltlcert evaluate run it) or float64 (the same weights in "
                        "float64: a different deployment, certified and simulated as such)")
    p.add_argument("--start-width", type=float, default=None, metavar="W",
                   help="tubes/zonotopes: owners holding an evaluation start are halved to "
                        "this width (x, y and θ) before they are followed (default 0.04 for "
                        "tubes, 1e-5 for zonotopes)")
    p.add_argument("--order", type=int, default=20,
                   help="zonotopes: generators kept after each step, plus 3 (default 20)")
    p.add_argument("--max-width", type=float, default=0.05, metavar="W",
                   help="tubes: widest piece of a tube (default 0.05)")
    p.add_argument("--max-boxes", type=int, default=None, metavar="N",
                   help="tubes: pieces one tube may hold before it is given up; zonotopes: "
                        "automaton branches (default 1000 for tubes, 32 for zonotopes)")
    p.add_argument("--grid", default="40x40x24", metavar="NXxNYxNT",
                   help="base grid of (x, y, θ) boxes (default 40x40x24)")
    p.add_argument("--hold", type=int, default=20,
                   help="abstraction: car steps per abstract transition, the policy "
                        "re-bounded at each (default 20)")
    p.add_argument("--budget", type=float, default=600.0,
                   help="seconds for abstraction and refinement (default 600)")
    p.add_argument("--horizon", type=int, default=None,
                   help="steps within which φ must be accepted (default: the config's "
                        "evaluation horizon)")
    p.add_argument("--member", type=int, default=0, help="which seed of a batched run")
    p.add_argument("--method", choices=("crown-ibp", "crown", "ibp"), default="crown-ibp",
                   help="network bounds: crown-ibp (default; CROWN on the output layer over "
                        "IBP hidden bounds), crown (every layer), ibp")
    p.add_argument("--n-tight", type=int, default=1000,
                   help="size of the second evaluation set (seed + 1; default 1000)")
    p.add_argument("--out-dir", default=None,
                   help="where certify.json / certify.png go (default: a training run's "
                        "directory; for a policy directory runs/certify/NAME, never the "
                        "policy's own)")
    p.add_argument("--json", action="store_true", help="print the JSON result")
    p.set_defaults(func=run)


def run(args) -> int:
    from ltlcert.abstraction.grid import parse_grid
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.outputs import output_dir
    from ltlcert.rl.train import load_agent
    from ltlcert.verify.certificate import evaluation_sets, finish_certificate
    from ltlcert.verify.controllers import PolicyController
    from ltlcert.verify.refine import certify_controller

    import numpy as np
    import torch

    # One thread: on a shared machine torch's thread pool spins against other processes
    # (13× slower measured on 2 busy cores); the work is vectorised over boxes anyway.
    torch.set_num_threads(1)
    src = Path(args.run)
    run_dir = src if src.is_dir() else src.parent
    # A training run's directory takes its certificate; a policy directory (a committed
    # archive's) is never written into: its certificate goes to runs/certify/<name>.
    dest = output_dir(args.out_dir if args.out_dir is not None else
                      run_dir if (run_dir / "checkpoint.pt").is_file() else
                      Path("runs") / "certify" / run_dir.name, "--out-dir")
    g = parse_grid(args.grid)
    agent, meta = load_agent(src)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    horizon = cfg.evaluation.horizon if args.horizon is None else int(args.horizon)
    ctrl = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc,
                            member=args.member, method=args.method,
                            arithmetic=args.arithmetic)
    sets = evaluation_sets(cfg, task, args.n_tight)

    def progress(entry):
        if not args.json:
            print(f"round {entry['round']}: {entry['leaves']} leaves"
                  + (f" ({entry['tried']} followed)" if "tried" in entry else "")
                  + ", certified "
                  f"{100 * entry['certified']:.1f}% of the free workspace (q0), "
                  f"{entry['seconds']:.0f} s", file=sys.stderr, flush=True)

    engine = _engine(args.engine, task)
    if engine in ("tubes", "zonotopes"):
        from ltlcert.verify.tubes import certify_tubes

        zono = engine == "zonotopes"
        start = args.start_width if args.start_width is not None else (1e-5 if zono else 0.04)
        boxes = args.max_boxes if args.max_boxes is not None else (32 if zono else 1000)
        w = _positive(start, "--start-width"), _positive(args.max_width, "--max-width")
        cert = certify_tubes(ctrl, task, grid=(g.nx, g.ny, g.nt), horizon=horizon,
                             budget=args.budget, max_width=(w[1],) * 3,
                             start_width=(w[0],) * 3,
                             max_boxes=_positive(boxes, "--max-boxes"),
                             sets="zonotopes" if zono else "boxes",
                             order=_positive(args.order, "--order"),
                             # zonotopes: phase 2's base cells (0.25 wide) of a steep policy
                             # never certify; the budget goes to the evaluation starts
                             rest=not zono,
                             priority=np.concatenate(list(sets.values())), progress=progress)
    else:
        cert = certify_controller(ctrl, task, grid=(g.nx, g.ny, g.nt), hold=args.hold,
                                  horizon=horizon, budget=args.budget, progress=progress)
    res = finish_certificate(cert, ctrl, task, sets, horizon, dest, {
        "run": str(src), "member": args.member, "method": args.method, "engine": engine,
        "arithmetic": args.arithmetic,
        "bounds": {"crown": "CROWN ∩ IBP", "crown-ibp": "CROWN-IBP ∩ IBP",
                   "ibp": "IBP"}[args.method],
        "experiment": cfg.name if hasattr(cfg, "name") else None})
    first = res["local_gain"]["set"]
    if args.json:
        print(json.dumps(res))
    else:
        print(f"certified: {100 * res['coverage']['certified']:.1f}% of the free workspace "
              f"(q0, V full) in {cert.settings['seconds']:.0f} s")
        for name, row in res["starts"].items():
            frac = row["certified_of_success"]
            print(f"{name}: {row['success']}/{row['n']} succeed in simulation, "
                  f"{row['certified']} certified"
                  + (f" ({100 * frac:.1f}% of the successes)" if frac is not None else ""))
        g = res["local_gain"]
        print(f"local gain of the actions along the {first} trajectories (a lower bound, "
              f"δ = {g['delta']}): median {g['median']:.2f}, 90th percentile {g['p90']:.2f}, "
              f"max {g['max']:.1f}")
        print("json:", res["json"])
        print("figure:", res["figure"])
    return 0


def _engine(name: str, task) -> str:
    """``auto``: zonotopes where the LDBA has an accepting sink (co-safety), else
    abstraction."""
    if name != "auto":
        return name
    from ltlcert.verify.abstraction import AutomatonTables

    return "abstraction" if AutomatonTables.from_task(task).buchi else "zonotopes"


def _positive(x, flag: str):
    from ltlcert.errors import ConfigError

    if not x > 0:
        raise ConfigError(f"{flag} must be positive, got {x}")
    return x
