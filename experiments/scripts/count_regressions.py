"""Count lost-progress cycles in the evaluation roll-outs of trained runs.

    python experiments/scripts/count_regressions.py RUN_DIR [RUN_DIR ...] [--out FILE.json]

For each member of each run: the evaluation of ``ltlcert evaluate`` (the config's 30 fixed
initial states, q_0, horizon 600), and per trace the number of *regression* steps — steps
along an edge that ``ProductEnv`` classes as a regression (unmarked, sweep grows: in example 3,
entering c after b, which sends the automaton back to q_0). A policy that has learned the
b → c → b lure shows many of them in its failing traces. Used for docs/deviations.md §
"Regression edges".
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def count(run_dir: str) -> dict:
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent

    agent, meta = load_agent(run_dir)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    r = evaluate(agent, task, n_initial=cfg.evaluation.n_initial, horizon=cfg.evaluation.horizon,
                 seed=cfg.evaluation.seed)
    env = ProductEnv(task, 1)
    labels = task.workspace.letters(r.states[..., :-1, :2].reshape(-1, 2), env.task.ldba.aps)
    q = r.q[..., :-1].reshape(-1)
    v = np.full_like(q, env.full_v)   # m = 1 in the paper's examples: V is always full
    if env.m != 1:
        raise SystemExit(f"{run_dir}: only m = 1 automata are supported here")
    reg = env._regress[v, q, labels].reshape(r.q[..., :-1].shape).sum(-1)   # (S, n)
    members = []
    for k in range(agent.n_members):
        fail = ~r.success[k]
        members.append({"seed": int(meta["seed"]) + k, "successes": int(r.success[k].sum()),
                        "n": int(r.success.shape[1]),
                        "traces_with_2plus_regressions": int((reg[k] >= 2).sum()),
                        "median_regressions_failing": float(np.median(reg[k][fail]))
                        if fail.any() else 0.0})
    return {"run": run_dir, "method": meta["method"], "steps": meta["steps"],
            "on_regress": cfg.episode.on_regress, "members": members}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    res = [count(r) for r in args.runs]
    text = json.dumps(res, indent=1)
    if args.out:
        from pathlib import Path

        from ltlcert.outputs import atomic_write_text

        atomic_write_text(Path(args.out), text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
