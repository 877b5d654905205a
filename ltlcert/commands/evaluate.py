"""``ltlcert evaluate``: success rate of a trained run from fixed initial states.

    ltlcert evaluate RUN_DIR [--initial-states N] [--horizon H] [--json] [--no-write]

Each seed of the run is simulated closed loop from the same N initial states (default: the
config's evaluation.n_initial, 30) for H steps (evaluation.horizon, 600), from q_0 with V full.
A trace succeeds when it avoids traps and takes an edge of every acceptance set in the last
half of the horizon (for co-safety formulas: an accepting transition within H; see
``ltlcert.rl.evaluate``). Prints the rate and its 95% Clopper–Pearson interval per seed and
pooled, and writes RUN_DIR/evaluation.json (not with --no-write). Writing takes the run
directory's lock: while the run is being trained, use --no-write.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("evaluate", help="success rate of a trained run",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", help="directory written by ltlcert train")
    p.add_argument("--initial-states", type=int, default=None, metavar="N",
                   help="number of fixed initial states (default: evaluation.n_initial)")
    p.add_argument("--horizon", type=int, default=None, help="closed-loop steps "
                   "(default: evaluation.horizon)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-write", action="store_true",
                   help="do not write RUN_DIR/evaluation.json (and take no lock: works while "
                        "the run is being trained)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from ltlcert.outputs import locked_dir

    # evaluation.json goes into the run directory: one writer at a time, as for train. A
    # path that is no directory gets load_agent's error, not a new directory with a lock.
    if args.no_write or not Path(args.run_dir).is_dir():
        return _evaluate(args)
    with locked_dir(args.run_dir, "run directory",
                    "wait for it to finish, or evaluate with --no-write"):
        return _evaluate(args)


def _evaluate(args) -> int:
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.errors import ConfigError
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.outputs import atomic_write_text, with_schema
    from ltlcert.rl.train import load_agent

    agent, meta = load_agent(args.run_dir)
    cfg = config_from_dict(meta["experiment"])
    ev = cfg.evaluation
    n = ev.n_initial if args.initial_states is None else args.initial_states
    if n < 1:   # checked here: deeper down it is an internal n_envs, or a numpy error
        raise ConfigError(f"--initial-states must be ≥ 1, got {n}")
    h = ev.horizon if args.horizon is None else args.horizon
    seeds = [meta["seed"] + k for k in range(meta["n_seeds"])]
    res = evaluate(agent, build_task(cfg), n_initial=n, horizon=h, seed=ev.seed, seeds=seeds)
    out = with_schema("evaluation", {"run_dir": str(args.run_dir), "method": meta["method"],
                                     "steps": meta["steps"], **res.summary()})
    if not args.no_write:
        atomic_write_text(Path(args.run_dir) / "evaluation.json",
                          json.dumps(out, indent=2) + "\n")
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{cfg.name}, method {meta['method']}, {n} initial states, horizon {h}")
    for m in out["members"]:
        print(f"  seed {m['seed']}: {m['successes']}/{m['n']} = {m['rate']:.1%} "
              f"(95% CI {m['ci_low']:.1%}–{m['ci_high']:.1%})")
    p = out["pooled"]
    if len(out["members"]) > 1:
        print(f"  pooled: {p['successes']}/{p['n']} = {p['rate']:.1%} "
              f"(95% CI {p['ci_low']:.1%}–{p['ci_high']:.1%})")
    return 0
