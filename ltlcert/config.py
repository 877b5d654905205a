"""Experiment configs: TOML files → frozen dataclasses, validated, round-trippable.

A config file (see ``experiments/*.toml``) has the tables ``[task]``, ``[workspace]`` with
``[workspace.regions]``, ``[reward]``, ``[dynamics]``, ``[episode]``, ``[training]``,
``[evaluation]`` and ``[ddpg]``. Every key is checked: an unknown key or a bad value raises
:class:`ConfigError` naming the dotted key (``reward.r_g must be > 0, got -1``,
``unknown key 'reward.rg' (did you mean 'r_g'?)``). ``[ddpg]`` is kept raw (a dict) and
validated by the rl layer. ``cfg.to_dict()`` gives plain data that ``config_from_dict``
turns back into an equal config; ``save_config`` writes it as TOML or JSON next to a run.

Example
-------
>>> cfg = load_config("experiments/example1.toml", {"reward.r_g": 100})  # doctest: +SKIP
>>> cfg.reward.r_g, cfg.episode.steps_for("fixed")                       # doctest: +SKIP
(100.0, 200)
"""

from __future__ import annotations

import copy
import difflib
import json
import math
import os
import re
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

from ltlcert.errors import ConfigError, LTLSyntaxError
from ltlcert.outputs import atomic_write_text

__all__ = ["ExperimentConfig", "TaskConfig", "WorkspaceConfig", "RewardConfig",
           "DynamicsConfig", "EpisodeConfig", "TrainingConfig", "EvaluationConfig",
           "GuidanceConfig",
           "load_config", "config_from_dict", "save_config", "dump_toml", "parse_override",
           "build_task", "check_seed_range", "SEED_LIMIT", "DT_RANGE",
           "MAX_EPISODE_STEPS"]

_AP_NAME = re.compile(r"^[a-z_][A-Za-z0-9_]*$")
_RUN_NAME = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*$")


# -- value checkers ---------------------------------------------------------------------------
#: Seeds go to torch.manual_seed, which takes 64 bits; 2**63 also keeps seed + k a signed
#: 64-bit value as written to results.
SEED_LIMIT = 2 ** 63


def check_seed_range(first: int, count: int, what: str) -> None:
    """Seeds ``first`` … ``first + count − 1`` must lie in [0, 2**63)."""
    if not 0 <= first <= SEED_LIMIT - count:
        raise ConfigError(f"{what} must lie in [0, 2**63 - seeds], got {first} "
                          f"(with {count} seed(s))")


def _num(key: str, x: Any) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not is_finite_number(x):
        raise ConfigError(f"{key} must be a finite number, got {short_repr(x)}")
    return float(x)


def is_finite_number(x: int | float) -> bool:
    """Finite as a float: an integer beyond float's range (TOML reads any number of digits)
    is not, where math.isfinite would raise OverflowError."""
    try:
        return math.isfinite(x)
    except OverflowError:
        return False


def short_repr(x: Any) -> str:
    """``repr(x)``, cut to 40 characters with its length when longer than 60 (error messages)."""
    text = repr(x)
    return text if len(text) <= 60 else f"{text[:40]}... ({len(text)} characters)"


def _int(key: str, x: Any) -> int:
    if isinstance(x, float) and x.is_integer():
        x = int(x)
    if isinstance(x, bool) or not isinstance(x, int):
        raise ConfigError(f"{key} must be an integer, got {x!r}")
    return x


def _str(key: str, x: Any) -> str:
    if not isinstance(x, str):
        raise ConfigError(f"{key} must be a string, got {x!r}")
    return x


def _bool(key: str, x: Any) -> bool:
    if not isinstance(x, bool):
        raise ConfigError(f"{key} must be true or false, got {x!r}")
    return x


def _choice(key: str, x: Any, options: tuple[str, ...]) -> str:
    if _str(key, x) not in options:
        raise ConfigError(f"{key} must be one of {', '.join(map(repr, options))}, got {x!r}")
    return x


def _need(key: str, ok: bool, what: str, x: Any) -> None:
    if not ok:
        if isinstance(x, float) and x.is_integer():
            x = int(x)  # "got -1", as the user wrote it
        raise ConfigError(f"{key} must be {what}, got {x!r}")


#: Physical range of the simulation step Δt (s). The car moves at most ~1.1 units per second
#: (|v| ≤ 1, U = [-1, 1]²) and the automaton reads the label of each visited state only, so
#: above 1 s a step can jump across the paper's 1 × 1 regions; below 1 ms the paper's 600-step
#: horizon covers 0.6 s, in which no goal is reachable.
DT_RANGE = (1e-3, 1.0)
#: Longest episode or evaluation horizon, in steps: 500× the paper's 200-step episodes. The
#: evaluation keeps every trajectory ((states, horizon + 1, 3) floats), so 10**18 would be
#: an out-of-memory error far from the config key that caused it.
MAX_EPISODE_STEPS = 100_000


def _steps(key: str, x: Any, low: int) -> int:
    n = _int(key, x)
    _need(key, low <= n <= MAX_EPISODE_STEPS, f"in [{low}, {MAX_EPISODE_STEPS:,}] steps", n)
    return n


def _vec(key: str, x: Any, n: int) -> tuple[float, ...]:
    if not isinstance(x, (list, tuple)) or len(x) != n:
        raise ConfigError(f"{key} must be a list of {n} numbers, got {x!r}")
    return tuple(_num(f"{key}[{i}]", v) for i, v in enumerate(x))


def _box(key: str, x: Any) -> tuple[float, float, float, float]:
    b = _vec(key, x, 4)
    if not (b[0] < b[1] and b[2] < b[3]):
        raise ConfigError(f"{key} must be [xmin, xmax, ymin, ymax] with xmin < xmax and "
                          f"ymin < ymax, got {list(b)}")
    return b


# -- sections ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class TaskConfig:
    formula: str
    """The LTL formula φ in Spot syntax; its atomic propositions are region names."""
    max_states: int = 10_000
    """Bound on the translated LDBA's size (TranslationLimitError beyond it)."""

    @classmethod
    def parse(cls, d: dict, key: str) -> "TaskConfig":
        f = _str(f"{key}.formula", d["formula"])
        from ltlcert.ltl import parse

        try:
            parse(f)
        except LTLSyntaxError as e:
            raise ConfigError(f"{key}.formula does not parse: {e}") from e
        n = _int(f"{key}.max_states", d.get("max_states", 10_000))
        _need(f"{key}.max_states", n >= 1, "≥ 1", n)
        return cls(f, n)


@dataclass(frozen=True)
class WorkspaceConfig:
    bounds: tuple[float, float, float, float] = (-5.0, 5.0, -5.0, 5.0)
    """[xmin, xmax, ymin, ymax] of the plane the car lives in (the paper: [-5, 5]²)."""
    regions: tuple[tuple[str, tuple[float, float, float, float]], ...] = ()
    """Named closed boxes [xmin, xmax, ymin, ymax]; names are atomic propositions."""

    @classmethod
    def parse(cls, d: dict, key: str) -> "WorkspaceConfig":
        bounds = _box(f"{key}.bounds", d.get("bounds", [-5.0, 5.0, -5.0, 5.0]))
        regs = d.get("regions", {})
        if not isinstance(regs, dict):
            raise ConfigError(f"{key}.regions must be a table of name = [xmin, xmax, ymin, "
                              f"ymax], got {regs!r}")
        out = []
        for name, b in regs.items():
            if not _AP_NAME.match(name):
                raise ConfigError(f"{key}.regions.{name}: a region name must be an atomic "
                                  "proposition (lowercase letter or _ then letters, digits, _)")
            out.append((name, _box(f"{key}.regions.{name}", b)))
        return cls(bounds, tuple(out))

    def to_dict(self) -> dict:
        return {"bounds": list(self.bounds), "regions": {k: list(v) for k, v in self.regions}}


@dataclass(frozen=True)
class RewardConfig:
    r_g: float = 50.0
    """Reward of a marked edge (Eq. (R_p))."""
    r_n: float = -0.1
    """Factor of the distance d(s, E) on unmarked edges."""
    r_d: float = -10.0
    """Reward on entering a trap."""
    distance_from: str = "s"
    """Measure d from the current state "s" (default) or the next state "s_next"."""
    kind: str = "paper"
    """"paper": R_p (Eq. R_p); "potential": r_g (1 − γ_B) on progress edges only, discount
    γ_B = 1 − √(1 − γ) there, plus potential-based shaping carrying R_p's guidance
    (``ltlcert.automata.reward_kinds``, proofs/theorem.md §5). r_d is not paid."""
    shaping: float = 1.0
    """The potential reward's shaping scale κ (Φ = κ r_g (levels done − d/D)/(H + 1),
    ``ltlcert.automata.reward_kinds``; 1: Φ spans the optimal value's range [0, r_g]);
    0: none."""
    distance: str = "euclidean"
    """d(x, E) of the guidance (R_p's r_n d and Φ): "euclidean" (the paper's) or "geodesic",
    the shortest path to E that enters no position whose label leads to a trap
    (``ltlcert.envs.geodesic``)."""

    @classmethod
    def parse(cls, d: dict, key: str) -> "RewardConfig":
        r_g = _num(f"{key}.r_g", d.get("r_g", 50.0))
        r_n = _num(f"{key}.r_n", d.get("r_n", -0.1))
        r_d = _num(f"{key}.r_d", d.get("r_d", -10.0))
        _need(f"{key}.r_g", r_g > 0, "> 0", r_g)
        _need(f"{key}.r_n", r_n <= 0, "≤ 0", r_n)
        _need(f"{key}.r_d", r_d <= r_n, f"≤ reward.r_n = {r_n} (the paper: r_d < r_n < 0)", r_d)
        df = _choice(f"{key}.distance_from", d.get("distance_from", "s"), ("s", "s_next"))
        from ltlcert.automata.reward_kinds import REWARD_KINDS

        kind = _choice(f"{key}.kind", d.get("kind", "paper"), REWARD_KINDS)
        shaping = _num(f"{key}.shaping", d.get("shaping", 1.0))
        _need(f"{key}.shaping", shaping >= 0, "≥ 0", shaping)
        if kind == "paper" and "shaping" in d:
            raise ConfigError(f"{key}.shaping applies to reward.kind = 'potential' only "
                              f"(reward.kind is 'paper')")
        from ltlcert.envs.task import DISTANCES

        distance = _choice(f"{key}.distance", d.get("distance", "euclidean"), DISTANCES)
        return cls(r_g, r_n, r_d, df, kind, shaping, distance)

    def to_dict(self) -> dict:
        out = {"r_g": self.r_g, "r_n": self.r_n, "r_d": self.r_d,
               "distance_from": self.distance_from}
        if self.kind != "paper":   # absent when default: finished runs keep their job keys
            out["kind"] = self.kind
            out["shaping"] = self.shaping
        if self.distance != "euclidean":   # likewise
            out["distance"] = self.distance
        return out


@dataclass(frozen=True)
class DynamicsConfig:
    dt: float = 0.1
    """Simulation step Δt in seconds."""
    integrator: str = "rk4"
    """"rk4" (default), "euler" or "exact"."""

    @classmethod
    def parse(cls, d: dict, key: str) -> "DynamicsConfig":
        dt = _num(f"{key}.dt", d.get("dt", 0.1))
        lo, hi = DT_RANGE
        _need(f"{key}.dt", lo <= dt <= hi, f"in [{lo}, {hi}] seconds (the paper: 0.1)", dt)
        return cls(dt, _choice(f"{key}.integrator", d.get("integrator", "rk4"),
                               ("rk4", "euler", "exact")))


@dataclass(frozen=True)
class EpisodeConfig:
    max_steps: int = 200
    """Training episode length (the paper's method)."""
    max_steps_fixed: int | None = None
    """Episode length for q_init = "fixed" (the standard method) if different."""
    q_init: str = "uniform"
    """Default q_init strategy ("uniform": the paper's method; "fixed": q_0)."""
    end_on_acceptance: bool = True
    """End a training episode (terminated, no bootstrap) on the step that completes an
    acceptance round, as the paper's Algorithm 2 ("while V[i] = 1 for some i"); false: run to
    ``max_steps`` with V reset after each round (docs/deviations.md). Evaluation always runs
    the full horizon."""
    on_regress: str = "ignore"
    """Training only: what a *regression* edge does — an unmarked edge to a state farther
    from every pending acceptance set (its Algorithm-1 sweep grows), i.e. progress is lost,
    as when example 3 enters c after b. "ignore": the paper's R_p (r_n · d); "penalize":
    pay r_d; "trap": pay r_d and end the episode, like a trap. The paper does the latter in
    example 3 ("we assign r_d = −10 if this happens"); it also removes the lure cycles of
    proofs/findings.md F1 from training (docs/deviations.md)."""

    def steps_for(self, q_init: str) -> int:
        """The episode length of a method (``max_steps_fixed`` applies to "fixed")."""
        if q_init == "fixed" and self.max_steps_fixed is not None:
            return self.max_steps_fixed
        return self.max_steps

    @classmethod
    def parse(cls, d: dict, key: str) -> "EpisodeConfig":
        n = _steps(f"{key}.max_steps", d.get("max_steps", 200), 1)
        nf = d.get("max_steps_fixed")
        if nf is not None:
            nf = _steps(f"{key}.max_steps_fixed", nf, 1)
        from ltlcert.envs.product_env import Q_INIT_STRATEGIES

        q = _choice(f"{key}.q_init", d.get("q_init", "uniform"), tuple(sorted(Q_INIT_STRATEGIES)))
        end = _bool(f"{key}.end_on_acceptance", d.get("end_on_acceptance", True))
        from ltlcert.envs.product_env import REGRESS_MODES

        reg = _choice(f"{key}.on_regress", d.get("on_regress", "ignore"), REGRESS_MODES)
        return cls(n, nf, q, end, reg)

    def to_dict(self) -> dict:
        out = {"max_steps": self.max_steps, "q_init": self.q_init,
               "end_on_acceptance": self.end_on_acceptance}
        if self.max_steps_fixed is not None:
            out["max_steps_fixed"] = self.max_steps_fixed
        if self.on_regress != "ignore":   # absent when default: older runs keep their keys
            out["on_regress"] = self.on_regress
        return out


@dataclass(frozen=True)
class TrainingConfig:
    steps: int = 1_000_000
    """Environment steps per training run (the paper: 1,000,000)."""
    seed: int = 0
    """Seed of the run (environment streams, networks, noise)."""

    @classmethod
    def parse(cls, d: dict, key: str) -> "TrainingConfig":
        steps = _int(f"{key}.steps", d.get("steps", 1_000_000))
        _need(f"{key}.steps", steps >= 1, "≥ 1", steps)
        seed = _int(f"{key}.seed", d.get("seed", 0))
        _need(f"{key}.seed", seed >= 0, "≥ 0", seed)
        return cls(steps, seed)


@dataclass(frozen=True)
class EvaluationConfig:
    n_initial: int = 30
    """Number of fixed initial states (seeded, in the free workspace)."""
    horizon: int = 600
    """Steps a closed-loop trace may take to satisfy the formula (the same for all methods)."""
    seed: int = 0
    """Seed of the initial states (``ltlcert.envs.initial_states``)."""
    starts: tuple[tuple[float, float, float], ...] = ()
    """The start states (x, y, θ) of the paper's trajectory figures."""

    @classmethod
    def parse(cls, d: dict, key: str) -> "EvaluationConfig":
        n = _int(f"{key}.n_initial", d.get("n_initial", 30))
        h = _steps(f"{key}.horizon", d.get("horizon", 600), 1)
        seed = _int(f"{key}.seed", d.get("seed", 0))
        _need(f"{key}.n_initial", n >= 1, "≥ 1", n)
        _need(f"{key}.seed", seed >= 0, "≥ 0", seed)
        starts = d.get("starts", [])
        if not isinstance(starts, list):
            raise ConfigError(f"{key}.starts must be a list of [x, y, theta], got {starts!r}")
        return cls(n, h, seed, tuple(_vec(f"{key}.starts[{i}]", s, 3)
                                     for i, s in enumerate(starts)))

    def to_dict(self) -> dict:
        return {"n_initial": self.n_initial, "horizon": self.horizon, "seed": self.seed,
                "starts": [list(s) for s in self.starts]}


@dataclass(frozen=True)
class GuidanceConfig:
    """Guidance of training by the exact solution of the car's grid abstraction
    (``ltlcert.rl.guidance``, docs/guidance.md). Every lever is off by default, so the
    paper's runs stay what they are; the table is absent from ``to_dict`` while all are off
    (older runs keep their job keys)."""

    grid: tuple[int, int, int] = (40, 40, 24)
    """Cells (nx, ny, nθ) of the abstraction that is solved."""
    hold: int = 3
    """Δt steps per abstract step (the abstraction's zero-order hold)."""
    shaping: float = 0.0
    """Scale of the potential-based shaping Γ·Φ(x′) − Φ(x), Φ the exact optimal value of
    the trained objective on the abstraction, interpolated trilinearly; 0: off."""
    demo_steps: int = 0
    """Transitions per seed of the abstraction controller driving the car, kept in a
    demonstration buffer of their own (DDPGfD); 0: none."""
    demo_share: float = 0.0
    """Share of every minibatch drawn from the demonstration buffer."""
    bc_steps: int = 0
    """Behaviour-cloning updates of the actor on the demonstrations before training."""
    bc_weight: float = 0.0
    """Weight λ of a behaviour-cloning term kept in the actor's loss during training, on the
    demonstration rows whose action the critic prefers (Q-filter, Nair et al. 2018); 0: none."""
    explore: float = 0.0
    """Probability, per step and seed, that the behaviour policy takes the abstraction
    controller's action instead of the actor's plus noise."""
    explore_steps: int = 0
    """Steps over which ``explore`` decays linearly to 0 (0: it stays constant)."""

    @property
    def active(self) -> bool:
        return bool(self.shaping or self.demo_steps or self.explore or self.bc_steps)

    @classmethod
    def parse(cls, d: dict, key: str) -> "GuidanceConfig":
        grid = d.get("grid", [40, 40, 24])
        if not isinstance(grid, (list, tuple)) or len(grid) != 3:
            raise ConfigError(f"{key}.grid must be a list [nx, ny, ntheta], got {grid!r}")
        grid = tuple(_int(f"{key}.grid[{i}]", g) for i, g in enumerate(grid))
        for i, g in enumerate(grid):
            _need(f"{key}.grid[{i}]", 2 <= g <= 400, "in [2, 400]", g)
        hold = _int(f"{key}.hold", d.get("hold", 3))
        _need(f"{key}.hold", 1 <= hold <= 100, "in [1, 100]", hold)
        shaping = _num(f"{key}.shaping", d.get("shaping", 0.0))
        _need(f"{key}.shaping", 0 <= shaping <= 100, "in [0, 100]", shaping)
        counts = {}
        for name in ("demo_steps", "bc_steps", "explore_steps"):
            counts[name] = _int(f"{key}.{name}", d.get(name, 0))
            _need(f"{key}.{name}", 0 <= counts[name] <= 10_000_000, "in [0, 10,000,000]",
                  counts[name])
        share = _num(f"{key}.demo_share", d.get("demo_share", 0.0))
        _need(f"{key}.demo_share", 0 <= share < 1, "in [0, 1)", share)
        explore = _num(f"{key}.explore", d.get("explore", 0.0))
        _need(f"{key}.explore", 0 <= explore <= 1, "in [0, 1]", explore)
        if (share > 0) != (counts["demo_steps"] > 0):
            raise ConfigError(f"{key}.demo_share and {key}.demo_steps go together: got "
                              f"demo_share = {share}, demo_steps = {counts['demo_steps']}")
        bc_weight = _num(f"{key}.bc_weight", d.get("bc_weight", 0.0))
        _need(f"{key}.bc_weight", 0 <= bc_weight <= 1000, "in [0, 1000]", bc_weight)
        if (counts["bc_steps"] or bc_weight) and not counts["demo_steps"]:
            raise ConfigError(f"{key}.bc_steps and {key}.bc_weight clone the demonstrations: "
                              f"set {key}.demo_steps > 0 too")
        return cls(grid=grid, hold=hold, shaping=shaping, demo_steps=counts["demo_steps"],
                   demo_share=share, bc_steps=counts["bc_steps"], bc_weight=bc_weight,
                   explore=explore, explore_steps=counts["explore_steps"])

    def to_dict(self) -> dict:
        out = {"grid": list(self.grid), "hold": self.hold, "shaping": self.shaping,
               "demo_steps": self.demo_steps, "demo_share": self.demo_share,
               "bc_steps": self.bc_steps, "explore": self.explore,
               "explore_steps": self.explore_steps}
        if self.bc_weight:    # absent when 0: the screening runs before it keep their keys
            out["bc_weight"] = self.bc_weight
        return out


_SECTIONS = {"task": TaskConfig, "workspace": WorkspaceConfig, "reward": RewardConfig,
             "dynamics": DynamicsConfig, "episode": EpisodeConfig, "training": TrainingConfig,
             "evaluation": EvaluationConfig, "guidance": GuidanceConfig}
_TOP_KEYS = ("name", "description", *_SECTIONS, "ddpg")
_SUBKEYS = {"workspace": ("bounds", "regions"), "task": ("formula", "max_states"),
            "episode": ("max_steps", "max_steps_fixed", "q_init", "end_on_acceptance",
                        "on_regress"),
            "evaluation": ("n_initial", "horizon", "seed", "starts")}


@dataclass(frozen=True)
class ExperimentConfig:
    """One experiment: a task in a workspace, reward, dynamics, episodes, training, evaluation.

    ``ddpg`` is the raw ``[ddpg]`` table (validated by the rl layer); treat it as read-only.
    """

    name: str
    task: TaskConfig
    workspace: WorkspaceConfig = field(default_factory=WorkspaceConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)
    ddpg: dict = field(default_factory=dict)
    description: str = ""

    def to_dict(self) -> dict:
        """Plain nested data (TOML/JSON-ready); ``config_from_dict`` inverts it."""
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for sec in _SECTIONS:
            obj = getattr(self, sec)
            if sec == "guidance" and not obj.active:   # absent when off: job keys stay
                continue
            out[sec] = obj.to_dict() if hasattr(obj, "to_dict") else {
                f.name: getattr(obj, f.name) for f in fields(obj)}
        out["ddpg"] = copy.deepcopy(self.ddpg)
        return out


def _check_keys(d: Mapping, allowed: tuple[str, ...], prefix: str) -> None:
    for k in d:
        if k not in allowed:
            near = difflib.get_close_matches(k, allowed, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else \
                f" (known: {', '.join(allowed)})"
            raise ConfigError(f"unknown key '{prefix}{k}'{hint}")


def _check_table(value: Any, key: str, source: str | None) -> None:
    # Before any ``in`` or key iteration: on a list, string or number those crash with a
    # TypeError or report the characters of a string as unknown keys.
    if not isinstance(value, Mapping):
        where = f" in {source}" if source else ""
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
        raise ConfigError(f"{key} must be a table, got {type(value).__name__} {shown}{where}")


def config_from_dict(data: Mapping, source: str | None = None) -> ExperimentConfig:
    """Validate plain data (a parsed TOML file) into an :class:`ExperimentConfig`."""
    _check_table(data, "the config (its top level)", source)
    _check_keys(data, _TOP_KEYS, "")
    _check_table(data.get("task", {}), "'task'", source)
    if "task" not in data or "formula" not in data["task"]:
        raise ConfigError("missing key 'task.formula'" + (f" in {source}" if source else ""))
    parts: dict[str, Any] = {}
    for sec, cls in _SECTIONS.items():
        d = data.get(sec, {})
        if not isinstance(d, dict):
            raise ConfigError(f"'{sec}' must be a table, got {d!r}")
        allowed = _SUBKEYS.get(sec, tuple(f.name for f in fields(cls)))
        _check_keys(d, allowed, f"{sec}.")
        parts[sec] = cls.parse(d, sec)
    ddpg = data.get("ddpg", {})
    if not isinstance(ddpg, dict):
        raise ConfigError(f"'ddpg' must be a table, got {ddpg!r}")
    name = _str("name", data.get("name", Path(source).stem if source else "experiment"))
    if not _RUN_NAME.match(name):      # it becomes part of the default run directory
        raise ConfigError(f"name {name!r}: use letters, digits, '_', '-' and '.' only, not "
                          f"starting with '.' (it names the run directories)")
    cfg = ExperimentConfig(name=name, ddpg=copy.deepcopy(dict(ddpg)),
                           description=_str("description", data.get("description", "")),
                           **parts)
    _check_regions(cfg)
    if cfg.reward.kind == "potential" and cfg.episode.on_regress != "ignore":
        raise ConfigError(f"episode.on_regress = {cfg.episode.on_regress!r} is a patch of R_p's "
                          "lure cycles; with reward.kind = 'potential' no cycle pays, so "
                          "set episode.on_regress = 'ignore'")
    return cfg


def _check_regions(cfg: ExperimentConfig) -> None:
    """The formula may only name regions of the workspace, every region must meet the
    workspace, and the evaluation's start points must lie in its free part (outside every
    region, like every sampled start; fails before training)."""
    from ltlcert.envs.task import check_formula_regions
    from ltlcert.envs.workspace import Workspace

    x0, x1, y0, y1 = cfg.workspace.bounds
    for name, (a0, a1, b0, b1) in cfg.workspace.regions:
        if a0 > x1 or a1 < x0 or b0 > y1 or b1 < y0:
            raise ConfigError(f"workspace.regions.{name}: the box lies outside the workspace "
                              f"bounds {list(cfg.workspace.bounds)}: the car can never reach it")
    ws = Workspace(cfg.workspace.bounds, dict(cfg.workspace.regions))
    for i, (x, y, _) in enumerate(cfg.evaluation.starts):
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise ConfigError(f"evaluation.starts[{i}]: ({x}, {y}) lies outside the workspace "
                              f"bounds {list(cfg.workspace.bounds)}")
        inside = [n for n, (a0, a1, b0, b1) in cfg.workspace.regions
                  if a0 <= x <= a1 and b0 <= y <= b1]
        if inside:   # the same closed boxes as Workspace.free_mask
            raise ConfigError(f"evaluation.starts[{i}]: ({x}, {y}) lies inside region "
                              f"{inside[0]!r} {dict(cfg.workspace.regions)[inside[0]]}; start "
                              f"states must be in the free workspace, as every sampled start is")
    check_formula_regions(cfg.task.formula, ws)


def parse_override(text: str) -> tuple[str, Any]:
    """``"reward.r_g=100"`` → ("reward.r_g", 100); the value is read as TOML, else a string."""
    if "=" not in text:
        raise ConfigError(f"an override is KEY=VALUE (e.g. reward.r_g=100), got {text!r}")
    key, value = (s.strip() for s in text.split("=", 1))
    try:
        return key, tomllib.loads(f"v = {value}")["v"]
    except (ValueError, RecursionError):    # not TOML (a deep [[[…]]], 4,300+ digits)
        return key, value


def _apply_overrides(data: dict, overrides: Mapping[str, Any] | None) -> dict:
    data = copy.deepcopy(data)
    for dotted, value in (overrides or {}).items():
        *path, last = dotted.split(".")
        node = data
        for p in path:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise ConfigError(f"override {dotted!r}: {p!r} is not a table")
        node[last] = value
    return data


def shipped_config(p: Path) -> Path:
    """``p`` itself if it is a file, or else the shipped config of that name, if any."""
    if p.is_file() or p.suffix not in ("", ".toml") or p.parent not in (
            Path("."), Path("experiments")):
        return p
    from ltlcert.reproduce.jobs import config_dirs   # the one list of config directories

    for base in config_dirs():
        if (base / f"{p.stem}.toml").is_file():
            return base / f"{p.stem}.toml"
    return p


def load_config(path: str | os.PathLike, overrides: Mapping[str, Any] | None = None
                ) -> ExperimentConfig:
    """Read a TOML (or JSON) experiment config; ``overrides`` maps dotted keys to values.

    ``path`` may name a shipped config: ``example1``, ``example1.toml`` or
    ``experiments/example1.toml`` that is not a file here is looked up where ``ltlcert
    reproduce`` finds its configs (``./experiments``, the checkout, the installed package)."""
    from ltlcert.inputs import MAX_CONFIG_BYTES, check_depth, read_text

    p = shipped_config(Path(path))
    # TOML and JSON files are UTF-8 by definition; size and nesting are capped before parsing
    fail = lambda m: ConfigError(f"{p}: {m}")  # noqa: E731
    text = read_text(p, MAX_CONFIG_BYTES, fail, "config")
    check_depth(text, fail)
    try:
        data = json.loads(text) if p.suffix == ".json" else tomllib.loads(text)
    except (ValueError, RecursionError) as e:   # decode errors; int() of 4,300+ digits
        raise ConfigError(f"{p}: not valid {'JSON' if p.suffix == '.json' else 'TOML'}: {e}"
                          ) from e
    _check_table(data, "the config (its top level)", str(p))   # overrides index into it
    return config_from_dict(_apply_overrides(data, overrides), source=str(p))


# -- writing ----------------------------------------------------------------------------------
def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else
                                                 ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise ConfigError(f"cannot write {type(v).__name__} value {v!r} as TOML")


def dump_toml(data: Mapping, _prefix: str = "") -> str:
    """A small TOML writer for nested dicts of scalars and lists (no None)."""
    lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict)]
    for k, v in data.items():
        if isinstance(v, dict):
            name = f"{_prefix}{_toml_key(k)}"
            lines.append(f"\n[{name}]")
            body = dump_toml(v, name + ".")
            if body:
                lines.append(body)
    return "\n".join(lines).lstrip("\n")


def save_config(cfg: ExperimentConfig, path: str | os.PathLike) -> Path:
    """Write ``cfg.to_dict()`` atomically as TOML (``.toml``) or JSON (any other suffix)."""
    p = Path(path)
    d = cfg.to_dict()
    text = dump_toml(d) + "\n" if p.suffix == ".toml" else json.dumps(d, indent=2) + "\n"
    return atomic_write_text(p, text)


def build_task(cfg: ExperimentConfig):
    """The :class:`~ltlcert.envs.task.Task` of a config (translate + annotate over Σ_W)."""
    from ltlcert.envs.task import build_task as _build

    return _build(cfg)
