"""Hypothesis-driven search for counterexamples to the theorem on small random instances.

An instance (random MDP × formula, states placed at random in the plane) is a
*counterexample to the theorem as stated* when, for every r_g swept, π* fails (Pmax > 0,
P_π* = 0) at some state for every γ in the high range swept (so no γ* works). Instances are
drawn until one violates H_P (the lure hypothesis, proofs/theorem.md §3) — the only way the
theorem can fail near γ = 1 — then audited, shrunk (choices, then states, removed while the
failure persists) and saved as JSON + DRN with a reproduce command. It also checks Theorem A:
a failure at a state where the bound holds would be a bug (raised as an error).

Run: ``python -m ltlcert.certify.search --tries 200 --out proofs/counterexamples``;
replay: ``python -m ltlcert.certify.search --replay FILE.json``.

``--reward-kind potential`` (:func:`search_potential`) searches the same random instances for
counterexamples to the potential reward (issue 14): a state with Pmax > 0 where its optimum
satisfies φ with probability 0, at any γ swept; and checks Theorem C (P_π* = Pmax everywhere
at every swept γ above its bound; a violation raises).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from ltlcert.certify.audit import audit_instance, instance_from_mdp
from ltlcert.certify.bounds import theorem_bound
from ltlcert.certify.exact import optimal_policy, positive_pmax, positive_satisfaction
from ltlcert.certify.hypotheses import check_product
from ltlcert.certify.potential_bound import potential_bound
from ltlcert.certify.reward import potential_reward, shaped_reward
from ltlcert.errors import ModelError
from ltlcert.mdp.model import FiniteMDP
from ltlcert.outputs import atomic_write_text, with_schema

__all__ = ["FORMULAS", "random_case", "fails_always", "shrink", "search", "replay",
           "search_potential", "potential_failures"]

FORMULAS = ("GF(a & X b)", "GF a & GF b", "G(a -> F b)", "GF(a & X X b)", "F(a & F b)",
            "FG a | GF b", "GF a & FG !b", "F(a & F b) | F(b & (!a U (a & b)))")
HIGH_GAMMAS = (0.99, 0.999)
R_GS = (1.0, 10.0, 100.0, 1000.0)
#: Below 1 − γ ≈ 1e-9 the potential reward's exact optimum is no longer reliable in float64
#: (spurious failures seen at 1 − γ = 1.1e-9 on a case that has none at 3e-9 … 1e-4).
GAMMA_LIMIT = 4e-8


def random_case(rng: np.random.Generator, n: int = 6) -> dict:
    """A random case: a small MDP (1–3 choices, 1–2 successors), labels a/b, positions."""
    counts = rng.integers(1, 4, size=n)
    succ = []
    for c in counts:
        rows = []
        for _ in range(c):
            t = rng.choice(n, size=rng.integers(1, 3), replace=False)
            p = rng.dirichlet(np.ones(len(t)))
            rows.append({int(a): float(b) for a, b in zip(t, p)})
        succ.append(rows)
    lab = {"a": np.flatnonzero(rng.random(n) < 0.35).tolist(),
           "b": np.flatnonzero(rng.random(n) < 0.35).tolist()}
    return {"formula": str(rng.choice(FORMULAS)), "succ": succ, "labels": lab,
            "positions": rng.random((n, 2)).round(3).tolist(), "r_n": -0.1, "r_d": 0.0}


def _mdp(case: dict) -> FiniteMDP:
    from ltlcert.certify.examples import chain_mdp

    return chain_mdp([[{int(k): v for k, v in d.items()} for d in rows] for rows in case["succ"]],
                     case["labels"])


_LDBAS: dict = {}


def _instance(case: dict):
    from ltlcert.automata.translate import translate

    f = case["formula"]
    if f not in _LDBAS:
        _LDBAS[f] = translate(f)
    block = None
    if "offsets" in case:            # a union (union_case): distances within each sub-case
        off = np.asarray(case["offsets"])
        block = np.repeat(np.arange(len(off) - 1), np.diff(off))
    return instance_from_mdp("search", _mdp(case), _LDBAS[f],
                             np.array(case["positions"]), r_n=case["r_n"], r_d=case["r_d"],
                             block=block)


def potential_failures(case: dict, gammas=HIGH_GAMMAS, r_g: float = 1.0,
                       bound: bool = True) -> dict:
    """Audit the potential reward on one case (or union, :func:`union_case`) at each γ:
    ``fail`` / ``not_max`` (states with Pmax > 0 and P_π* = 0 / with P_π* < Pmax − 1e-6,
    summed over γ), per sub-case flags ``sat_cases``, ``fail_cases``, ``not_max_cases``,
    ``bound`` (Theorem C's γ̂) and ``above_bound`` (γ swept above it). Raises ModelError
    if Theorem C is contradicted (P_π* < Pmax at a γ above the bound)."""
    from ltlcert.certify.audit import _pmax_values
    from ltlcert.certify.exact import satisfaction

    inst = _instance(case)
    prod = inst.prod
    off = np.asarray(case.get("offsets", [0, prod.mdp.n_states]))
    block = np.searchsorted(off, np.arange(prod.mdp.n_states), side="right") - 1
    which = block[prod.state_s]                                          # sub-case per state
    per = lambda mask: np.bincount(which[mask], minlength=len(off) - 1) > 0  # noqa: E731
    progress = shaped_reward(prod, inst.marks, inst.distance, r_g=1.0, r_n=inst.r_n).progress
    sat = positive_pmax(prod, progress)
    out = {"fail": 0, "not_max": 0, "above_bound": 0, "bound": None, "sat_cases": per(sat)}
    fail_any = np.zeros(prod.n_states, bool)
    short_any = np.zeros(prod.n_states, bool)
    if sat.any():
        pb = potential_bound(prod, progress) if bound else None
        out["bound"] = None if pb is None else pb.gamma_star
        if pb is not None and pb.gamma_star is not None and pb.gamma_star < 1 - GAMMA_LIMIT:
            # also check one γ above the bound (Theorem C: P_π* = Pmax there)
            gammas = sorted({*gammas, 1.0 - (1.0 - pb.gamma_star) / 4})
        u = _pmax_values(prod)
        for g in gammas:
            pr = potential_reward(prod, inst.marks, inst.distance, inst.annotated.sweep,
                                  r_g=r_g, gamma=g)
            pol = optimal_policy(prod, pr.reward, pr.discount, tie_tol=pr.tie_tol).policy
            fail = sat & ~positive_satisfaction(prod, pol, pr.progress)
            short = u - satisfaction(prod, pol, pr.progress) > 1e-6
            out["fail"] += int(fail.sum())
            out["not_max"] += int(short.sum())
            fail_any |= fail
            short_any |= short
            if pb is not None and pb.gamma_star is not None and g > pb.gamma_star:
                out["above_bound"] += 1
                if short.any():
                    raise ModelError(f"Theorem C contradicted at γ={g} (bound "
                                     f"{pb.gamma_star}) on {case['formula']}")
    out["fail_cases"], out["not_max_cases"] = per(fail_any), per(short_any)
    return out


def union_case(cases: list[dict]) -> dict:
    """One case made of several cases of the same formula, side by side (a block-diagonal MDP;
    distances within each block). Its product is the union of their products, and every
    theorem about finite products applies to it; the annotation is over the union's letters,
    which changes marks, levels and E-sets — the potential only — and may find fewer traps."""
    n = [len(c["succ"]) for c in cases]
    off = np.concatenate([[0], np.cumsum(n)])
    succ = [[{int(t) + int(o): p for t, p in d.items()} for d in rows]
            for c, o in zip(cases, off) for rows in c["succ"]]
    labels = {k: [int(i) + int(o) for c, o in zip(cases, off) for i in c["labels"][k]]
              for k in ("a", "b")}
    pos = np.concatenate([np.asarray(c["positions"]) for c in cases])
    return {"formula": cases[0]["formula"], "succ": succ, "labels": labels,
            "positions": pos.tolist(), "r_n": cases[0]["r_n"], "r_d": cases[0]["r_d"],
            "offsets": off.tolist()}


def search_potential(tries: int, seed: int = 0, gammas=HIGH_GAMMAS, batch: int = 100) -> dict:
    """Search ``tries`` random cases (``random_case``, the distribution of :func:`search`) for
    counterexamples to the potential reward.

    Pass 1, ``batch`` cases of a formula at a time as one union (:func:`union_case`): the
    cases whose optimum fails (Pmax > 0, P_π* = 0) or is not maximal (P_π* < Pmax) at some
    swept γ. Pass 2, each such *suspect* alone: Theorem C's bound γ̂ and the optimum at one γ
    above it. A counterexample to Theorem C (P_π* < Pmax above γ̂) raises ModelError
    (:func:`potential_failures`); ``below_bound`` counts the suspects found maximal above
    their own bound (Theorem C allows failures below it), ``unchecked`` those whose bound is
    unavailable or too close to 1 for the exact solver in floating point
    (1 − γ̂ < ``GAMMA_LIMIT``). ``satisfiable``, ``failing`` and ``not_maximal`` count cases.
    """
    rng = np.random.default_rng(seed)
    groups: dict[str, list[dict]] = {}
    st = {"tries": tries, "seed": seed, "gammas": list(gammas), "satisfiable": 0,
          "failing": 0, "not_maximal": 0, "below_bound": 0, "unchecked": 0}
    for _ in range(tries):
        case = random_case(rng)
        groups.setdefault(case["formula"], []).append(case)
    suspects = []
    for cases in groups.values():
        for k in range(0, len(cases), batch):
            part = cases[k:k + batch]
            r = potential_failures(union_case(part), gammas, bound=False)
            st["satisfiable"] += int(r["sat_cases"].sum())
            st["failing"] += int(r["fail_cases"].sum())
            st["not_maximal"] += int(r["not_max_cases"].sum())
            suspects += [part[i] for i in np.flatnonzero(r["fail_cases"] | r["not_max_cases"])]
    for case in suspects:
        r = potential_failures(case, gammas)
        if r["above_bound"] == 0:    # no bound, or one within GAMMA_LIMIT of 1
            st["unchecked"] += 1
        else:
            st["below_bound"] += 1   # maximal above the bound (else potential_failures raised)
    return st


def fails_always(case: dict, gammas=HIGH_GAMMAS, r_gs=R_GS) -> bool:
    """π* fails somewhere for every (r_g, γ) swept — and Theorem A is never contradicted."""
    inst = _instance(case)
    prod = inst.prod
    first = shaped_reward(prod, inst.marks, inst.distance, r_g=1.0, r_n=inst.r_n, r_d=inst.r_d)
    sat = positive_pmax(prod, first.progress)
    always = bool(sat.any())
    for r_g in r_gs:
        sr = shaped_reward(prod, inst.marks, inst.distance, r_g=r_g, r_n=inst.r_n, r_d=inst.r_d)
        bound = theorem_bound(prod, sr.is_rg, sr.progress, sr.M, r_g, k_max=50)
        for g in gammas:
            ok = positive_satisfaction(prod, optimal_policy(prod, sr.reward, g).policy,
                                       sr.progress)
            fail = sat & ~ok
            if (fail & (bound.gamma < g)).any():
                raise ModelError(f"Theorem A contradicted on {case} at r_g={r_g}, γ={g}")
            always &= bool(fail.any())
    return always


def shrink(case: dict) -> dict:
    """Greedily remove choices, then unreachable-from-nothing states, keeping the failure."""
    case = json.loads(json.dumps(case))
    changed = True
    while changed:
        changed = False
        for s, rows in enumerate(case["succ"]):
            for i in range(len(rows)):
                if len(rows) == 1:
                    break
                trial = json.loads(json.dumps(case))
                del trial["succ"][s][i]
                if fails_always(trial):
                    case, changed = trial, True
                    break
        for s in range(len(case["succ"])):
            trial = _drop_state(case, s)
            if trial is not None and fails_always(trial):
                case, changed = trial, True
                break
    return case


def _drop_state(case: dict, s: int) -> dict | None:
    """The case without state s (None if some choice needs it)."""
    if any(str(s) in map(str, d) for t, rows in enumerate(case["succ"]) if t != s
           for d in rows):
        return None
    keep = [t for t in range(len(case["succ"])) if t != s]
    new = {t: i for i, t in enumerate(keep)}
    out = json.loads(json.dumps(case))
    out["succ"] = [[{new[int(k)]: v for k, v in d.items()} for d in case["succ"][t]]
                   for t in keep]
    out["labels"] = {p: [new[t] for t in ts if t != s] for p, ts in case["labels"].items()}
    out["positions"] = [case["positions"][t] for t in keep]
    return out if keep else None


def search(tries: int, seed: int = 0, out: str | os.PathLike | None = None,
           limit: int = 3) -> list[dict]:
    """Draw ``tries`` cases; audit those violating H_P; shrink and save the counterexamples."""
    rng = np.random.default_rng(seed)
    found, lured = [], 0
    for t in range(tries):
        case = random_case(rng)
        inst = _instance(case)
        sr = shaped_reward(inst.prod, inst.marks, inst.distance, r_g=1.0, r_n=-0.1)
        if check_product(inst.prod, sr)["H_P"]:
            fails_always(case)  # still checks Theorem A on hypothesis-abiding cases
            continue
        lured += 1
        if fails_always(case):
            small = shrink(case)
            small["found"] = {"seed": seed, "try": t}
            found.append(small)
            if out is not None:
                _save(small, Path(out), len(found))
            if len(found) >= limit:
                break
    search.stats = {"tries": t + 1, "H_P_violated": lured, "found": len(found)}
    return found


def _save(case: dict, out: Path, k: int) -> None:
    from ltlcert.mdp.drn import write_drn

    out.mkdir(parents=True, exist_ok=True)
    name = f"ce{k}"
    path = out / f"{name}.json"
    inst = _instance(case)
    res = audit_instance(inst, [0.5, 0.9, 0.99, 0.999], list(R_GS), bound=False)
    case["audit"] = {k2: res[k2] for k2 in ("gamma_star_empirical", "H_P", "H_P_examples")}
    case["audit"]["sweep"] = [{k3: r[k3] for k3 in ("r_g", "gamma", "fail_all",
                                                     "failing_states")} for r in res["sweep"]]
    case["reproduce"] = f"python -m ltlcert.certify.search --replay {path}"
    case["drn"] = str(out / f"{name}.drn")
    write_drn(_mdp(case), out / f"{name}.drn")
    atomic_write_text(path, json.dumps(with_schema("counterexample", case), indent=1))


def replay(path: str | os.PathLike) -> dict:
    """Re-audit a saved counterexample; returns the audit dict."""
    case = json.loads(Path(path).read_text())
    return audit_instance(_instance(case), [0.5, 0.9, 0.99, 0.999], list(R_GS), bound=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tries", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="proofs/counterexamples")
    ap.add_argument("--replay", default=None)
    ap.add_argument("--reward-kind", choices=("paper", "potential"), default="paper")
    args = ap.parse_args(argv)
    if args.reward_kind == "potential":
        print(json.dumps(search_potential(args.tries, args.seed)))
        return 0
    if args.replay:
        res = replay(args.replay)
        print(json.dumps({"formula": json.loads(Path(args.replay).read_text())["formula"],
                          "gamma_star_empirical": res["gamma_star_empirical"],
                          "H_P": res["H_P"],
                          "fail": [(r["r_g"], r["gamma"], r["fail_all"]) for r in res["sweep"]]}))
        return 0
    found = search(args.tries, args.seed, args.out)
    print(f"{len(found)} counterexample(s) saved under {args.out}; {search.stats}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
