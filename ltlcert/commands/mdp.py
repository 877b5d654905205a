"""``ltlcert mdp``: solve a finite MDP read from a DRN file.

    ltlcert mdp pmax FILE.drn --ltl FORMULA [--json]
    ltlcert mdp discounted FILE.drn --reward NAME --gamma G [--method vi|pi|lp] [--tol T] [--json]

``discounted`` exits 1 (values printed, ``"converged": false``) when the certified error
bound exceeds --tol: near gamma = 1 float64 cannot certify every tolerance.

With ``--json`` the output is one JSON object ``{"states": n, "values": [v_0, ..., v_{n-1}],
"initial_state", "initial_value", "error_bound", "time_s", ...}`` with values in state order.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

__all__ = ["register"]


def register(subparsers) -> None:
    parser = subparsers.add_parser("mdp", help="solve a finite MDP given as a Storm DRN file",
                                   description=__doc__,
                                   formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="mdp_command", metavar="QUERY", required=True,
                                help="what to compute; ltlcert mdp QUERY --help for its "
                                     "arguments")
    p = sub.add_parser("pmax", help="maximal probability of satisfying an LTL formula")
    p.add_argument("file", help="model in Storm's DRN format")
    p.add_argument("--ltl", required=True, help="LTL formula in Spot syntax, e.g. 'F(a & F b)'")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_pmax)
    d = sub.add_parser("discounted", help="optimal expected discounted reward")
    d.add_argument("file", help="model in Storm's DRN format")
    d.add_argument("--reward", required=True, help="name of a reward model of the file")
    d.add_argument("--gamma", required=True, type=float, help="discount factor in (0, 1)")
    d.add_argument("--method", choices=("vi", "pi", "lp"), default="vi",
                   help="value iteration (default), policy iteration, or linear program")
    d.add_argument("--tol", type=float, default=1e-8, help="certified error target (vi)")
    d.add_argument("--json", action="store_true", help="print one JSON object")
    d.set_defaults(func=_discounted)


def _load(path: str):
    from ltlcert.mdp.drn import read_drn

    start = time.perf_counter()
    mdp = read_drn(path)
    return mdp, time.perf_counter() - start


def _emit(args, mdp, values: np.ndarray, extra: dict) -> int:
    s0 = int(mdp.initial[0])
    record = {"states": mdp.n_states, "choices": mdp.n_choices, "values": values.tolist(),
              "initial_state": s0, "initial_value": float(values[s0]), **extra}
    if args.json:
        from ltlcert.outputs import with_schema

        print(json.dumps(with_schema("mdp_values", {"query": args.mdp_command, **record})))
        return 0
    print(f"{args.file}: {mdp.n_states} states, {mdp.n_choices} choices")
    for key, value in extra.items():
        print(f"  {key}: {value}")
    print(f"  value of initial state {s0}: {values[s0]:.12g}")
    shown = min(mdp.n_states, 20)
    print("  values: " + " ".join(f"{v:.6g}" for v in values[:shown])
          + (" ..." if mdp.n_states > shown else ""))
    return 0


def _pmax(args) -> int:
    from ltlcert.mdp.checking import pmax

    mdp, load_s = _load(args.file)
    result = pmax(mdp, args.ltl)
    return _emit(args, mdp, result.values, {
        "formula": args.ltl, "product_states": result.product.n_states,
        "error_bound": result.error_bound, "time_s": result.time_s, "load_s": load_s})


def _discounted(args) -> int:
    from ltlcert.mdp.solve import solve_discounted

    mdp, load_s = _load(args.file)
    result = solve_discounted(mdp, args.reward, args.gamma, method=args.method, tol=args.tol)
    _emit(args, mdp, result.values, {
        "reward": args.reward, "gamma": args.gamma, "method": result.method,
        "iterations": result.iterations, "error_bound": result.error_bound,
        "converged": result.converged, "time_s": result.time_s, "load_s": load_s})
    if not result.converged:   # the values are printed, but not as an answer within --tol
        print(f"ltlcert mdp: not converged: the certified error bound {result.error_bound:.3g} "
              f"exceeds --tol {args.tol:g}", file=sys.stderr)
        return 1
    return 0
