"""How much the action matters under the trained objective, stage by stage (issue 14).

DDPG's actor climbs its critic's slope ∂Q/∂a, so a reward teaches a stage only as well as the
optimal Q of that stage separates good actions from bad ones, relative to the scale of the
values the critic must fit. On the finite product this is exact: for a product state x the
**action spread** is max_c Q*(x, c) − min_c Q*(x, c) over its abstract actions c, and its
**relative** spread divides that by the range of V* over the live product states (V full,
not a trap), the scale of the critic's regression targets.

What the theory predicts, and what :func:`action_spreads` measures:

* potential-based shaping changes no difference Q*(x, c) − Q*(x, c′) (Ng, Harada, Russell
  1999: Q*_shaped = Q* − Φ(x)), so the potential reward's spreads are those of its unshaped
  part, which pays only when an acceptance round completes: every stage still to go
  multiplies them by about γ^T for a stage of T abstract steps;
* R_p pays r_g on every marked edge (every stage), so its spreads need not shrink with the
  stages to go — the guidance that teaches DDPG the first stages, and that also makes R_p
  farmable (proofs/findings.md F1).

``experiments/scripts/action_gaps.py`` tabulates both on the configs' abstractions
(``experiments/results/rewards/action_gaps.md``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ltlcert.certify.exact import Optimum
from ltlcert.mdp.product import ProductMDP

__all__ = ["choice_spread", "action_spreads"]


def choice_spread(row_groups: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Per state: max − min of ``q`` over its choices (row group), (n,)."""
    starts = np.asarray(row_groups)[:-1]
    return np.maximum.reduceat(q, starts) - np.minimum.reduceat(q, starts)


def action_spreads(prod: ProductMDP, opt: Optimum, live: np.ndarray,
                   levels: np.ndarray | None = None) -> dict[str, Any]:
    """Spreads of an optimum of the trained objective, per automaton state.

    Parameters
    ----------
    prod : the product (n states).
    opt : ``optimal_policy`` of an ``EpisodicObjective`` of ``prod`` (n + 1 states: the
        appended sink is ignored) or of ``prod`` itself (n states).
    live : (n,) bool — the product states to report (e.g. satisfiable, V full, not a trap,
        not an accepting sink).
    levels : (n_q,) int, optional — Algorithm 1's level of each automaton state, reported
        alongside (stages still to go).

    Returns
    -------
    dict: ``range`` (max − min of V* over ``live``) and ``per_q``, one row per automaton
    state with live states: ``q``, ``level``, ``states``, the median / 10th / 90th percentile
    of the spread and the median relative spread (spread / range).
    """
    n = prod.n_states
    live = np.asarray(live, dtype=bool)
    spread = choice_spread(prod.row_groups, opt.q[:prod.n_choices])
    values = opt.values[:n]
    scale = float(values[live].max() - values[live].min()) if live.any() else 0.0
    rows = []
    for q in range(prod.ldba.n_states):
        mask = live & (prod.state_q == q)
        if not mask.any():
            continue
        s = spread[mask]
        rows.append({"q": q, "level": None if levels is None else int(levels[q]),
                     "states": int(mask.sum()), "median": float(np.median(s)),
                     "p10": float(np.percentile(s, 10)), "p90": float(np.percentile(s, 90)),
                     "relative_median": float(np.median(s)) / scale if scale > 0 else None})
    return {"range": scale, "per_q": rows}
