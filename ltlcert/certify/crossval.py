"""Cross-validation of a trained DDPG run against the exact solution of the grid abstraction.

On the run's fixed initial states (``initial_states(workspace, n, seed)``, the set DDPG is
evaluated on) and on a grid of start positions (θ = 0, q₀) for the maps:

* DDPG closed-loop success (``ltlcert.rl.evaluate``'s criterion);
* the abstraction's Pmax and P_π* at the start cell (π* = shaped-reward optimum, γ of the
  abstraction = γ_DDPG ** hold, since one abstract step is ``hold`` Δt steps);
* the abstraction's π* run on the continuous car as a controller: at every Δt the action of
  the product state (cell containing the car, q, V) — same success criterion;
* the critic Q(s, π(s)) against the exact optimum v*(cell, q₀) of the objective DDPG was
  trained on (``ltlcert.certify.episodes``: R_p with the episode's termination on a
  completed acceptance round and ``on_regress``'s penalty and termination; a critic trained
  with ``[guidance] shaping`` learns Q − Ψ, so Ψ is added back first), and against the
  infinite-run optimum of R_p (the theorem's): Spearman rank correlations (the two are not the
  same quantity — the abstraction's reward is paid per abstract step — so only their
  ordering is compared).

The DDPG numbers (success, agreement, critic ranking) are per policy: ``sets[name]["members"]``
holds one row per seed of a batched run. The figure shows the first seed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["crossval", "abstraction_controller_rollout", "CROSSVAL_GRID"]

#: Default grid: the reproduction's satisfiability grid. The audit's 24×24×12 is too coarse
#: for a controller: there π* of the abstraction steers the car into example 3's 1×1 regions
#: from only 3–10% of the evaluation states (40×40×24: all of them).
CROSSVAL_GRID = (40, 40, 24)


def abstraction_controller_rollout(inst, ab, policy, task, states, horizon):
    """Run π* of the abstraction on the continuous car from ``states`` (n, 3), q₀.

    Returns (success (n,) bool, trap (n,) bool) with ``success_criterion`` of ltlcert.rl.
    """
    from ltlcert.envs.product_env import ProductEnv
    from ltlcert.rl.evaluate import rounds_needed, success_criterion

    prod = inst.prod
    n = len(states)
    env = ProductEnv(task, n, q_init="fixed", max_steps=horizon, auto_reset=False)
    env.reset(states=np.asarray(states, float), q=task.ldba.initial)
    acc = np.asarray(task.ldba.acc, bool)
    hits = np.zeros((n, horizon, acc.shape[0]), bool)
    trap = np.zeros((n, horizon), bool)
    stop = len(ab.actions) - 1
    for t in range(horizon):
        x = prod.index(ab.grid.cell_of(env.state), env.q, env.v)
        choice = np.where(x >= 0, policy[np.maximum(x, 0)], -1)
        eps = (choice >= 0) & (prod.choice_mdp[np.maximum(choice, 0)] < 0)
        if eps.any():
            env.apply_epsilon(np.flatnonzero(eps), prod.choice_q_next[choice[eps]])
            x = prod.index(ab.grid.cell_of(env.state), env.q, env.v)
            choice = np.where(x >= 0, policy[np.maximum(x, 0)], -1)
        mdp_choice = np.where(choice >= 0, prod.choice_mdp[np.maximum(choice, 0)], -1)
        a_idx = np.where(mdp_choice >= 0, ab.mdp.actions[np.maximum(mdp_choice, 0)], stop)
        q_before = env.q
        _, _, _, _, info = env.step(ab.actions[a_idx])
        hits[:, t] = acc[:, q_before, info["label"]].T
        trap[:, t] = info["trap"]
    return success_criterion(hits, trap, rounds_needed(task)), trap.any(axis=1)


def _spearman(a: np.ndarray, b: np.ndarray) -> float | None:
    """Spearman's ρ with average ranks for ties (exact values of an abstraction tie often:
    ranking ties by position, as argsort does, invents an order). None when undefined."""
    from scipy.stats import rankdata

    if len(a) < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return None
    return float(np.corrcoef(rankdata(a), rankdata(b))[0, 1])


def crossval(run_dir, *, grid=None, hold: int | None = None, map_size: int = 12,
             out_dir=None, horizon: int | None = None, time_scale: bool = False) -> dict:
    """Cross-validate the run in ``run_dir``; writes ``crossval.json``/``crossval.png`` to
    ``out_dir`` (default: the run directory). Returns the JSON-ready summary.

    ``grid``: a :class:`~ltlcert.abstraction.grid.Grid`, or its size (nx, ny, nt) over the
    run's workspace (default :data:`CROSSVAL_GRID`).

    ``time_scale``: pay R_p's distance term per abstract step as the discounted sum over the
    ``hold`` Δt steps it spans, r_n d Σ_{k<hold} γ_DDPG^k, as DDPG's objective does (findings
    F8; ``audit_config(..., ddpg_gamma=)``). False (the reproduction's jobs) pays r_n d once
    per abstract step, which weighs the distance ~hold× less against r_g and r_d. The
    potential reward has no distance term, so it is the same either way."""
    import dataclasses

    import torch

    from ltlcert.abstraction.grid import Grid
    from ltlcert.certify.audit import _pmax_values, write_json
    from ltlcert.certify.episodes import trained_objective
    from ltlcert.certify.exact import optimal_policy, satisfaction
    from ltlcert.certify.paper import AUDIT_HOLD, config_instance
    from ltlcert.certify.reward import potential_reward, shaped_reward
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.envs.workspace import initial_states
    from ltlcert.rl.ddpg import DDPGConfig
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent

    from ltlcert.outputs import output_dir

    run_dir = Path(run_dir)
    dest = output_dir(out_dir if out_dir is not None else run_dir, "--out-dir")  # before work
    agent, meta = load_agent(run_dir)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    hold = AUDIT_HOLD if hold is None else hold
    horizon = cfg.evaluation.horizon if horizon is None else horizon
    step_gamma = DDPGConfig.from_dict(meta["ddpg"]).gamma
    gamma = step_gamma ** hold
    if time_scale:
        task = dataclasses.replace(task, r_n=task.r_n * sum(step_gamma ** k
                                                            for k in range(hold)))
    if not isinstance(grid, Grid):     # a size (nx, ny, nt) or None: over the workspace
        grid = Grid(*(CROSSVAL_GRID if grid is None else grid),
                    bounds=tuple(cfg.workspace.bounds))
    inst, ab = config_instance(cfg, grid, hold=hold, task=task)
    sr = shaped_reward(inst.prod, inst.marks, inst.distance, r_g=task.r_g, r_n=task.r_n,
                       r_d=task.r_d, trap_semantics="terminate")
    if task.reward_kind == "potential":   # the run's own reward (γ_B of the abstract step)
        pr = potential_reward(inst.prod, inst.marks, inst.distance, inst.annotated.sweep,
                              r_g=task.r_g, gamma=gamma, shaping=task.shaping,
                              diameter=task.workspace.diameter)
        opt = optimal_policy(inst.prod, pr.reward, pr.discount, tie_tol=pr.tie_tol)
    else:
        opt = optimal_policy(inst.prod, sr.reward, gamma)
    p_star = satisfaction(inst.prod, opt.policy, sr.progress)
    # The critic estimates the objective it was trained on — the run's reward kind, episodes
    # that end on a completed acceptance round, on_regress's penalty (ltlcert.certify.episodes)
    # — not the reward on infinite runs. π* (the controller, P_π*) stays the infinite-run
    # optimum of the theorem.
    trained = trained_objective(inst, task, cfg.episode, gamma)
    disc = gamma if trained.discount is None else trained.discount
    trained_values = optimal_policy(trained.mdp, trained.reward, disc,
                                    tie_tol=trained.tie_tol).values[:-1]
    pmax = _pmax_values(inst.prod)
    b = task.workspace.bounds
    gx, gy = np.meshgrid(np.linspace(b.xmin, b.xmax, map_size + 2)[1:-1],
                         np.linspace(b.ymin, b.ymax, map_size + 2)[1:-1], indexing="ij")
    map_states = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], 1)
    eval_states = initial_states(task.workspace, cfg.evaluation.n_initial, cfg.evaluation.seed)
    out = {"run_dir": str(run_dir), "method": meta.get("method"), "steps": meta.get("steps"),
           "gamma_abstraction": gamma, "hold": hold, "horizon": horizon,
           "grid": inst.meta["grid"], "sets": {}}
    if task.reward_kind != "paper":
        out["reward_kind"] = task.reward_kind
    if time_scale:
        out["r_n_per_abstract_step"] = task.r_n
    psi = None
    if cfg.guidance.shaping:
        from ltlcert.rl.guidance import build_guidance, scaled_potential

        psi = scaled_potential(build_guidance(cfg, step_gamma), cfg.guidance.shaping)
        out["critic_plus_guidance"] = True
    seeds = [int(meta.get("seed", 0)) + k for k in range(agent.n_members)]
    maps = {}
    for name, states in (("initial_states", eval_states), ("map", map_states)):
        success = evaluate(agent, task, horizon=horizon, states=states).success   # (S, n)
        x0 = inst.prod.index(ab.grid.cell_of(states), task.ldba.initial, None)
        ctrl, _ = abstraction_controller_rollout(inst, ab, opt.policy, task, states, horizon)
        obs = np.concatenate([states[:, :2], np.cos(states[:, 2:]), np.sin(states[:, 2:]),
                              np.eye(task.ldba.n_states)[np.full(len(states), task.ldba.initial)],
                              np.ones((len(states), task.ldba.n_acc))], 1).astype(np.float32)
        critic = agent.value(torch.from_numpy(obs)[None].expand(agent.n_members, -1, -1)
                             ).numpy()                                              # (S, n)
        if psi is not None:    # a guided critic learns Q − Ψ (proofs/theorem.md §6)
            critic = critic + psi(states, np.full(len(states), task.ldba.initial),
                                  np.full(len(states), (1 << task.ldba.n_acc) - 1))[None]
        exact, infinite = trained_values[x0], opt.values[x0]
        shared = {"n": len(states), "abstraction_pmax_mean": float(pmax[x0].mean()),
                  "abstraction_p_star_mean": float(p_star[x0].mean()),
                  "abstraction_controller_success": float(ctrl.mean())}
        # One row per member (seed) of a batched run: success, agreement and the critic's
        # ranking are properties of one policy, not of an average over seeds.
        out["sets"][name] = {**shared, "members": [
            {"seed": seed, "ddpg_success": float(ok.mean()),
             "agreement_ddpg_vs_controller": float((ok == ctrl).mean()),
             "agreement_ddpg_vs_pstar": float((ok == (p_star[x0] > 0.5)).mean()),
             "critic_vs_exact_spearman": _spearman(q, exact),
             "critic_vs_infinite_run_spearman": _spearman(q, infinite)}
            for seed, ok, q in zip(seeds, success, critic)]}
        maps[name] = (success[0], pmax[x0], p_star[x0], ctrl, critic[0], exact)
    out["figure"] = str(_figure(maps["map"], map_size, task, dest / "crossval.png", out))
    write_json(out, dest / "crossval.json", meta["experiment"],   # standalone: full config
               kind="crossval")
    return out


def _figure(data, k, task, path, summary):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ltlcert.certify.plots import save_figure

    ddpg, pmax, pstar, ctrl, critic, exact = data
    b = task.workspace.bounds
    ext = (b.xmin, b.xmax, b.ymin, b.ymax)
    panels = [("DDPG success", ddpg), ("abstraction Pmax", pmax), ("abstraction P_π*", pstar),
              ("π* as car controller", ctrl.astype(float)),
              ("agreement DDPG ↔ controller", (ddpg == ctrl).astype(float)),
              ("critic (rank) − exact v* (rank)",
               (np.argsort(np.argsort(critic)) - np.argsort(np.argsort(exact))) / len(critic))]
    fig, axes = plt.subplots(2, 3, figsize=(13, 8))
    for ax, (title, v) in zip(axes.ravel(), panels):
        cmap, lo = ("coolwarm", -1) if "rank" in title else ("viridis", 0)
        im = ax.imshow(v.reshape(k, k).T, origin="lower", extent=ext, vmin=lo, vmax=1, cmap=cmap)
        fig.colorbar(im, ax=ax)
        ax.set_title(title, fontsize=9)
        for name, box in task.workspace.regions.items():
            ax.add_patch(plt.Rectangle((box.xmin, box.ymin), box.xmax - box.xmin,
                                       box.ymax - box.ymin, fill=False, ec="w", lw=1))
            ax.text(box.xmin, box.ymax, name, color="w", fontsize=8)
    fig.suptitle(f"{summary['run_dir']}, seed {summary['sets']['map']['members'][0]['seed']} "
                 f"(θ = 0, q₀; {k}×{k} starts)", fontsize=10)
    return save_figure(fig, path)
