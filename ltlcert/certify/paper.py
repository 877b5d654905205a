"""The audit on an experiment config: grid abstraction × LDBA, sweep, JSON and heat-map PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from ltlcert.abstraction.grid import Abstraction, Grid, abstract_car
from ltlcert.certify.audit import DEFAULT_GAMMAS, Instance, audit_instance, write_json
from ltlcert.certify.reward import marks_of, workspace_distances
from ltlcert.mdp.product import product

__all__ = ["config_instance", "audit_config", "audit", "AUDIT_GRID", "AUDIT_HOLD"]

#: Default audit grid: coarser than the abstraction's 40×40×24 so that a (γ, r_g) sweep of
#: exact solves fits in minutes on 2 cores; the hold makes one move span about one cell.
AUDIT_GRID = (24, 24, 12)
AUDIT_HOLD = 4


def config_instance(cfg, grid: Grid | None = None, *, hold: int = AUDIT_HOLD,
                    samples: int = 8, seed: int = 0, trap_semantics: str = "terminate",
                    task=None, prune: bool = True) -> tuple[Instance, Abstraction]:
    """The audit instance of an ``ExperimentConfig``: its task's annotated LDBA (over Σ_W of
    the workspace) times the grid abstraction of the car; d from cell centres (cube
    distances, as in ``ProductEnv``). ``prune=False`` keeps every (cell, q, V), not only
    those reachable from q₀ (``ltlcert.rl.guidance``)."""
    from ltlcert.config import build_task

    task = build_task(cfg) if task is None else task
    ws = task.workspace
    b = ws.bounds
    grid = grid or Grid(*AUDIT_GRID, (b.xmin, b.xmax, b.ymin, b.ymax))
    ab = abstract_car(ws, task.ldba.aps, grid, samples=samples, hold=hold, dt=task.dt,
                      integrator=task.integrator, seed=seed)
    prod = product(ab.mdp, task.ldba, states=np.arange(ab.mdp.n_states), prune=prune)
    ann = task.annotated
    dist = workspace_distances(ann, ws, ab.centres[:, :2])
    if task.geodesic is not None:      # reward.distance = "geodesic": the env's own d
        dist = task.geodesic.table(ab.centres[:, :2], dist)
    meta = {"config": getattr(cfg, "name", None), "formula": str(task.formula),
            "grid": [grid.nx, grid.ny, grid.nt], "hold": hold, "samples": samples,
            "seed": seed, "paper_r_g": task.r_g,
            "regions": {k: list(v.as_tuple()) for k, v in ws.regions.items()}}
    inst = Instance(meta["config"] or "config", prod, ann, marks_of(ann), dist,
                    ab.centres[:, :2], task.r_n, task.r_d, trap_semantics, meta)
    return inst, ab


def audit_config(cfg, gammas: Sequence[float] = DEFAULT_GAMMAS,
                 r_gs: Sequence[float] | None = None, *, grid: Grid | None = None,
                 hold: int = AUDIT_HOLD, samples: int = 8, seed: int = 0,
                 trap_semantics: str = "terminate", out_dir: str | Path | None = None,
                 quantitative: bool = True, reward_kind: str | None = None,
                 ddpg_gamma: float | None = None, guidance: bool = False) -> dict:
    """Audit a config; with ``out_dir`` write ``audit_<name>.json`` and ``audit_<name>.png``
    (``audit_<name>_potential.*`` for the potential reward).

    Default r_g sweep: the config's r_g divided by 10, itself, and times 10. ``reward_kind``
    defaults to the config's ``reward.kind``.

    ``ddpg_gamma``: audit the objective of DDPG, whose discount applies per Δt step, instead
    of sweeping ``gammas``: one abstract step spans ``hold`` Δt steps, so it is discounted by
    ddpg_gamma ** hold and its distance reward is r_n d · Σ_{k<hold} ddpg_gamma^k, the
    discounted cost of the Δt steps it spans (d from the cell centre, as everywhere in the
    abstraction); r_g and r_d are paid once per event in both. With the abstract step's own
    r_n, the distance cost weighs ~hold times less against r_g and r_d than in training
    (``time_scale`` in the result records the values).

    ``guidance``: add the config's guidance shaping (``[guidance]``, scale ``shaping`` or 1:
    the exact values of its guidance abstraction at this instance's cell centres) to the
    audited reward; it must change no row (proofs/theorem.md §6).
    """
    from ltlcert.certify.plots import audit_figure

    inst, ab = config_instance(cfg, grid, hold=hold, samples=samples, seed=seed,
                               trap_semantics=trap_semantics)
    if ddpg_gamma is not None:
        gammas, inst = _ddpg_time_scale(inst, float(ddpg_gamma), hold)
    paper = inst.meta["paper_r_g"]
    r_gs = [paper / 10, paper, paper * 10] if r_gs is None else list(r_gs)
    kind = cfg.reward.kind if reward_kind is None else reward_kind
    psi = guidance_on_instance(cfg, inst, ab) if guidance else None
    res = audit_instance(inst, gammas, r_gs, quantitative=quantitative, keep_maps=True,
                         reward_kind=kind, shaping=cfg.reward.shaping, guidance=psi)
    if ddpg_gamma is not None:
        res["time_scale"] = inst.meta["time_scale"]
    if out_dir is not None:
        out = Path(out_dir)
        name = inst.name if kind == "paper" else f"{inst.name}_{kind}"
        res["figure"] = str(audit_figure(res, inst, ab, out / f"audit_{name}.png"))
        res["json"] = str(write_json(res, out / f"audit_{name}.json", cfg.to_dict()))
    return res


def guidance_on_instance(cfg, inst: Instance, ab: Abstraction) -> np.ndarray:
    """The config's guidance potential (``ltlcert.rl.guidance``, for its ``ddpg.gamma``) at
    every product state of ``inst``: scale · Φ at the cell centre, 0 at traps."""
    from ltlcert.rl.ddpg import DDPGConfig
    from ltlcert.rl.guidance import build_guidance

    table = build_guidance(cfg, DDPGConfig.from_dict(cfg.ddpg).gamma)
    prod = inst.prod
    phi = table.potential(ab.centres[prod.state_s], prod.state_q, prod.state_v)
    trap = np.asarray(inst.annotated.trap, dtype=bool)[prod.state_q]
    return np.where(trap, 0.0, (cfg.guidance.shaping or 1.0) * phi)


def _ddpg_time_scale(inst: Instance, gamma: float, hold: int) -> tuple[list[float], Instance]:
    """The discount and the instance of DDPG's per-Δt-step objective (:func:`audit_config`)."""
    from dataclasses import replace

    from ltlcert.errors import ConfigError

    if not 0.0 < gamma < 1.0:
        raise ConfigError(f"--ddpg-gamma must lie in (0, 1), got {gamma}")
    spans = float(sum(gamma ** k for k in range(hold)))
    scale = {"ddpg_gamma": gamma, "hold": hold, "gamma": gamma ** hold,
             "r_n_per_step": inst.r_n, "r_n_per_abstract_step": inst.r_n * spans}
    return [gamma ** hold], replace(inst, r_n=inst.r_n * spans,
                                    meta={**inst.meta, "time_scale": scale})


def audit(config, gammas: Sequence[float] = DEFAULT_GAMMAS, r_gs: Sequence[float] | None = None,
          **kwargs) -> dict:
    """``audit(config, gammas, r_gs, ...)``: :func:`audit_config` on a config object or the
    path of an experiment TOML file (keyword arguments as for :func:`audit_config`)."""
    if isinstance(config, (str, Path)):
        from ltlcert.config import load_config

        config = load_config(config)
    return audit_config(config, gammas, r_gs, **kwargs)
