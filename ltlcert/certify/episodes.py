"""The objective DDPG was trained on, modelled on the finite product.

:func:`~ltlcert.certify.reward.shaped_reward` with ``trap_semantics="terminate"`` is R_p on
infinite runs that end only in a trap: the paper's theorem. Training episodes differ
(``ltlcert.envs.product_env``, docs/design.md §9 and docs/deviations.md):

* ``end_on_acceptance``: the step that completes an acceptance round (its edge clears every
  bit still set in V) pays as usual and *terminates* (no bootstrap);
* ``on_regress = "penalize"``: a regression edge (unmarked, not accepting, not into a trap, and
  farther from every pending acceptance set in Algorithm 1's sweeps) pays r_d;
  ``"trap"``: it pays r_d and terminates.

:func:`episodic_objective` builds that objective: the product with one absorbing, zero-reward
sink appended (state n, choice n_choices), every terminating choice redirected to it, and the
reward with r_d on the penalised regression choices. Its discounted optimum is what the
critic estimates (a time limit is a truncation and bootstraps, so it changes nothing here).
The cross-validation compares the critic with it.

:func:`trained_objective` builds it for a run's own reward kind: R_p as above, or the
potential reward (``ltlcert.certify.reward.potential_reward``) whose round-completing steps
pay r_g − Φ(x) and end the episode, with its per-choice discount Γ.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ltlcert.errors import ModelError
from ltlcert.mdp.model import FiniteMDP
from ltlcert.mdp.product import ProductMDP

__all__ = ["EpisodicObjective", "episodic_objective", "regression_choices",
           "round_choices", "trained_objective", "shape_objective", "shape_rewards"]

REGRESS_MODES = ("ignore", "penalize", "trap")


@dataclass(frozen=True, eq=False)
class EpisodicObjective:
    """The training objective: ``mdp`` (n + 1 states: the product's, then the sink),
    ``reward`` (n_choices + 1,), and per product choice ``terminal`` (ends the episode) and
    ``regress`` (a regression edge); ``discount`` (n_choices + 1,) where the reward has a
    per-choice discount (the potential reward), else None (one γ); ``tie_tol``, the solver's
    tie tolerance for it (``PotentialReward.tie_tol``), else None (the solver's default)."""

    mdp: FiniteMDP
    reward: np.ndarray
    terminal: np.ndarray
    regress: np.ndarray
    discount: np.ndarray | None = None
    tie_tol: float | None = None

    @property
    def sink(self) -> int:
        return self.mdp.n_states - 1


def round_choices(prod: ProductMDP) -> np.ndarray:
    """(n_choices,) bool: letter choices whose edge completes an acceptance round (clears
    every bit still set in V; without V tracked, m = 1: an accepting edge)."""
    v = prod.state_v[prod.choice_state] if prod.tracks_v else np.full(prod.n_choices,
                                                                      prod.full_v)
    return ~prod.is_epsilon & ((v & ~prod.choice_acc) == 0)


def regression_choices(prod: ProductMDP, annotated) -> np.ndarray:
    """(n_choices,) bool: letter choices that take a regression edge under their V
    (``ltlcert.envs.product_env.regression_edges``, the table the env uses)."""
    from ltlcert.envs.product_env import regression_edges

    ldba = annotated.ldba
    nxt = np.asarray(ldba.next, dtype=np.int64)
    table = regression_edges(nxt, np.asarray(annotated.marked(), dtype=bool),
                             np.asarray(ldba.acc_bits(), dtype=np.int64) != 0,
                             np.asarray(annotated.trap, dtype=bool),
                             np.asarray(annotated.sweep))
    cs = prod.choice_state
    v = prod.state_v[cs] if prod.tracks_v else np.full(prod.n_choices, prod.full_v)
    return ~prod.is_epsilon & table[v, prod.state_q[cs], prod.choice_letter]


def episodic_objective(prod: ProductMDP, annotated, reward: np.ndarray, *,
                       end_on_acceptance: bool, on_regress: str, r_d: float,
                       discount: np.ndarray | None = None) -> EpisodicObjective:
    """The training objective on ``prod`` from its reward (n_choices,) — and its per-choice
    discount (n_choices,), if it has one — on infinite runs."""
    if on_regress not in REGRESS_MODES:
        raise ModelError(f"on_regress must be one of {REGRESS_MODES}, got {on_regress!r}")
    r = np.asarray(reward, dtype=np.float64)
    if r.shape != (prod.n_choices,):
        raise ModelError(f"reward must have one entry per choice ({prod.n_choices}), got "
                         f"shape {r.shape}")
    regress = regression_choices(prod, annotated)
    terminal = np.zeros(prod.n_choices, dtype=bool)
    if end_on_acceptance:
        terminal |= round_choices(prod)
    if on_regress != "ignore":
        r = np.where(regress, r_d, r)
    if on_regress == "trap":
        terminal |= regress
    n, c = prod.n_states, prod.n_choices
    t = prod.transitions.tocoo()
    keep = ~terminal[t.row]
    rows = np.concatenate([t.row[keep], np.flatnonzero(terminal), [c]])
    cols = np.concatenate([t.col[keep], np.full(int(terminal.sum()), n), [n]])
    vals = np.concatenate([t.data[keep], np.ones(int(terminal.sum())), [1.0]])
    trans = sp.csr_matrix((vals, (rows, cols)), shape=(c + 1, n + 1))
    mdp = FiniteMDP(trans, np.append(prod.row_groups, c + 1), initial=prod.initial)
    if discount is not None:   # the sink pays 0 forever: its loop's discount is immaterial
        discount = np.asarray(discount, dtype=np.float64)
        discount = np.append(discount, discount.min(initial=0.5))
    return EpisodicObjective(mdp, np.append(r, 0.0), terminal, regress, discount)


def trained_objective(inst, task, episode, gamma: float) -> EpisodicObjective:
    """The objective a run of ``task`` (its reward kind, r_g, r_n, r_d, κ) with the episode
    rules ``episode`` (an ``EpisodeConfig``) was trained on, on the audit instance ``inst``
    (``ltlcert.certify.paper.config_instance``), for the discount γ of one abstract step.
    Solve it with ``optimal_policy(obj.mdp, obj.reward, obj.discount or γ,
    tie_tol=obj.tie_tol)``."""
    from ltlcert.certify.reward import potential_reward, shaped_reward

    prod = inst.prod
    if task.reward_kind == "potential":
        ends = round_choices(prod) if episode.end_on_acceptance else None
        pr = potential_reward(prod, inst.marks, inst.distance, inst.annotated.sweep,
                              r_g=task.r_g, gamma=gamma, shaping=task.shaping,
                              diameter=task.workspace.diameter, ends=ends)
        # the env ends these steps itself (Φ(x') = 0 is already in pr.reward)
        obj = episodic_objective(prod, inst.annotated, pr.reward,
                                 end_on_acceptance=episode.end_on_acceptance,
                                 on_regress=episode.on_regress, r_d=task.r_d,
                                 discount=pr.discount)
        return dataclasses.replace(obj, tie_tol=pr.tie_tol)
    sr = shaped_reward(prod, inst.marks, inst.distance, r_g=task.r_g, r_n=task.r_n,
                       r_d=task.r_d, trap_semantics="terminate")
    return episodic_objective(prod, inst.annotated, sr.reward,
                              end_on_acceptance=episode.end_on_acceptance,
                              on_regress=episode.on_regress, r_d=task.r_d)


def shape_rewards(mdp: FiniteMDP, reward: np.ndarray, discount, phi: np.ndarray) -> np.ndarray:
    """Potential-based shaping on a finite MDP (Ng et al. 1999): per choice c of state s,
    r(c) + Γ(c) Σ_s' P(c, s') Φ(s') − Φ(s), with ``discount`` Γ a number or (n_choices,).
    The env's guidance term Γ Φ(x′) − Φ(x) in expectation; it changes no optimal policy
    (proofs/theorem.md §6): the optimal values become v* − Φ."""
    phi = np.asarray(phi, dtype=np.float64)
    if phi.shape != (mdp.n_states,) or not np.isfinite(phi).all():
        raise ModelError(f"the potential must be finite with one entry per state "
                         f"({mdp.n_states}), got shape {phi.shape}")
    r = np.asarray(reward, dtype=np.float64)
    return r + np.asarray(discount) * (mdp.transitions @ phi) - phi[mdp.choice_state]


def shape_objective(obj: EpisodicObjective, phi: np.ndarray, gamma: float
                    ) -> EpisodicObjective:
    """``obj`` with the guidance shaping of potential ``phi`` over the product's states
    (n,): Φ = 0 at the sink, so a terminating choice pays −Φ(x), as in the env."""
    phi = np.append(np.asarray(phi, dtype=np.float64), 0.0)
    disc = gamma if obj.discount is None else obj.discount
    return dataclasses.replace(obj, reward=shape_rewards(obj.mdp, obj.reward, disc, phi))
