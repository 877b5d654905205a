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
from ltlcert.certify.reward import shaped_reward
from ltlcert.errors import ModelError
from ltlcert.mdp.model import FiniteMDP
from ltlcert.outputs import atomic_write_text, with_schema

__all__ = ["FORMULAS", "random_case", "fails_always", "shrink", "search", "replay"]

FORMULAS = ("GF(a & X b)", "GF a & GF b", "G(a -> F b)", "GF(a & X X b)", "F(a & F b)",
            "FG a | GF b", "GF a & FG !b", "F(a & F b) | F(b & (!a U (a & b)))")
HIGH_GAMMAS = (0.99, 0.999)
R_GS = (1.0, 10.0, 100.0, 1000.0)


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


def _instance(case: dict):
    from ltlcert.automata.translate import translate

    return instance_from_mdp("search", _mdp(case), translate(case["formula"]),
                             np.array(case["positions"]), r_n=case["r_n"], r_d=case["r_d"])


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
    args = ap.parse_args(argv)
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
