"""A task: formula, its annotated LDBA over the workspace's letters Σ_W, and reward parameters.

``make_task`` is the one place where a formula meets a workspace: it checks that every atomic
proposition of the formula has a region (:class:`ConfigError` otherwise, before anything is
trained), translates the formula, and annotates the LDBA over Σ_W (docs/design.md §2, "Realizable
letters"). ``build_task(cfg)`` does the same from an experiment config.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

from ltlcert.envs.car import DT, INTEGRATORS
from ltlcert.envs.workspace import Workspace
from ltlcert.errors import ConfigError

__all__ = ["Task", "make_task", "build_task", "check_formula_regions", "DISTANCES"]

#: d(x, E) of the guidance: straight-line, or around the automaton's traps
#: (``ltlcert.envs.geodesic``).
DISTANCES = ("euclidean", "geodesic")


@dataclass(frozen=True, eq=False)
class Task:
    """Everything the product environment needs (R_p of the paper, Eq. (R_p)).

    Attributes
    ----------
    formula : Formula or str — the LTL task φ.
    ldba : LDBA — its translation A_φ.
    annotated : AnnotatedLDBA — A_φ annotated over Σ_W (b maps, traps, E-sets).
    workspace : Workspace
    r_g, r_n, r_d : float — reward for a marked edge, factor of the distance to E, trap reward.
    reward_kind : str — "paper" (R_p) or "potential" (``ltlcert.automata.reward_kinds``).
    shaping : float — the potential reward's shaping scale κ.
    distance : str — d(x, E) of the guidance, "euclidean" (the paper's) or "geodesic" (around
        the traps, ``ltlcert.envs.geodesic``); the same for R_p's r_n d and for Φ.
    dt : float — simulation step Δt.
    integrator : str — "rk4" (default), "euler" or "exact".
    """

    formula: Any
    ldba: Any
    annotated: Any
    workspace: Workspace
    r_g: float = 50.0
    r_n: float = -0.1
    r_d: float = -10.0
    dt: float = DT
    integrator: str = "rk4"
    reward_kind: str = "paper"
    shaping: float = 1.0
    distance: str = "euclidean"

    def __post_init__(self) -> None:
        from ltlcert.automata.reward_kinds import REWARD_KINDS

        if self.reward_kind not in REWARD_KINDS:
            raise ConfigError(f"reward.kind must be one of {REWARD_KINDS}, "
                              f"got {self.reward_kind!r}")
        if not (self.shaping >= 0 and self.shaping < float("inf")):
            raise ConfigError(f"reward.shaping must be ≥ 0 and finite, got {self.shaping!r}")
        if self.distance not in DISTANCES:
            raise ConfigError(f"reward.distance must be one of {DISTANCES}, "
                              f"got {self.distance!r}")
        if self.integrator not in INTEGRATORS:
            raise ConfigError(f"dynamics.integrator must be one of {INTEGRATORS}, "
                              f"got {self.integrator!r}")
        if self.annotated.ldba is not self.ldba:
            raise ConfigError("task.annotated must annotate task.ldba")
        self.workspace._ap_indices(self.ldba.aps)  # every ap needs a region

    @property
    def aps(self) -> tuple[str, ...]:
        return self.ldba.aps

    @cached_property
    def geodesic(self):
        """The task's :class:`~ltlcert.envs.geodesic.GeodesicDistance` (built once, on first
        use; None for the Euclidean distance)."""
        if self.distance != "geodesic":
            return None
        from ltlcert.envs.geodesic import GeodesicDistance

        return GeodesicDistance(self)


def _formula_aps(formula: Any) -> frozenset[str]:
    from ltlcert.ltl import parse

    f = parse(formula) if isinstance(formula, str) else formula
    return f.aps


def check_formula_regions(formula: Any, workspace: Workspace, key: str = "task.formula") -> None:
    """Raise :class:`ConfigError` if the formula names an ap with no region in the workspace."""
    missing = sorted(_formula_aps(formula) - set(workspace.regions))
    if missing:
        known = ", ".join(workspace.regions) or "none"
        raise ConfigError(f"{key} names region(s) {', '.join(map(repr, missing))} that the "
                          f"workspace does not define (regions: {known}); add them under "
                          "[workspace.regions] or fix the formula")


def make_task(formula: Any, workspace: Workspace, *, r_g: float = 50.0, r_n: float = -0.1,
              r_d: float = -10.0, dt: float = DT, integrator: str = "rk4",
              ldba: Any = None, annotated: Any = None, max_states: int = 10_000,
              reward_kind: str = "paper", shaping: float = 1.0,
              distance: str = "euclidean") -> Task:
    """Translate and annotate ``formula`` over the workspace's realizable letters.

    Pass ``ldba`` (and optionally ``annotated``) to use a hand-built automaton instead.
    """
    if ldba is None:
        check_formula_regions(formula, workspace)
        from ltlcert.automata.translate import translate

        ldba = translate(formula, max_states=max_states)
    if annotated is None:
        from ltlcert.automata.annotate import annotate

        annotated = annotate(ldba, workspace.realizable_letters(ldba.aps))
    return Task(formula, ldba, annotated, workspace, float(r_g), float(r_n), float(r_d),
                float(dt), integrator, reward_kind, float(shaping), distance)


def build_task(cfg: Any) -> Task:
    """The task of an ``ExperimentConfig`` (see ``ltlcert.config``)."""
    ws = Workspace(cfg.workspace.bounds, dict(cfg.workspace.regions))
    return make_task(cfg.task.formula, ws, r_g=cfg.reward.r_g, r_n=cfg.reward.r_n,
                     r_d=cfg.reward.r_d, dt=cfg.dynamics.dt,
                     integrator=cfg.dynamics.integrator, max_states=cfg.task.max_states,
                     reward_kind=cfg.reward.kind, shaping=cfg.reward.shaping,
                     distance=cfg.reward.distance)
