"""The theorem audit (docs/design.md §12, proofs/theorem.md): sweep (γ, r_g) on a finite product.

For each r_g and each γ (ascending, warm-started), the shaped-reward optimum π* is solved
exactly (:func:`ltlcert.certify.exact.optimal_policy`), its satisfaction probability is
computed by Markov-chain analysis and compared with Pmax. Reported: the product states where
φ is satisfiable (Pmax > 0) but P_π* = 0, the empirical γ*(r_g), the gap Pmax − P_π*, the
hypotheses (H_A, H_P, H_C) and the constants of Theorem A (M, d_max, C, ℓ, k) with the
(γ*, r_g*) they imply.

``reward_kind="potential"`` audits the potential reward instead (issue 14; its optimum is solved
with its per-choice discount), reports Theorem C's constants and γ bound
(``ltlcert.certify.potential_bound``) and, per sweep point, ``not_max_all``: the states where
P_π* < Pmax (Theorem C says none above the bound). R_p's hypotheses are still reported: they
describe the instance.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ltlcert.certify.bounds import lure_count, theorem_bound
from ltlcert.certify.exact import (optimal_policy, positive_pmax, positive_satisfaction,
                                   satisfaction)
from ltlcert.certify.hypotheses import automaton_report, check_product
from ltlcert.automata.reward_kinds import REWARD_KINDS
from ltlcert.certify.potential_bound import potential_bound
from ltlcert.certify.reward import (Marks, marks_of, potential_reward, shaped_reward,
                                    state_distances)
from ltlcert.errors import ModelError
from ltlcert.mdp.product import ProductMDP, product

__all__ = ["Instance", "instance_from_mdp", "audit_instance", "empirical_gamma_star",
           "write_json", "DEFAULT_GAMMAS"]

DEFAULT_GAMMAS = (0.5, 0.8, 0.9, 0.95, 0.98, 0.99, 0.995)


@dataclass(eq=False)
class Instance:
    """A finite product to audit: the product, the annotation it is rewarded with, d(s, E)
    (2**m, n_q, n_s), planar positions of the MDP states (n_s, 2) and the reward constants."""

    name: str
    prod: ProductMDP
    annotated: object
    marks: Marks
    distance: np.ndarray
    positions: np.ndarray
    r_n: float
    r_d: float
    trap_semantics: str = "terminate"
    meta: dict = field(default_factory=dict)

    @property
    def initial(self) -> np.ndarray:
        """(n,) bool: product states (s, q₀, full)."""
        p = self.prod
        return (p.state_q == p.ldba.initial) & ((p.state_v == p.full_v) | (not p.tracks_v))


def instance_from_mdp(name: str, mdp, ldba, positions: np.ndarray, *, r_n: float = -0.1,
                      r_d: float = 0.0, marks: Marks | None = None,
                      trap_semantics: str = "terminate",
                      block: np.ndarray | None = None) -> Instance:
    """An :class:`Instance` of a small abstract MDP (annotation over its labels Σ_W, distances
    between the given state positions — within each ``block`` if given, for disjoint MDPs
    side by side; see ``state_distances``)."""
    from ltlcert.automata.annotate import annotate

    letters = mdp.label_letters(ldba.aps)
    sigma_w = np.zeros(ldba.n_letters, bool)
    sigma_w[letters] = True
    ann = annotate(ldba, sigma_w)
    mk = marks_of(ann) if marks is None else marks
    prod = product(mdp, ldba, states=np.arange(mdp.n_states))
    dist = state_distances(positions, letters, mk.e_letters, block)
    return Instance(name, prod, ann, mk, dist, np.asarray(positions, float), r_n, r_d,
                    trap_semantics)


def empirical_gamma_star(gammas: Sequence[float], fails: Sequence[int]) -> float | None:
    """Smallest swept γ above which (itself included) π* never fails; None if it fails at the
    largest γ swept."""
    g = np.asarray(gammas, float)
    f = np.asarray(fails) > 0
    order = np.argsort(g)
    g, f = g[order], f[order]
    if f[-1]:
        return None
    bad = np.flatnonzero(f)
    return float(g[bad[-1] + 1]) if bad.size else float(g[0])


def _finite_max(x: np.ndarray) -> float | None:
    return None if x.size == 0 else (float(x.max()) if np.isfinite(x).all() else None)


def audit_instance(inst: Instance, gammas: Sequence[float], r_gs: Sequence[float], *,
                   quantitative: bool = True, bound: bool = True, k_max: int = 400,
                   keep_maps: bool = False, reward_kind: str = "paper",
                   shaping: float = 1.0, guidance: np.ndarray | None = None) -> dict:
    """Audit one instance; returns a JSON-ready dict (arrays under ``"_maps"`` if keep_maps).

    ``result["sweep"]`` has one row per (r_g, γ): ``fail_all`` / ``fail_initial`` (states with
    Pmax > 0 and P_π* = 0, over all product states / over (s, q₀, full)), ``max_gap``,
    ``mean_gap_initial``, ``ties``, ``error_bound``, ``solve_s``; ``failing_states`` lists up to
    20 failing (s, q, v) triples.

    ``guidance``: a potential Ψ per product state (n,) added to the audited reward as
    Γ Σ P Ψ' − Ψ (``ltlcert.certify.episodes.shape_rewards``, the env's guidance shaping);
    by proofs/theorem.md §6 it changes no optimal policy, so no row may change.
    """
    if reward_kind not in REWARD_KINDS:
        raise ModelError(f"reward_kind must be one of {REWARD_KINDS}, got {reward_kind!r}")
    prod = inst.prod
    t0 = time.perf_counter()
    gammas = sorted(float(g) for g in gammas)
    sr0 = shaped_reward(prod, inst.marks, inst.distance, r_g=float(r_gs[0]), r_n=inst.r_n,
                        r_d=inst.r_d, trap_semantics=inst.trap_semantics)
    sat = positive_pmax(prod, sr0.progress)
    pmax_vals = _pmax_values(prod) if quantitative else None
    hyp = check_product(prod, sr0)
    lure = lure_count(prod, sr0.is_rg, sr0.progress)
    init = inst.initial
    out = {"name": inst.name, "meta": inst.meta, "states": prod.n_states,
           "choices": prod.n_choices, "mdp_states": prod.mdp.n_states,
           "automaton": automaton_report(inst.annotated),
           "H_P": hyp["H_P"], "H_P_violations": hyp["violations"],
           "H_P_examples": hyp["examples"],
           "H_C_fails_at": int((lure.reaches_cycle & sat).sum()),
           "satisfiable": int(sat.sum()), "satisfiable_initial": int((sat & init).sum()),
           "constants": {"r_n": inst.r_n, "r_d": inst.r_d, "d_max": sr0.d_max, "M": sr0.M,
                         "C_max": _finite_max(lure.C[sat & np.isfinite(lure.C)]),
                         "ell": None if not np.isfinite(lure.ell) else lure.ell,
                         "trap_semantics": inst.trap_semantics},
           "gammas": gammas, "r_gs": [float(r) for r in r_gs], "sweep": [], "bounds": [],
           "reward_kind": reward_kind, "guidance": guidance is not None}
    pb = None
    if reward_kind == "potential":
        out["shaping"] = float(shaping)
        if bound:
            pb = potential_bound(prod, sr0.progress)
            out["theorem_C"] = pb.to_dict()
    maps = {"sat": sat, "pmax": pmax_vals, "fail": {}, "gap": {}}
    for r_g in r_gs:
        sr = shaped_reward(prod, inst.marks, inst.distance, r_g=float(r_g), r_n=inst.r_n,
                           r_d=inst.r_d, trap_semantics=inst.trap_semantics)
        if pb is not None:
            out["bounds"].append({"r_g": float(r_g), "gamma_star_bound": pb.gamma_star,
                                  "gamma_star_bound_initial": pb.gamma_star,
                                  "states_without_bound": 0 if pb.gamma_star is not None
                                  else int(sat.sum())})
        elif bound:
            b = theorem_bound(prod, sr.is_rg, sr.progress, sr.M, float(r_g), k_max, lure)
            gb, rs = b.gamma[sat], b.rg_star[sat]
            out["bounds"].append({
                "r_g": float(r_g), "gamma_star_bound": _finite_max(gb),
                "gamma_star_bound_initial": _finite_max(b.gamma[sat & init]),
                "states_without_bound": int(np.isinf(gb).sum()),
                "rg_star_bound": _finite_max(rs),
                "k_median": float(np.median(b.k_best[sat])) if sat.any() else None,
                "keep_set_states": int(b.in_keep.sum())})
        pol = vals = None
        for g in gammas:
            if reward_kind == "potential":
                pr = potential_reward(prod, inst.marks, inst.distance, inst.annotated.sweep,
                                      r_g=float(r_g), gamma=g, shaping=shaping)
                reward, discount, tie = pr.reward, pr.discount, pr.tie_tol
            else:
                reward, discount, tie = sr.reward, g, None
            if guidance is not None:
                from ltlcert.certify.episodes import shape_rewards

                reward = shape_rewards(prod, reward, discount, guidance)
            row, opt, fail, gap = _sweep_point(prod, reward, discount, sr.progress, float(r_g),
                                               g, sat, init, pmax_vals, pol, vals, tie)
            pol, vals = opt.policy, opt.values
            maps["fail"][float(r_g), g] = fail
            if gap is not None:
                maps["gap"][float(r_g), g] = gap
            out["sweep"].append(row)
        rows = [r for r in out["sweep"] if r["r_g"] == float(r_g)]
        out.setdefault("gamma_star_empirical", {})[str(float(r_g))] = empirical_gamma_star(
            [r["gamma"] for r in rows], [r["fail_all"] for r in rows])
        out.setdefault("gamma_star_empirical_initial", {})[str(float(r_g))] = empirical_gamma_star(
            [r["gamma"] for r in rows], [r["fail_initial"] for r in rows])
    out["time_s"] = round(time.perf_counter() - t0, 2)
    if keep_maps:
        out["_maps"] = maps
    return out


def _sweep_point(prod, reward, discount, progress, r_g, gamma, sat, init, pmax_vals, pol, vals,
                 tie_tol=None):
    """Solve one (r_g, γ) point exactly (warm start ``pol``/``vals``) and compare with Pmax.
    ``discount`` is γ or a per-choice discount (the potential reward)."""
    ts = time.perf_counter()
    opt = optimal_policy(prod, reward, discount, init_policy=pol, init_values=vals,
                         tie_tol=tie_tol)
    fail = sat & ~positive_satisfaction(prod, opt.policy, progress)
    row = {"r_g": r_g, "gamma": gamma, "fail_all": int(fail.sum()),
           "fail_initial": int((fail & init).sum()), "ties": int(opt.ties.sum()),
           "ties_at_failures": int((opt.ties & fail).sum()),
           "error_bound": float(opt.error_bound), "pi_iterations": opt.iterations}
    gap = None
    if pmax_vals is not None:
        gap = pmax_vals - satisfaction(prod, opt.policy, progress)
        row["max_gap"] = float(gap[sat].max(initial=0.0))
        row["not_max_all"] = int((gap > 1e-6).sum())
        row["mean_gap_initial"] = float(gap[sat & init].mean()) if (sat & init).any() else 0.0
    idx = np.flatnonzero(fail)[:20]
    row["failing_states"] = np.stack([prod.state_s[idx], prod.state_q[idx],
                                      prod.state_v[idx]], 1).tolist()
    row["solve_s"] = round(time.perf_counter() - ts, 3)
    return row, opt, fail, gap


def _pmax_values(prod: ProductMDP) -> np.ndarray:
    """Pmax per product state (H3's pmax on the product)."""
    from ltlcert.mdp.checking import pmax

    return np.asarray(pmax(prod.mdp, prod.ldba, product_mdp=prod).product_values, float)


def write_json(data: dict, path: str | os.PathLike, experiment: dict | None = None,
               kind: str = "audit") -> Path:
    """Write ``data`` (minus private keys) atomically as JSON, with the metadata a training
    run records (``run_metadata()``: versions, git commit, platform) and, if given, the full
    experiment config ``experiment`` (``cfg.to_dict()``) under ``"experiment"``; ``kind``
    names its schema (``ltlcert.outputs.SCHEMAS``)."""
    from ltlcert.outputs import (atomic_write_text, finite_json, output_dir, run_metadata,
                                 with_schema)

    path = Path(path)
    output_dir(path.parent, "output directory")
    clean = {k: v for k, v in data.items() if not k.startswith("_")}
    if experiment is not None:
        clean["experiment"] = experiment
    clean.update(run_metadata())
    clean = finite_json(json.loads(json.dumps(clean, default=_json_default)))
    atomic_write_text(path, json.dumps(with_schema(kind, clean), indent=1,
                                       allow_nan=False) + "\n")
    return path


def _json_default(x):
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(f"not JSON serialisable: {type(x).__name__}")
