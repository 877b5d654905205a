"""``ltlcert crossval RUN_DIR``: compare a trained DDPG run with the abstraction's exact solution.

Example: ``ltlcert crossval runs/example1-uniform-s0 --json``
"""

from __future__ import annotations

import json

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("crossval", help="DDPG run vs the exact abstraction solution",
                              description="On the run's evaluation states and a map of start "
                                          "positions: DDPG success, the abstraction's Pmax and "
                                          "P_π*, π* as a controller of the car, and the critic "
                                          "against the exact shaped value (PNG + JSON).")
    p.add_argument("run_dir", metavar="RUN_DIR", help="directory written by ltlcert train")
    p.add_argument("--grid", default="40x40x24", metavar="NXxNYxNT",
                   help="abstraction grid (40x40x24; coarser grids make π* a poor controller "
                        "of the car around small regions)")
    p.add_argument("--hold", type=int, default=4,
                   help="Δt steps an abstract action is held (4), as in ltlcert abstract")
    p.add_argument("--map-size", type=int, default=12, help="k×k start positions for maps")
    p.add_argument("--horizon", type=int, default=None, help="closed-loop steps (config)")
    p.add_argument("--out-dir", default=None, help="where to write (the run directory)")
    p.add_argument("--json", action="store_true",
                   help="print the result as one JSON object (docs/schemas.md)")
    p.set_defaults(func=run)


def run(args) -> int:
    from ltlcert.abstraction.grid import parse_grid
    from ltlcert.certify.crossval import crossval

    g = parse_grid(args.grid)   # its size; crossval lays it over the run's workspace
    res = crossval(args.run_dir, grid=(g.nx, g.ny, g.nt), hold=args.hold,
                   map_size=args.map_size, out_dir=args.out_dir, horizon=args.horizon)
    if args.json:
        from ltlcert.outputs import with_schema

        print(json.dumps(with_schema("crossval", res)))
    else:
        for name, row in res["sets"].items():
            print(name, json.dumps(row))
        print("figure:", res["figure"])
    return 0
