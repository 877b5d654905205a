"""``ltlcert abstract CONFIG``: build the grid abstraction of the car (docs/design.md §12).

Examples
--------
``ltlcert abstract experiments/example1.toml --grid 40x40x24 --out ex1.drn``
"""

from __future__ import annotations

import json
import time

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("abstract", help="grid abstraction of the car as a finite MDP",
                              description="Build the grid abstraction of the car for a config "
                                          "(labels from cell centres) and optionally write it "
                                          "as a Storm DRN file.")
    p.add_argument("config", metavar="CONFIG", help="experiment TOML file")
    p.add_argument("--grid", default="40x40x24", metavar="NXxNYxNT", help="cells (40x40x24)")
    p.add_argument("--hold", type=int, default=3, help="Δt steps per abstract step (3)")
    p.add_argument("--samples", type=int, default=8, help="sample points per cell (8)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sample points (0)")
    p.add_argument("--out", metavar="FILE.drn", help="write the MDP in Storm's DRN format")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args) -> int:
    from ltlcert.abstraction.grid import abstract_car, parse_grid
    from ltlcert.config import build_task, load_config

    cfg = load_config(args.config)
    if args.out:                          # a bad --out fails now, not after the abstraction
        from ltlcert.mdp.drn import check_drn_target

        check_drn_target(args.out)
    task = build_task(cfg)
    b = task.workspace.bounds
    grid = parse_grid(args.grid, (b.xmin, b.xmax, b.ymin, b.ymax))
    t0 = time.perf_counter()
    ab = abstract_car(task.workspace, task.ldba.aps, grid, samples=args.samples,
                      hold=args.hold, dt=task.dt, integrator=task.integrator, seed=args.seed)
    summary = {"config": args.config, "grid": [grid.nx, grid.ny, grid.nt],
               "states": ab.mdp.n_states, "choices": ab.mdp.n_choices,
               "transitions": ab.mdp.n_transitions, "actions": ab.actions.tolist(),
               "hold": ab.hold, "samples": ab.samples,
               "time_s": round(time.perf_counter() - t0, 3)}
    if args.out:
        from ltlcert.mdp.drn import write_drn

        write_drn(ab.mdp, args.out)
        summary["drn"] = args.out
    if args.json:
        from ltlcert.outputs import with_schema

        print(json.dumps(with_schema("abstraction", summary)))
    else:
        print(f"{summary['states']} states, {summary['choices']} choices, "
              f"{summary['transitions']} transitions in {summary['time_s']} s"
              + (f"; wrote {args.out}" if args.out else ""))
    return 0
