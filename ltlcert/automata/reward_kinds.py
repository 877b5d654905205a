"""The reward kinds on automaton edges, shared by the car env, the gym wrapper and the finite
product (``ltlcert.envs.product_env``, ``ltlcert.certify.reward``): one vectorised
implementation, fed with arrays.

``"paper"`` is R_p (Eq. R_p of the paper; docs/design.md §7), computed where it always was.
``"potential"`` (issue 14, proofs/theorem.md §5) is

    R(x, e, x') = R_acc(e) + Γ(e) Φ(x') − Φ(x),

* **accepting reward and discount** (Bozkurt, Wang, Zavlanos, Pajic, "Control synthesis
  from linear temporal logic specifications using model-free reinforcement learning",
  ICRA 2020; in expectation the reachability reduction of Hahn et al., "Omega-regular
  objectives in model-free reinforcement learning", TACAS 2019): a *progress* edge (an edge of
  some F_i whose bit is still set in V; Lemma 1 of theorem.md) pays r_g (1 − γ_B) and is
  discounted by γ_B; every other edge pays 0 and is discounted by γ. We couple
  γ_B = 1 − √(1 − γ) (:func:`accepting_discount`), so that γ_B → 1 and
  (1 − γ)/(1 − γ_B) = √(1 − γ) → 0 as γ → 1, as Bozkurt et al.'s theorem requires;
* **potential-based shaping** (Ng, Harada, Russell, ICML 1999), with the transition's own
  discount Γ, and Φ = 0 on terminal states (Grzes, AAMAS 2017: otherwise an episodic task's
  optimum moves). Φ carries R_p's guidance (:func:`potential`):

      Φ(s, q, V) = κ r_g (H + 1 − h_V(q) − min(d(s, E(q, V)) / D, 1)) / (H + 1),

  h_V(q) = min over the bits i set in V of Algorithm 1's sweep level of q for F_i (H + 1
  where q is never set: no gradient), H the largest finite level, D the workspace's diameter
  (its diagonal), κ = ``shaping`` (0: no shaping). Shaping with Φ is Q-learning with the
  critic started at Φ (Wiewiora, JAIR 2003), so Φ should resemble the optimal value of the
  unshaped reward, which lies in [0, r_g]: with κ = 1 it does — r_g at an accepting end,
  r_g/(H + 1) less per level still to go, and within a level up to one more level's worth
  for the distance to E. A marked step (one level down) gains κ r_g / (H + 1); crossing the
  workspace toward E gains as much. Shaping telescopes along every cycle, so no cycle pays.

  (The first potential, κ (r_g (H + 1 − h)/(H + 1) + r_n d) with κ = 0.5 (638b39f,
  experiments/results/rewards/potential_v1), gave
  κ |r_n| = 0.05 per unit of distance — about 0.005 per step of the car, 60× less than this
  one — and trained example 3 case 1 to 3–10% success from q₀ in 1M steps: the car never
  learnt to leave q₀. docs/car-and-rewards.md, "Which reward to use".)

A transition that *ends* an episode (``terminal``: a trap, or completing an acceptance round
when episodes end there) has Φ(x') = 0. Completing a round that ends the episode pays r_g, the
value of continuing forever in an accepting sink (Σ_t r_g (1 − γ_B) γ_B^t). A time-limit
truncation is not terminal: it bootstraps through Φ(x') and the critic.
"""

from __future__ import annotations

import math

import numpy as np

from ltlcert.errors import ConfigError

__all__ = ["REWARD_KINDS", "accepting_discount", "level_table", "potential",
           "potential_step"]

REWARD_KINDS = ("paper", "potential")


def accepting_discount(gamma: float) -> float:
    """γ_B = 1 − √(1 − γ), the discount of progress edges for the discount γ of the others."""
    g = float(gamma)
    if not 0.0 < g < 1.0:
        raise ConfigError(f"the potential reward needs a discount gamma in (0, 1), got {gamma!r}")
    return 1.0 - math.sqrt(1.0 - g)


def level_table(sweep: np.ndarray) -> tuple[np.ndarray, int]:
    """h_V(q) for every V and q: (2**m, n_q) int64 (row 0 unused), and H, the largest
    finite level. ``sweep`` is ``AnnotatedLDBA.sweep`` (m, n_q), −1 = never; h = H + 1 where
    no bit set in V has a finite level."""
    sweep = np.asarray(sweep, dtype=np.int64)
    m = sweep.shape[0]
    top = int(sweep.max(initial=0))
    rank = np.where(sweep < 0, top + 1, sweep)                          # (m, q)
    bits = ((np.arange(1 << m)[:, None] >> np.arange(m)) & 1).astype(bool)  # (V, m)
    lv = np.where(bits[:, :, None], rank[None], top + 1).min(axis=1)    # (V, q)
    lv[0] = top + 1
    return lv, top


def potential(level: np.ndarray, distance: np.ndarray, *, r_g: float, shaping: float,
              top: int, diameter: float) -> np.ndarray:
    """Φ = κ r_g (H + 1 − h − min(d / D, 1)) / (H + 1), elementwise (module docstring);
    ``diameter`` is D > 0."""
    if not diameter > 0:
        raise ConfigError(f"the potential needs a workspace diameter > 0, got {diameter!r}")
    h = np.minimum(np.asarray(level, dtype=np.float64), top + 1)
    near = np.minimum(np.asarray(distance, np.float64) / diameter, 1.0)
    return shaping * r_g * (top + 1 - h - near) / (top + 1)


def potential_step(progress: np.ndarray, phi: np.ndarray, phi_next: np.ndarray,
                   terminal: np.ndarray, success: np.ndarray, *, r_g: float,
                   gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """The potential reward of a batch of transitions and their discounts Γ.

    progress : (N,) bool — the edge is in some F_i with V[i] = 1;
    phi, phi_next : (N,) — Φ(x) and Φ(x') (``phi_next`` may be an expectation over x');
    terminal : (N,) bool — x' ends the episode (Φ(x') := 0);
    success : (N,) bool — the step completes a round and ends the episode (pays r_g).

    Returns (reward (N,), discount (N,)): R = R_acc + Γ Φ(x') − Φ(x), Γ ∈ {γ, γ_B}.
    """
    g_b = accepting_discount(gamma)
    progress = np.asarray(progress, dtype=bool)
    discount = np.where(progress, g_b, float(gamma))
    base = np.where(success, r_g, np.where(progress, r_g * (1.0 - g_b), 0.0))
    nxt = np.where(terminal, 0.0, phi_next)
    return base + discount * nxt - phi, discount
