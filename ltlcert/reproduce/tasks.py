"""What each job kind does (run in a worker process; imports are local to keep spawn cheap).

Every function takes the job's params and the work directory and returns JSON data; the
runner writes it atomically next to a done-marker. They are thin adapters over the layers
below: ``ltlcert.rl`` (train, evaluate), ``ltlcert.abstraction`` + ``ltlcert.certify.exact``
(satisfiable states), ``ltlcert.certify`` (audit, cross-validation).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

__all__ = ["JOB_KINDS", "satisfiable_mask", "certify_api", "evaluation_states",
           "config_of"]


def config_of(data: Mapping[str, Any]):
    """The ExperimentConfig of a job's (plain-data) config."""
    from ltlcert.config import config_from_dict

    return config_from_dict(data)


def evaluation_states(workspace, sets: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The fixed evaluation sets {name: (n, 3)} from ``sets = {name: [n, seed]}``."""
    from ltlcert.envs.workspace import initial_states

    return {k: initial_states(workspace, int(n), int(seed)) for k, (n, seed) in sets.items()}


_CERTIFY = {"audit_config": "ltlcert.certify.paper", "crossval": "ltlcert.certify.crossval"}


def certify_api(name: str) -> Callable | None:
    """``audit_config`` or ``crossval`` of the certify layer, or None where this tree lacks
    it (the graph then has no such jobs)."""
    import importlib

    try:
        return getattr(importlib.import_module(_CERTIFY[name]), name)
    except (ImportError, AttributeError):
        return None


# -- evaluation -------------------------------------------------------------------------------
def _evaluate(p: Mapping[str, Any], work: Path) -> dict[str, Any]:
    import torch

    from ltlcert.config import build_task
    from ltlcert.rl.curves import learning_record
    from ltlcert.rl.evaluate import evaluate
    from ltlcert.rl.train import load_agent

    torch.set_num_threads(1)
    cfg = config_of(p["config"])
    task = build_task(cfg)
    agent, meta = load_agent(work / "runs" / p["run"])
    horizon = int(p["horizon"])
    # A batched run holds several seeds; this job evaluates member ``m`` (seed p["seed"]) alone.
    m = int(p.get("member", 0))
    # What re-checking the record needs (ltlcert.reproduce.recheck): run, member, states, H.
    out: dict[str, Any] = {"trained_steps": int(meta["steps"]),
                           "episode_steps": int(meta["episode_steps"]), "run": p["run"],
                           "member": m, "seed": int(p["seed"]), "horizon": horizon,
                           "sets": {k: list(v) for k, v in p["sets"].items()}}
    agent, labels = agent.member(m), [int(p["seed"])]
    for name, states in evaluation_states(task.workspace, p["sets"]).items():
        r = evaluate(agent, task, states=states, horizon=horizon, seeds=labels)
        out[name] = r.records()[0]
    starts = np.asarray(p["starts"], dtype=np.float64).reshape(-1, 3)
    if len(starts):
        out["trajectories"] = evaluate(agent, task, states=starts, horizon=horizon,
                                       seeds=labels).traces()[0]
    out["learning"] = learning_record(work / "runs" / p["run"], m, task.ldba.initial,
                                      int(meta["steps"]))
    return out



# -- training ---------------------------------------------------------------------------------
def _train(p: Mapping[str, Any], work: Path) -> dict[str, Any]:
    from ltlcert.outputs import run_metadata
    from ltlcert.rl.train import PROGRESS_EVERY, train

    t0, c0 = time.perf_counter(), time.process_time()
    steps = int(p["steps"])
    # Ten or more points of the learning curve also on short budgets (quick runs).
    res = train(config_of(p["config"]), p["method"], steps, int(p["seed"]),
                work / "runs" / p["run"], resume=True, n_seeds=int(p.get("n_seeds", 1)),
                progress_every=min(PROGRESS_EVERY, max(steps // 10, 1)))
    # Provenance of this job: a resumed run records the segment this process trained (the
    # run's config.json keeps the commit it started at).
    return {"run": p["run"], "steps": int(res.steps), "episodes": len(res.curves),
            "wall_s": round(time.perf_counter() - t0, 2),
            "cpu_s": round(time.process_time() - c0, 2), **run_metadata()}


# -- abstraction ------------------------------------------------------------------------------
def satisfiable_mask(cfg, states: np.ndarray, grid: tuple[int, int, int]) -> np.ndarray:
    """(N,) bool: Pmax(φ) > 0 from the cell of each state on the grid abstraction
    (docs/design.md §12; Lemma 1: reach an end component with a progress edge)."""
    from ltlcert.abstraction.grid import Grid, abstract_car
    from ltlcert.certify.exact import positive_pmax
    from ltlcert.config import build_task
    from ltlcert.mdp.product import product

    task = build_task(cfg)
    g = Grid(*grid, bounds=task.workspace.bounds.as_tuple())
    ab = abstract_car(task.workspace, task.aps, g, dt=cfg.dynamics.dt,
                      integrator=cfg.dynamics.integrator)
    cells = g.cell_of(states)
    roots, inverse = np.unique(cells, return_inverse=True)
    prod = product(ab.mdp, task.ldba, states=roots)
    v = prod.state_v[prod.choice_state] if prod.tracks_v else np.full(prod.n_choices,
                                                                      prod.full_v)
    progress = ~prod.is_epsilon & ((prod.choice_acc & v) != 0)
    return positive_pmax(prod, progress)[prod.roots][inverse]


def _satisfiable(p: Mapping[str, Any], work: Path) -> dict[str, Any]:
    from ltlcert.config import build_task

    cfg = config_of(p["config"])
    sets = evaluation_states(build_task(cfg).workspace, p["sets"])
    starts = np.asarray(p["starts"], dtype=np.float64).reshape(-1, 3)
    names = list(sets) + (["starts"] if len(starts) else [])
    allstates = np.concatenate([sets[k] for k in sets] + ([starts] if len(starts) else []))
    t0 = time.perf_counter()
    mask = satisfiable_mask(cfg, allstates, tuple(p["grid"]))
    out: dict[str, Any] = {"grid": list(p["grid"]), "wall_s": round(time.perf_counter() - t0, 2)}
    i = 0
    for k in names:
        n = len(sets[k]) if k in sets else len(starts)
        out[k] = {"satisfiable": mask[i:i + n].astype(int).tolist(),
                  "fraction": float(mask[i:i + n].mean())}
        i += n
    return out


# -- certify (H6), when available ---------------------------------------------------------------
def _plain(x: Any) -> Any:
    """JSON-ready data from an API result (dataclasses, numpy, mappings, sequences)."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if hasattr(x, "to_dict"):
        return _plain(x.to_dict())
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return x.tolist() if x.size <= 10_000 else {"shape": list(x.shape)}
    if isinstance(x, (np.generic,)):
        return x.item()
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (str, int, float, bool)) or x is None:
        return x
    return repr(x)


def _relative_paths(x: Any, work: Path) -> Any:
    """``x`` with every string that names a path under ``work`` made relative to it, so that a
    job's result (and the archive that holds it) names no directory of the machine it ran on."""
    if isinstance(x, dict):
        return {k: _relative_paths(v, work) for k, v in x.items()}
    if isinstance(x, list):
        return [_relative_paths(v, work) for v in x]
    if isinstance(x, str):
        prefix = str(Path(work).resolve()) + os.sep, str(work) + os.sep
        for pre in prefix:
            if x.startswith(pre):
                return x[len(pre):]
    return x


def _call(fn: Callable, *args: Any, **kwargs: Any) -> Any:
    """Call ``fn`` with the keyword arguments its signature accepts."""
    import inspect

    params = inspect.signature(fn).parameters
    if not any(v.kind is v.VAR_KEYWORD for v in params.values()):
        kwargs = {k: v for k, v in kwargs.items() if k in params}
    return fn(*args, **kwargs)


def _audit(p: Mapping[str, Any], work: Path) -> dict[str, Any]:
    """The theorem audit of ``ltlcert.certify.paper.audit_config`` on the config (its JSON
    and heat map go to ``<work>/audit/<name>/``; the committed ``audit_*`` files are H6's)."""
    fn = certify_api("audit_config")
    if fn is None:
        return {"status": "unavailable", "reason": "ltlcert.certify has no audit_config"}
    from ltlcert.abstraction.grid import Grid

    cfg = config_of(p["config"])
    kwargs: dict[str, Any] = {"grid": Grid(*p["grid"], bounds=tuple(cfg.workspace.bounds)),
                              "out_dir": work / "audit" / cfg.name, "r_gs": p["r_gs"]}
    if p["gammas"] is not None:
        kwargs["gammas"] = p["gammas"]
    res = dict(_call(fn, cfg, **kwargs))
    res.pop("_maps", None)
    for row in res.get("sweep", []):
        row.pop("failing_states", None)
    return {"status": "ok", "result": _relative_paths(_plain(res), work)}


def _crossval(p: Mapping[str, Any], work: Path) -> dict[str, Any]:
    """``ltlcert.certify.crossval`` of a trained run: DDPG against the abstraction's Pmax,
    P_π* and π* as a car controller on the 30 states (JSON and maps in ``<work>/crossval``)."""
    fn = certify_api("crossval")
    if fn is None:
        return {"status": "unavailable", "reason": "ltlcert.certify has no crossval"}
    from ltlcert.abstraction.grid import Grid

    res = _call(fn, work / "runs" / p["run"], grid=Grid(*p["grid"], bounds=tuple(p["bounds"])),
                out_dir=work / "crossval" / p["run"], horizon=int(p["horizon"]),
                map_size=int(p["map_size"]))
    return {"status": "ok", "result": _relative_paths(_plain(res), work)}


JOB_KINDS: dict[str, Callable[[Mapping[str, Any], Path], dict[str, Any]]] = {
    "train": _train, "evaluate": _evaluate, "satisfiable": _satisfiable,
    "audit": _audit, "crossval": _crossval,
}


def _noop(p: Mapping[str, Any], work: Path) -> dict[str, Any]:
    """A job that only echoes its params (tests of the runner and the backends)."""
    return {"echo": json.loads(json.dumps(p)), "pid": __import__("os").getpid()}


JOB_KINDS["noop"] = _noop
