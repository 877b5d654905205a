"""Pool the seeds of several reproduction reports of the same config (disjoint seed sets).

    python experiments/scripts/pool_seeds.py CONFIG SUMMARY_JSON [SUMMARY_JSON ...]

e.g. ``python experiments/scripts/pool_seeds.py example1 experiments/results/summary.json
experiments/results/first-reproduction-8e65ffb/example1_seeds3-5/summary.json``. Prints, per method, every seed's rate
on the 30 evaluation states and on the 1,000-state set, the mean ± std over all seeds, the
pooled 95% Clopper–Pearson interval, and the gap ours − standard (Newcombe, pooled; Welch's t
over the per-seed rates for the seed level). The
reports must be of the same budget and evaluation sets (checked) and of different seeds.
"""

from __future__ import annotations

import json
import sys

from ltlcert.errors import ConfigError
from ltlcert.reproduce.stats import (clopper_pearson, mean_std, newcombe_difference,
                                     welch_difference)

KEYS = ("steps", "episode_steps", "horizon", "n_states", "n_states_1000")


def pooled(config: str, paths: list[str]) -> dict[str, dict]:
    """{method: {seeds, per-seed rates, mean/std, pooled counts and CI}} over all reports."""
    out: dict[str, dict] = {}
    for path in paths:
        with open(path) as fh:
            summary = json.load(fh)
        if config not in summary:
            raise ConfigError(f"{path}: no config {config!r} (has {', '.join(summary)})")
        for method, e in summary[config].items():
            acc = out.setdefault(method, {"seeds": [], **{k: e.get(k) for k in KEYS}})
            for k in KEYS:
                if acc[k] != e.get(k):
                    raise ConfigError(f"{path}: {config}/{method} has {k} = {e.get(k)}, "
                                      f"the other reports {acc[k]}")
            if set(acc["seeds"]) & set(e["seed_ids"]):
                raise ConfigError(f"{path}: seeds {e['seed_ids']} overlap {acc['seeds']}")
            acc["seeds"] += e["seed_ids"]
            for pre in ("success", "success_1000"):
                acc.setdefault(f"{pre}_per_seed", []).extend(e[f"{pre}_per_seed"])
                for c in ("successes", "trials"):
                    acc[f"{pre}_{c}"] = acc.get(f"{pre}_{c}", 0) + e[f"{pre}_{c}"]
    for acc in out.values():
        for pre in ("success", "success_1000"):
            acc[f"{pre}_mean"], acc[f"{pre}_std"] = mean_std(acc[f"{pre}_per_seed"])
            acc[f"{pre}_ci_pooled"] = clopper_pearson(acc[f"{pre}_successes"],
                                                      acc[f"{pre}_trials"])
    return out


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    res = pooled(argv[0], argv[1:])
    pct = lambda x: f"{100 * x:.1f}"   # noqa: E731
    for method, a in res.items():
        for pre, name in (("success", "30 states"), ("success_1000", "1,000 states")):
            lo, hi = a[f"{pre}_ci_pooled"]
            print(f"{argv[0]} {method:8s} {name:12s} seeds {a['seeds']}: "
                  f"{', '.join(pct(r) for r in a[f'{pre}_per_seed'])} → "
                  f"{pct(a[f'{pre}_mean'])} ± {pct(a[f'{pre}_std'])}% "
                  f"[{pct(lo)}, {pct(hi)}] ({a[f'{pre}_successes']}/{a[f'{pre}_trials']})")
    if {"fixed", "uniform"} <= set(res):
        u, f = res["uniform"], res["fixed"]
        for pre in ("success", "success_1000"):
            d, lo, hi = newcombe_difference(u[f"{pre}_successes"], u[f"{pre}_trials"],
                                            f[f"{pre}_successes"], f[f"{pre}_trials"])
            _, wlo, whi = welch_difference(u[f"{pre}_per_seed"], f[f"{pre}_per_seed"])
            seed = "" if wlo is None else f"; seed level (Welch) [{pct(wlo)}, {pct(whi)}]"
            print(f"{argv[0]} gap ours − standard ({pre}): {100 * d:+.1f} pp "
                  f"[{pct(lo)}, {pct(hi)}] (pooled){seed}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
