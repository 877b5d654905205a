"""When does a training run first reach a target success rate? (``benchmarks/time_to_success.py``)

A committed run directory (``…/runs/<run>/`` with ``config.json`` and ``progress.csv``) records,
every ``progress_every`` steps and per member (seed), the success of the current actor on the
config's 30 evaluation states from q₀ (``ltlcert.rl.train``). For each seed the first step at
which that rate reaches the target — the paper's rate of its (config, method), or
:data:`PATROL_GOAL` for the patrol — is read off, and turned into wall minutes by the run's
average rate (its ``wall_s`` over its steps, from the job record when the archive has one:
wall times depend on the machine's load, so they are indications, the steps are exact).
Seeds are grouped by (config, method, variant), the variant being the experiment the run
belongs to (its archive's folder: ``reproduction`` for the paper's) and the run's ``[guidance]``
levers; a group's median counts a seed that never reaches the target as ∞.
"""

from __future__ import annotations

import csv
import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from statistics import median

__all__ = ["SeedTime", "GroupTime", "seed_times", "group_times", "variant_of",
           "target_rate", "PATROL_GOAL", "format_table", "BASELINE"]

#: The patrol's goal (3 completed rounds, no c, on the 30 states): not in the paper.
PATROL_GOAL = 0.8


@dataclass(frozen=True)
class SeedTime:
    config: str
    method: str
    variant: str
    seed: int
    target: float
    step: int | None            # first step with rate ≥ target; None: never
    minutes: float | None       # the same in wall minutes (None: never, or no wall time)
    last_step: int


@dataclass
class GroupTime:
    config: str
    method: str
    variant: str
    target: float
    seeds: list[SeedTime] = field(default_factory=list)

    @property
    def median_step(self) -> float:
        return median([s.step if s.step is not None else math.inf for s in self.seeds])

    @property
    def median_minutes(self) -> float | None:
        if any(s.step is not None and s.minutes is None for s in self.seeds):
            return None
        return median([s.minutes if s.minutes is not None else math.inf for s in self.seeds])

    @property
    def never(self) -> list[int]:
        return [s.seed for s in self.seeds if s.step is None]


def target_rate(config: str, method: str) -> float | None:
    """The paper's success rate of (config, method), :data:`PATROL_GOAL` for the patrol."""
    from ltlcert.reproduce.jobs import PAPER_SUCCESS

    if config.startswith("example5_patrol"):
        return PATROL_GOAL
    return PAPER_SUCCESS.get(config, {}).get(method)


def variant_of(meta: dict) -> str:
    """``unguided``, or the run's active ``[guidance]`` levers as they act, e.g. ``shaping=1
    explore=0.5→0/200,000``: an exploration that decays to 0 after one step is none, and a
    probability ≥ 1 that never decays is ``controller always``; the reward kind is added when
    it is not R_p, and the CAPS smoothness term where it is on."""
    exp = meta.get("experiment", {})
    g = exp.get("guidance") or {}
    parts = []
    if g.get("shaping"):
        parts.append(f"shaping={g['shaping']:g}")
    p, n = g.get("explore", 0), int(g.get("explore_steps", 0))
    if p and n == 1:
        pass                     # p (1 − t)⁺: the first step only, no guided exploration
    elif p >= 1 and not n:
        parts.append("controller always")
    elif p:
        parts.append(f"explore={p:g}" + (f"→0/{n:,}" if n else ""))
    if g.get("demo_steps"):
        parts.append(f"demos={g['demo_steps']:,}@{g.get('demo_share', 0):g}"
                     + (f"+bc{g['bc_steps']:,}" if g.get("bc_steps") else "")
                     + (f"+qfilter{g['bc_weight']:g}" if g.get("bc_weight") else ""))
    if g and tuple(g.get("grid", (40, 40, 24))) != (40, 40, 24):
        parts.append("grid=" + "x".join(str(int(x)) for x in g["grid"]))
    caps = (meta.get("ddpg") or {}).get("smoothness")
    if caps:                     # the CAPS term changes the training too (issue 27)
        parts.append(f"caps={caps:g}/σ{(meta.get('ddpg') or {}).get('smoothness_sigma', 0.05):g}")
    kind = exp.get("reward", {}).get("kind", "paper")
    label = " ".join(parts) or "unguided"
    return label if kind == "paper" else f"{label} [{kind}]"


def _wall_seconds(run_dir: Path, meta: dict) -> float | None:
    """The run's wall time: ``wall_s`` of config.json's totals, else of the archive's job
    record naming this run (``jobs/train/**/result.json``), else None."""
    total = (meta.get("totals") or {}).get("wall_s") or meta.get("wall_s")
    if total:
        return float(total)
    return _train_walls(run_dir.parent.parent / "jobs" / "train").get(run_dir.name)


@functools.lru_cache(maxsize=None)
def _train_walls(jobs: Path) -> dict[str, float]:
    """Run name → wall seconds of an archive's training job records, read once per archive
    (a table of many runs would otherwise rescan them for each run)."""
    walls: dict[str, float] = {}
    for res in sorted(jobs.glob("**/result.json")) if jobs.is_dir() else ():
        try:
            rec = json.loads(res.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        if isinstance(rec, dict) and isinstance(rec.get("run"), str) and rec.get("wall_s"):
            walls.setdefault(rec["run"], float(rec["wall_s"]))
    return walls


def seed_times(run_dir: str | Path, target: float | None = None, experiment: str = ""
               ) -> list[SeedTime]:
    """One :class:`SeedTime` per member of a run directory (its ``progress.csv``), labelled
    ``experiment`` and the run's levers."""
    run_dir = Path(run_dir)
    meta = json.loads((run_dir / "config.json").read_text())
    config = meta["experiment"]["name"]
    method = meta["method"]
    target = target_rate(config, method) if target is None else target
    if target is None:
        return []
    with open(run_dir / "progress.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    wall = _wall_seconds(run_dir, meta)
    steps = int(meta["steps"])
    out = []
    for seed in sorted({int(r["seed"]) for r in rows}):
        mine = sorted((int(r["step"]), float(r["rate"])) for r in rows if int(r["seed"]) == seed)
        hit = next((s for s, rate in mine if rate >= target - 1e-9), None)
        minutes = None if hit is None or wall is None else hit * wall / steps / 60
        label = variant_of(meta)
        label = f"{experiment}: {label}" if experiment else label
        out.append(SeedTime(config, method, label, seed, target, hit, minutes,
                            mine[-1][0] if mine else 0))
    return out


def group_times(run_dirs) -> list[GroupTime]:
    """The seeds of many (run directory, experiment label) pairs grouped by (config, method,
    variant)."""
    groups: dict[tuple[str, str, str], GroupTime] = {}
    for d, experiment in run_dirs:
        for s in seed_times(d, experiment=experiment):
            key = (s.config, s.method, s.variant)
            groups.setdefault(key, GroupTime(*key, s.target)).seeds.append(s)
    return [groups[k] for k in sorted(groups)]


def _fmt(x: float | None, unit: str = "") -> str:
    if x is None:
        return "–"
    return "never" if math.isinf(x) else f"{x:,.0f}{unit}"


BASELINE = "reproduction: unguided"


def format_table(groups: list[GroupTime], baseline: str = BASELINE) -> str:
    """Markdown: per (config, method), the ``baseline`` group first, then every other variant
    with its median step relative to the baseline's."""
    lines = ["| config | method | variant | target | seeds | trained | median step "
             "| median wall min | never reach | vs reproduction |",
             "|---|---|---|---:|---:|---:|---:|---:|---|---:|"]
    base = {(g.config, g.method): g for g in groups if g.variant == baseline}
    order = sorted(groups, key=lambda g: (g.config, g.method, g.variant != baseline,
                                          g.variant))
    for g in order:
        b = base.get((g.config, g.method))
        ratio = "–"
        if b is not None and g is not b and math.isfinite(b.median_step) \
                and math.isfinite(g.median_step):
            ratio = f"{g.median_step / b.median_step:.2f}×"
        never = ", ".join(map(str, g.never)) or "–"
        lines.append(f"| {g.config} | {g.method} | {g.variant} | {g.target:.3f} | "
                     f"{len(g.seeds)} | {max(x.last_step for x in g.seeds):,} | "
                     f"{_fmt(g.median_step)} | "
                     f"{_fmt(g.median_minutes)} | {never} | {ratio} |")
    return "\n".join(lines)
