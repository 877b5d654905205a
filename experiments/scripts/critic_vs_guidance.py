"""What the trained critics learnt from q₀: their ranking of the start states against the
reward's guidance (issue 14).

    python experiments/scripts/critic_vs_guidance.py OUT.md RUN_DIR [RUN_DIR ...]

For every member of every committed policy directory given (``experiments/results/*/archive/
runs/<run>``), evaluates the critic Q(s, π(s)) at the 30 evaluation states in (q₀, V full) and
ranks it (Spearman) against the guidance of the run's reward there: Φ(s, q₀, V) for the
potential reward, −d(s, E(q₀, V)) for R_p. Writes a markdown table to OUT.md.

Also the member's success on those states (closed loop, ``ltlcert.rl.evaluate``) and, for
the potential reward, critic + Φ: the critic's estimate of the *unshaped* Q^π at q₀.

Why: for *every* policy π, potential shaping gives Q^π_shaped(s, a) = Q^π(s, a) − Φ(s) (Ng
et al. 1999; the telescoping of proofs/theorem.md, Lemma 6, holds for each policy). The −Φ(s)
term is the same for every action: it shapes the critic's ranking of *states* (against Φ)
but adds nothing to its action gradient, which is that of the unshaped Q^π — small wherever
π rarely completes a round. An R_p critic ranks the states with −d: R_p's r_n d is part of
its Q^π, and so is its slope in the action.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np


def rows_of(run: Path) -> list[dict]:
    import torch
    from scipy.stats import spearmanr

    from ltlcert.config import build_task, config_from_dict
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.envs.workspace import initial_states
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent

    agent, meta = load_agent(run)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    states = initial_states(task.workspace, cfg.evaluation.n_initial, cfg.evaluation.seed)
    env = ProductEnv(task, len(states), auto_reset=False, gamma=float(meta["ddpg"]["gamma"]))
    q0 = np.full(len(states), task.ldba.initial)
    v = np.full(len(states), env.full_v)
    env.reset(states=states, q=q0)
    obs = torch.from_numpy(env.observe())[None].expand(agent.n_members, -1, -1)
    critic = agent.value(obs).numpy()                                    # (S, n)
    success = evaluate(agent, task, states=states, horizon=cfg.evaluation.horizon).success
    if env.potential_kind:
        guide, what = env.potential(states, q0, v), "Φ"
    else:
        guide, what = -env.distance_to_e(states[:, :2], q0, v), "−d(s, E)"
    out = []
    for k, c in enumerate(critic):
        rho = None if np.ptp(guide) == 0 or np.ptp(c) == 0 else float(spearmanr(c, guide)[0])
        out.append({"run": run.name, "seed": int(meta.get("seed", 0)) + k,
                    "kind": task.reward_kind, "guidance": what, "spearman": rho,
                    "critic_mean": float(c.mean()), "guidance_mean": float(guide.mean()),
                    "success": float(success[k].mean()),
                    "unshaped": float((c + guide).mean()) if env.potential_kind else None})
    return out


def main(argv: list[str]) -> int:
    from ltlcert.outputs import atomic_write_text, git_commit

    if len(argv) < 2:
        print(__doc__)
        return 2
    out, runs = Path(argv[0]), [Path(p) for p in argv[1:]]
    rows = [r for run in runs for r in rows_of(run)]
    fmt = lambda x: "–" if x is None else f"{x:+.2f}"  # noqa: E731
    lines = ["# Trained critics at q₀ against their reward's guidance",
             "",
             f"`experiments/scripts/critic_vs_guidance.py` at commit "
             f"`{(git_commit() or 'unknown')[:12]}`: the critic Q(s, π(s)) at the 30 "
             "evaluation states in (q₀, V full), Spearman against the reward's guidance there "
             "(Φ for the potential reward, −d(s, E) for R_p; – where either is constant), and "
             "the means of both; the member's success on the 30 states; for the potential "
             "reward, critic + Φ (mean): the critic's estimate of the unshaped Q^π at q₀. "
             "Shaping adds −Φ(s) to Q^π for every policy and action (Ng et al.): it orders the "
             "states, not the actions.",
             "",
             "| run | seed | reward | guidance | Spearman | critic mean | guidance mean | "
             "success | critic + Φ |",
             "|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r['run']} | {r['seed']} | {r['kind']} | {r['guidance']} | "
              f"{fmt(r['spearman'])} | {r['critic_mean']:.1f} | {r['guidance_mean']:.1f} | "
              f"{100 * r['success']:.1f}% | "
              f"{'–' if r['unshaped'] is None else format(r['unshaped'], '.1f')} |"
              for r in rows]
    atomic_write_text(out, "\n".join(lines) + "\n")
    print(f"wrote {out} ({len(rows)} rows)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
