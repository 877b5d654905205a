"""The patrol's committed R_p policies against the abstraction's π*, on DDPG's own objective.

    python experiments/scripts/patrol_returns.py [--horizon H] [--out DIR]

For each committed R_p patrol run (``experiments/results/patrol/paper/archive/runs/*``) and
each of its seeds, and for the optimum π* of R_p on the 40×40×24 abstraction (γ_DDPG^hold,
the crossval jobs' objective) driving the car cell by cell, simulates the car from the 30
evaluation states and sums the discounted R_p return that DDPG maximises (γ per Δt step,
episodes end on a trap; H Δt steps, default 1,500, so the tail is below γ^H · 50 / (1 − γ)
≈ 0.01). A learned policy with a lower return than π* from a state has not found the optimum
of its own objective there. Writes ``OUT/patrol_returns.json`` and ``.md`` (default OUT:
experiments/results/patrol/trap).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

RUNS = Path("experiments/results/patrol/paper/archive/runs")


def discounted_returns(task, states, act, gamma: float, horizon: int):
    """(return (n,), trapped (n,)) of the closed loop ``act(env) -> actions``."""
    from ltlcert.envs.product_env import ProductEnv

    n = len(states)
    env = ProductEnv(task, n, q_init="fixed", max_steps=horizon, auto_reset=False)
    env.reset(states=states, q=task.ldba.initial)
    ret, alive, trapped, disc = np.zeros(n), np.ones(n, bool), np.zeros(n, bool), 1.0
    for _ in range(horizon):
        _, r, terminated, _, info = env.step(act(env))
        ret += np.where(alive, disc * r, 0.0)
        trapped |= alive & info["trap"]
        alive &= ~terminated
        disc *= gamma
    return ret, trapped


def main(argv: list[str] | None = None) -> int:
    import torch

    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.exact import optimal_policy
    from ltlcert.certify.paper import AUDIT_HOLD, config_instance
    from ltlcert.certify.reward import shaped_reward
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.envs.workspace import initial_states
    from ltlcert.outputs import atomic_write_json, atomic_write_text, output_dir, run_metadata
    from ltlcert.rl.ddpg import DDPGConfig
    from ltlcert.rl.train import load_agent

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--horizon", type=int, default=1500)
    ap.add_argument("--out", type=Path, default=Path("experiments/results/patrol/trap"))
    args = ap.parse_args(argv)
    out = output_dir(args.out, "--out")
    rows, pistar = [], None
    for run in sorted(RUNS.iterdir()):
        agent, meta = load_agent(run)
        cfg = config_from_dict(meta["experiment"])
        task = build_task(cfg)
        gamma = DDPGConfig.from_dict(meta["ddpg"]).gamma
        states = initial_states(task.workspace, cfg.evaluation.n_initial, cfg.evaluation.seed)
        if pistar is None:       # both runs share the config: one π*
            inst, ab = config_instance(cfg, Grid(40, 40, 24, tuple(cfg.workspace.bounds)),
                                       task=task)
            sr = shaped_reward(inst.prod, inst.marks, inst.distance, r_g=task.r_g,
                               r_n=task.r_n, r_d=task.r_d, trap_semantics="terminate")
            policy = optimal_policy(inst.prod, sr.reward, gamma ** AUDIT_HOLD).policy
            prod, stop = inst.prod, len(ab.actions) - 1

            def controller(env):
                x = prod.index(ab.grid.cell_of(env.state), env.q, env.v)
                c = np.where(x >= 0, policy[np.maximum(x, 0)], -1)
                m = np.where(c >= 0, prod.choice_mdp[np.maximum(c, 0)], -1)
                return ab.actions[np.where(m >= 0, ab.mdp.actions[np.maximum(m, 0)], stop)]

            r, t = discounted_returns(task, states, controller, gamma, args.horizon)
            pistar = {"policy": "abstraction π* (40×40×24)", "return_mean": float(r.mean()),
                      "trapped": int(t.sum()), "returns": r.tolist()}
        for k in range(agent.n_members):
            def act(env, k=k):
                obs = torch.from_numpy(env.observe())[None].expand(agent.n_members, -1, -1)
                return agent.act(obs)[k].numpy().astype(np.float64)

            r, t = discounted_returns(task, states, act, gamma, args.horizon)
            rows.append({"policy": f"{meta['method']} seed {int(meta['seed']) + k}",
                         "return_mean": float(r.mean()), "trapped": int(t.sum()),
                         "below_pistar": int((r < np.asarray(pistar["returns"])).sum()),
                         "returns": r.tolist()})
        print(run.name, flush=True)
    rows.insert(0, pistar)
    meta, r_d = run_metadata(), task.r_d
    atomic_write_json(out / "patrol_returns.json", {"metadata": meta, "horizon": args.horizon,
                                                    "rows": rows}, indent=1)
    lines = ["# The patrol: DDPG's own objective, learned policies against the abstraction's π*",
             "", f"Generated by `experiments/scripts/patrol_returns.py` at commit "
             f"`{(meta.get('git_commit') or 'unknown')[:12]}`: discounted R_p return (γ = {gamma:g} "
             f"per Δt step, r_d = {r_d:g}, episodes end on a trap, {args.horizon} steps) from the "
             "30 evaluation states, mean; trapped = starts that enter c; below π* = starts "
             "where the policy's return is lower than π*'s.", "",
             "| policy | return (mean over 30) | trapped | below π* |", "|---|---|---|---|"]
    lines += [f"| {r['policy']} | {r['return_mean']:.1f} | {r['trapped']}/30 | "
              f"{r.get('below_pistar', '–')}{'/30' if 'below_pistar' in r else ''} |"
              for r in rows]
    atomic_write_text(out / "patrol_returns.md", "\n".join(lines) + "\n")
    print(f"wrote {out / 'patrol_returns.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
