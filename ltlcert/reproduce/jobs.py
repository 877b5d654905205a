"""The job graph of a reproduction: what to run, with which parameters, in which order.

A :class:`Plan` says what a reproduction covers (configs, seeds, budget, evaluation sets,
abstraction grid); :func:`build_jobs` turns it into :class:`Job` s:

* ``satisfiable/<cfg>`` — which evaluation states can satisfy φ at all (abstraction, Pmax > 0);
* ``train/<cfg>/<method>/s<seed>`` — one DDPG run (``ltlcert.rl.train``), resumable; with
  ``batch_seeds = K > 1``, ``train/<cfg>/<method>/s<a>-<b>`` trains seeds a..b as the K
  members of one batched learner (one process, ~1.6× the env-steps/s per core at K = 3);
* ``evaluate/<cfg>/<method>/s<seed>`` — success on the 30 states and on the large set,
  trajectories from the paper's figure start points (after its ``train``);
* ``audit/<cfg>`` and ``crossval/<cfg>/<method>/s<seed>`` — the theorem audit (on the audit
  grid) and the cross-validation (on ``grid``, one row per seed) of ``ltlcert.certify``, when
  that API exists.

A job's ``key`` hashes its kind and parameters (with the config's *content*, not its path),
so a finished job is skipped only when nothing that determines its result has changed.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ltlcert.config import check_seed_range
from ltlcert.errors import ConfigError

__all__ = ["Plan", "Job", "build_jobs", "PAPER_SUCCESS", "PAPER_CONFIGS", "METHODS",
           "resolve_config", "QUICK_LABEL", "quick_plan", "run_name", "topological",
           "seed_groups", "config_dirs"]

METHODS = ("fixed", "uniform")
#: Success rates of the paper (30 initial states): standard method (fixed q_0) and ours.
#: Its percentages are k/30 rounded (76.7% = 23/30), so they are kept as the exact fractions:
#: 23/30 successes meets the paper's "76.7%".
PAPER_SUCCESS: dict[str, dict[str, float]] = {
    "example1": {"fixed": 23 / 30, "uniform": 25 / 30},
    "example2": {"fixed": 4 / 30, "uniform": 19 / 30},
    "example3_case1": {"fixed": 3 / 30, "uniform": 19 / 30},
    "example3_case2": {"fixed": 2 / 30, "uniform": 18 / 30},
}
PAPER_CONFIGS = tuple(PAPER_SUCCESS)
QUICK_LABEL = "QUICK RUN — reduced budget, not the paper's numbers"
#: DDPG overrides of a quick run: small networks so that it takes minutes on 2 cores.
QUICK_DDPG = {"hidden": [64, 64], "learning_starts": 500}


def _repo_root() -> Path:
    return Path(__file__).resolve().parents[2]


def config_dirs() -> tuple[Path, ...]:
    """Where config stems are looked up, in order: ``./experiments``, the source tree's
    ``experiments/`` (a checkout or an editable install), and the configs that a wheel
    installs as ``ltlcert/experiments/`` (setup.py copies ``experiments/*.toml`` there)."""
    return (Path.cwd() / "experiments", _repo_root() / "experiments",
            Path(__file__).resolve().parents[1] / "experiments")


def resolve_config(name: str) -> Path:
    """A config path from a path or a stem (``example1`` → ``experiments/example1.toml``,
    looked up in :func:`config_dirs`)."""
    p = Path(name)
    if p.suffix in (".toml", ".json") and p.exists():
        return p.resolve()
    for base in config_dirs():
        cand = base / f"{name}.toml"
        if cand.exists():
            return cand.resolve()
    raise ConfigError(f"config {name!r}: no such file, and no experiments/{name}.toml; give a "
                      f"path or one of {', '.join(PAPER_CONFIGS)}")


@dataclass(frozen=True)
class Plan:
    """What a reproduction covers. ``None`` budgets mean: the config's own value."""

    configs: tuple[str, ...] = PAPER_CONFIGS
    seeds: int = 3
    steps: int | None = None
    seed0: int = 0
    n_eval: int | None = None           # default: cfg.evaluation.n_initial (30)
    n_tight: int = 1000
    horizon: int | None = None          # default: cfg.evaluation.horizon (600)
    grid: tuple[int, int, int] = (40, 40, 24)
    ddpg: Mapping[str, Any] = field(default_factory=dict)   # overrides of [ddpg]
    # Overrides of other experiment keys, dotted ("reward.kind": "potential"); they enter
    # every job's config (so its key), and nothing when empty (finished jobs keep their keys).
    overrides: Mapping[str, Any] = field(default_factory=dict)
    quick: bool = False
    audit: bool = True
    crossval: bool = True
    audit_grid: tuple[int, int, int] = (24, 24, 12)   # ltlcert.certify.paper.AUDIT_GRID
    audit_gammas: tuple[float, ...] | None = None     # None: the audit's default sweep
    audit_sweep_rg: bool = True         # r_g/10, r_g, 10 r_g (False: the config's r_g only)
    crossval_map: int = 12              # k × k start positions of the cross-validation maps
    batch_seeds: int = 1                # seeds trained together in one batched run
    # stem → K, or the sizes of consecutive groups (1, 2, 3: seeds s0 | s0+1..2 | s0+3..5)
    batch_by_config: Mapping[str, int | tuple[int, ...]] = field(default_factory=dict)
    # Training groups ("example1/uniform/s3-5", as in the train job's id) trained with
    # ddpg.flush_denormals = true although the plan's other groups are not: the only setting
    # that may differ inside a (config, method)'s seeds, since it changes values below
    # 1.2e-38 only (docs/training.md, "Denormals"). It enters those groups' keys and nothing else's.
    flushed_groups: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        # Everything a job would trip over later is checked here, before any job runs.
        if self.seeds < 1:
            raise ConfigError(f"--seeds must be ≥ 1, got {self.seeds}")
        check_seed_range(self.seed0, self.seeds, "--seed0")
        if self.steps is not None and self.steps < 1:
            raise ConfigError(f"--steps must be ≥ 1, got {self.steps}")
        if self.n_tight < 1 or (self.n_eval is not None and self.n_eval < 1):
            raise ConfigError("the evaluation sets need ≥ 1 state each")
        if self.horizon is not None and self.horizon < 2:   # None, not 0, is the default
            raise ConfigError(f"--horizon must be ≥ 2, got {self.horizon}")
        if not self.configs:
            raise ConfigError("--configs names no configuration")
        for key in self.overrides:
            if "." not in key or key.startswith("ddpg."):
                raise ConfigError(f"--set {key}: Plan.overrides takes dotted experiment keys "
                                  "such as reward.kind ([ddpg] keys go to Plan.ddpg)")
        flags = {"--batch-seeds": self.batch_seeds,
                 **{f"--batch-seeds {n}": k for n, k in self.batch_by_config.items()}}
        for flag, k in flags.items():
            sizes = k if isinstance(k, tuple) else (k,)
            if not sizes or any(not isinstance(x, int) or x < 1 for x in sizes):
                raise ConfigError(f"{flag}: must be an integer ≥ 1, got {k!r}")
            if isinstance(k, tuple) and sum(k) != self.seeds:
                raise ConfigError(f"{flag}: the group sizes {'+'.join(map(str, k))} add up "
                                  f"to {sum(k)} seeds, --seeds is {self.seeds}")

    def batch_for(self, stem: str) -> int | tuple[int, ...]:
        """Seeds per batched training run of config ``stem`` (or the group sizes)."""
        k = self.batch_by_config.get(stem, self.batch_seeds)
        return tuple(k) if isinstance(k, (tuple, list)) else int(k)


def seed_groups(seed0: int, seeds: int, k: int | tuple[int, ...]) -> list[tuple[int, ...]]:
    """Seeds seed0 … seed0+seeds−1 in runs of ``k``; the remainder comes *first*, so that
    growing a 1-seed reproduction to 3 seeds with k = 2 keeps the finished seed-0 run
    (groups (0,), (1, 2)). A tuple ``k`` gives the sizes of the groups in order."""
    if isinstance(k, tuple):
        bounds = [seed0 + sum(k[:i]) for i in range(len(k) + 1)]
        return [tuple(range(a, b)) for a, b in zip(bounds[:-1], bounds[1:])]
    rem, s, out = seeds % k, seed0, []
    if rem:
        out.append(tuple(range(s, s + rem)))
        s += rem
    while s < seed0 + seeds:
        out.append(tuple(range(s, s + k)))
        s += k
    return out


def quick_plan(**changes: Any) -> Plan:
    """The ``--quick`` plan: 1 seed, 3,000 steps, small networks, 200 tight states, a
    20×20×12 abstraction, a one-point audit on 10×10×6 — minutes on 2 cores, and labelled as
    such in every output."""
    base = dict(seeds=1, steps=3000, n_tight=200, grid=(20, 20, 12), ddpg=dict(QUICK_DDPG),
                quick=True, audit_grid=(10, 10, 6), audit_gammas=(0.99,), audit_sweep_rg=False,
                crossval_map=4)
    base.update({k: v for k, v in changes.items() if v is not None})
    return Plan(**base)


@dataclass(frozen=True)
class Job:
    """One unit of work. ``params`` is JSON data; ``deps`` are ids of jobs to finish first."""

    id: str
    kind: str
    params: Mapping[str, Any]
    deps: tuple[str, ...] = ()

    @property
    def key(self) -> str:
        """Hash of kind and params: a finished job with the same key is not rerun."""
        text = json.dumps({"kind": self.kind, "params": self.params}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_name(stem: str, method: str, seed: int | str, train_params: Mapping[str, Any]) -> str:
    """Run directory name; the hash covers everything but the step budget, so that a longer
    budget resumes the same run (``train(resume=True)``) instead of starting over."""
    keep = {k: v for k, v in train_params.items() if k != "steps"}
    h = hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:8]
    return f"{stem}-{method}-s{seed}-{h}"


def _config_data(path: Path, overrides: Mapping[str, Any]) -> tuple[dict, int]:
    """The config as data, and the version of its evaluation records: 2 (final automaton
    states, q_0 learning curves), or 3 where the automaton's first accepting edge does not
    satisfy the formula (a recurrence task): version 2 cut every trajectory there, which drew
    nothing of such tasks; 4 where, moreover, such a task succeeds on ≥ 3 completed acceptance
    rounds (``ltlcert.rl.evaluate.RECURRENCE_ROUNDS``) instead of the late-hit criterion.
    Co-safety records are unchanged by 3 and 4, so they keep 2 and the committed evaluations
    of the paper's examples keep their keys."""
    from ltlcert.config import build_task, load_config

    cfg = load_config(path, overrides)
    return cfg.to_dict(), 2 if build_task(cfg).ldba.first_acceptance_satisfies else 4


def build_jobs(plan: Plan) -> list[Job]:
    """The jobs of ``plan``, dependencies before dependants (see the module docstring)."""
    from ltlcert.reproduce.tasks import certify_api
    from ltlcert.rl.ddpg import DDPGConfig

    overrides = {**plan.overrides, **{f"ddpg.{k}": v for k, v in plan.ddpg.items()}}
    overrides["ddpg.threads"] = 1   # one torch thread per worker: jobs run side by side
    jobs: list[Job] = []
    flushed = set(plan.flushed_groups)
    for name in plan.configs:
        path = resolve_config(name)
        stem = path.stem
        data, record_version = _config_data(path, overrides)
        flushed_data = None
        ddpg_values = DDPGConfig.from_dict(data["ddpg"]).to_dict()
        ev = data["evaluation"]
        n_eval = ev["n_initial"] if plan.n_eval is None else plan.n_eval
        horizon = ev["horizon"] if plan.horizon is None else plan.horizon
        sets = {"eval": [n_eval, ev["seed"]], "tight": [plan.n_tight, ev["seed"] + 1]}
        sat_id = f"satisfiable/{stem}"
        jobs.append(Job(sat_id, "satisfiable", {"config": data, "sets": sets,
                                                "starts": ev["starts"], "grid": list(plan.grid)}))
        if plan.audit and certify_api("audit_config") is not None:
            jobs.append(Job(f"audit/{stem}", "audit", {
                "config": data, "grid": list(plan.audit_grid),
                "gammas": None if plan.audit_gammas is None else list(plan.audit_gammas),
                "r_gs": None if plan.audit_sweep_rg else [data["reward"]["r_g"]]}))
        for method in METHODS:
            for group in seed_groups(plan.seed0, plan.seeds, plan.batch_for(stem)):
                gid = f"{stem}/{method}/s{_group_label(group)}"
                d, dv = data, ddpg_values
                if gid in flushed:
                    flushed.discard(gid)
                    if flushed_data is None:
                        flushed_data = _config_data(
                            path, {**overrides, "ddpg.flush_denormals": True})[0]
                    d = flushed_data
                    dv = DDPGConfig.from_dict(d["ddpg"]).to_dict()
                jobs += _run_jobs(plan, stem, d, dv, method, group, sets, horizon,
                                  ev["starts"], record_version)
    if flushed:
        groups = [j.id.removeprefix("train/") for j in jobs if j.kind == "train"]
        raise ConfigError(f"--flush-group {sorted(flushed)[0]}: the plan has no such training "
                          f"group (its groups: {', '.join(groups)})")
    return jobs


def _group_label(group: tuple[int, ...]) -> str:
    """The seed part of a training group's id: "3-5", or "0" for one seed."""
    return f"{group[0]}-{group[-1]}" if len(group) > 1 else str(group[0])


def _run_jobs(plan: Plan, stem: str, data: dict, ddpg_values: dict, method: str,
              group: tuple[int, ...], sets: dict, horizon: int, starts: Any,
              record_version: int) -> list[Job]:
    """train (one run for the seeds of ``group``), then evaluate per seed and crossval per run.
    A one-seed group has exactly the parameters it had before batching existed, so finished
    one-seed jobs keep their keys."""
    from ltlcert.reproduce.tasks import certify_api

    seed, label = group[0], "-".join(map(str, (group[0], group[-1]))) if len(group) > 1 else None
    steps = int(plan.steps or data["training"]["steps"])
    tp: dict[str, Any] = {"config": data, "method": method, "seed": seed, "steps": steps}
    if label:
        tp["n_seeds"] = len(group)
    # The values in force, not only the [ddpg] table: a change of DDPGConfig's
    # defaults must start a new run, not fail to resume an old one.
    tp["run"] = run_name(stem, method, label or seed, {**tp, "ddpg": ddpg_values})
    tid = f"train/{stem}/{method}/s{label or seed}"
    jobs = [Job(tid, "train", tp)]
    for member, s in enumerate(group):
        ep = {"train": tid, "run": tp["run"], "config": data, "method": method, "seed": s,
              "steps": steps, "sets": sets, "horizon": horizon, "starts": starts,
              "record_version": record_version}
        if label:
            ep.update(member=member, seed0=seed, n_seeds=len(group))
        jobs.append(Job(f"evaluate/{stem}/{method}/s{s}", "evaluate", ep, (tid,)))
    if plan.crossval and certify_api("crossval") is not None:
        # On the satisfiability grid, not the audit's coarser one: at 24×24×12, π* of the
        # abstraction steers the car into example 3's 1×1 regions from 3–10% of the states,
        # at 40×40×24 from all of them.
        jobs.append(Job(f"crossval/{stem}/{method}/s{label or seed}", "crossval", {
            "run": tp["run"], "steps": steps, "grid": list(plan.grid),
            "bounds": data["workspace"]["bounds"], "horizon": horizon,
            "map_size": plan.crossval_map,
            # Bumped when the result's shape or meaning changes (2: a row per seed of a
            # batched run; 3: Spearman with average ranks for ties; 4: the critic against
            # the trained, episodic objective; 5: for the potential reward, that objective
            # is the potential reward's — 4 compared its critic with R_p's; R_p runs keep 4),
            # so that finished jobs of the old kind are redone rather than misread.
            "result_version": 5 if data["reward"].get("kind") == "potential" else 4},
            (tid,)))
    return jobs


def topological(jobs: list[Job]) -> list[Job]:
    """``jobs`` ordered so that every job follows its dependencies (ConfigError on a cycle
    or an unknown dependency)."""
    by_id = {j.id: j for j in jobs}
    if len(by_id) != len(jobs):
        raise ConfigError("job ids must be unique")
    out, state = [], {}

    def visit(j: Job, path: tuple[str, ...]) -> None:
        if state.get(j.id) == 2:
            return
        if state.get(j.id) == 1:
            raise ConfigError(f"job graph has a cycle through {' → '.join(path + (j.id,))}")
        state[j.id] = 1
        for d in j.deps:
            if d not in by_id:
                raise ConfigError(f"job {j.id} depends on unknown job {d}")
            visit(by_id[d], path + (j.id,))
        state[j.id] = 2
        out.append(j)

    for j in jobs:
        visit(j, ())
    return out
