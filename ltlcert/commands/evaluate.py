"""``ltlcert evaluate``: success rate of a trained run from fixed initial states.

    ltlcert evaluate RUN_OR_POLICY [--initial-states N] [--state-seed S] [--horizon H]
                     [--arithmetic float32|float64] [--records] [--json] [--out FILE]
                     [--no-write]

RUN_OR_POLICY is a run directory of ltlcert train or a committed policy (a directory with
policy.npz and config.json, e.g. experiments/results/archive/runs/RUN). Each seed of the run
is simulated closed loop, on its own, from the same N initial states (default: the config's
evaluation.n_initial, 30, drawn with evaluation.seed) for H steps (evaluation.horizon, 600),
from q_0 with V full. A trace succeeds when it avoids traps and takes an edge of every
acceptance set in the last half of the horizon (for co-safety formulas: an accepting
transition within H; see ltlcert.rl.evaluate). Prints the rate and its 95% Clopper-Pearson
interval per seed and pooled; --records adds each state's record (success, first accepting
step, trapped, final automaton state), which is what the archive of a reproduction holds
(--state-seed = evaluation.seed + 1 and --initial-states 1000 give its large set). Writes
RUN_DIR/evaluation.json for a run directory (not with --no-write; writing takes the
run directory's lock, so while the run is being trained use --no-write); a committed policy
is never written into (use --out).

--arithmetic float64 runs the same weights in float64 on the float64 observation: the
controller that ltlcert certify --arithmetic float64 certifies (its successes are those that
certify simulates). The default, float32, is the env's and the committed records'.

A progress bar (closed-loop steps of every seed, with an ETA) is drawn on stderr where it is
a terminal.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ltlcert.console import get_logger

__all__ = ["register"]

log = get_logger(__name__)


def register(subparsers) -> None:
    p = subparsers.add_parser("evaluate", help="success rate of a trained run",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", metavar="RUN_OR_POLICY",
                   help="directory written by ltlcert train, or a committed policy directory")
    p.add_argument("--initial-states", type=int, default=None, metavar="N",
                   help="number of fixed initial states (default: evaluation.n_initial)")
    p.add_argument("--state-seed", type=int, default=None, metavar="S",
                   help="seed of the initial states (default: evaluation.seed)")
    p.add_argument("--records", action="store_true",
                   help="add every state's record per seed to the JSON")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="write the JSON here (default: RUN_DIR/evaluation.json for a run "
                        "directory, nothing for a committed policy)")
    p.add_argument("--horizon", type=int, default=None, help="closed-loop steps "
                   "(default: evaluation.horizon)")
    p.add_argument("--arithmetic", choices=("float32", "float64"), default="float32",
                   help="precision of the actor: float32 as the env runs it (default), or "
                        "float64, the controller that certify --arithmetic float64 certifies")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-write", action="store_true",
                   help="do not write RUN_DIR/evaluation.json (and take no lock: works while "
                        "the run is being trained)")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from ltlcert.outputs import locked_dir

    # evaluation.json goes into the run directory: one writer at a time, as for train. A
    # path that is no directory gets load_agent's error, not a new directory with a lock; a
    # committed policy (no checkpoint) is never written into.
    run_dir = Path(args.run_dir)
    if args.out and not Path(args.out).resolve().parent.is_dir():   # before the evaluation
        from ltlcert.errors import ConfigError

        raise ConfigError(f"--out {args.out}: the directory {Path(args.out).parent} does not "
                          f"exist")
    if args.no_write or args.out or not (run_dir / "checkpoint.pt").is_file():
        return _evaluate(args)
    with locked_dir(run_dir, "run directory",
                    "wait for it to finish, or evaluate with --no-write"):
        return _evaluate(args)


def _evaluate(args) -> int:
    from ltlcert.config import build_task, check_seed_range, config_from_dict
    from ltlcert.console import bar
    from ltlcert.envs import initial_states
    from ltlcert.errors import ConfigError
    from ltlcert.outputs import atomic_write_text, with_schema
    from ltlcert.rl.evaluate import EvalResult, evaluate
    from ltlcert.rl.train import load_agent

    agent, meta = load_agent(args.run_dir)
    cfg = config_from_dict(meta["experiment"])
    ev = cfg.evaluation
    n = ev.n_initial if args.initial_states is None else args.initial_states
    if n < 1:   # checked here: deeper down it is an internal n_envs, or a numpy error
        raise ConfigError(f"--initial-states must be ≥ 1, got {n}")
    h = ev.horizon if args.horizon is None else args.horizon
    state_seed = ev.seed if args.state_seed is None else args.state_seed
    check_seed_range(state_seed, 1, "--state-seed")
    task = build_task(cfg)
    states = initial_states(task.workspace, n, state_seed)
    log.info("simulating %d seed(s) of %s from %d initial states for %d steps",
             agent.n_members, args.run_dir, n, h)
    # Member by member, as reproduce's evaluation jobs do, so the records are theirs exactly.
    with bar(agent.n_members * h, desc="evaluate", unit="step") as steps:
        res = EvalResult.stack([evaluate(agent.member(k), task, states=states, horizon=h,
                                         seeds=[meta["seed"] + k], arithmetic=args.arithmetic,
                                         progress=steps.update)
                                for k in range(agent.n_members)])
    out = with_schema("evaluation", {"run_dir": str(args.run_dir), "method": meta["method"],
                                     "steps": meta["steps"], "state_seed": state_seed,
                                     "arithmetic": args.arithmetic, **res.summary()})
    if args.records:
        out["records"] = [{"seed": s, **r} for s, r in zip(res.seeds, res.records())]
    run_dir = Path(args.run_dir)
    target = Path(args.out) if args.out else (
        run_dir / "evaluation.json" if (run_dir / "checkpoint.pt").is_file()
        and not args.no_write else None)
    if target is not None:
        try:
            atomic_write_text(target, json.dumps(out, indent=2) + "\n")
        except OSError as e:       # a read-only or missing directory: one line, exit 2
            raise ConfigError(f"{'--out ' if args.out else ''}{target}: cannot write the "
                              f"evaluation ({e.strerror or e})") from e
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
