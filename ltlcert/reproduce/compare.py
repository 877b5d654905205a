"""Two reproductions side by side: is the candidate's success higher, lower, or not
distinguishable from the baseline's, config by config and method by method?

``ltlcert compare BASELINE CANDIDATE`` reads two ``summary.json`` files of ``ltlcert
reproduce`` (e.g. the committed runs with the paper's reward R_p and the runs with
``reward.kind = "potential"``, or ``on_regress = "trap"`` against ``"penalize"``) and, for
every (config, method) that both evaluated (the others are listed), compares the per-seed success rates on the 30
states (Table 1's measure) at the seed level:

* Welch's t interval of the difference of the means (candidate − baseline) — the question
  "would a new seed of the candidate do better than a new seed of the baseline?";
* the two-sided Mann–Whitney U p-value on the same per-seed rates (no normality assumed);
* the pooled rates on the large set with Newcombe's interval, which is conditional on the
  trained seeds (how these policies do, not how the method does).

The **verdict** reads the Welch interval only: ``higher`` if it lies above 0, ``lower`` if
below, ``no seed-level difference`` otherwise, and ``too few seeds`` with fewer than two a
side. It is no stronger than the interval: "no difference" means the seeds cannot tell, not
that the two are equal.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

from ltlcert.errors import ConfigError
from ltlcert.reproduce import stats

__all__ = ["load_summary", "compare_summaries", "comparison_markdown", "VERDICTS"]

VERDICTS = ("higher", "lower", "no seed-level difference", "too few seeds")
_METHODS = ("fixed", "uniform")


def load_summary(path: str | Path) -> dict[str, Any]:
    """The per-config entries of a ``summary.json`` (a file or the report directory holding
    one). ConfigError naming the file when it is missing, not JSON, or not a summary."""
    from ltlcert.inputs import read_json

    p = Path(path)
    if p.is_dir():
        p = p / "summary.json"
    data = read_json(p)
    schema = data.get("schema", "") if isinstance(data, dict) else ""
    if not str(schema).startswith("ltlcert.summary/"):
        raise ConfigError(f"{p}: not a summary.json of ltlcert reproduce (schema "
                          f"{schema!r}, expected 'ltlcert.summary/…')")
    out = {k: v for k, v in data.items() if k != "schema"}
    for stem, entry in out.items():
        if not isinstance(entry, dict):
            raise ConfigError(f"{p}: {stem!r} must be an object of methods, got "
                              f"{type(entry).__name__}")
        for method in _METHODS:
            if entry.get(method) is not None:
                _check_entry(entry[method], f"{p}: {stem}.{method}")
    return out


def _check_entry(entry: Any, where: str) -> None:
    """ConfigError (naming ``where`` and the field) unless the fields compare reads are
    sound: rates in [0, 1] (finite), counts nonnegative integers, successes ≤ trials."""
    if not isinstance(entry, dict):
        raise ConfigError(f"{where}: must be an object, got {type(entry).__name__}")
    rates = entry.get("success_per_seed", [])
    if not isinstance(rates, list) or not all(
            isinstance(r, (int, float)) and not isinstance(r, bool) and 0.0 <= r <= 1.0
            for r in rates):     # NaN fails 0 <= r
        raise ConfigError(f"{where}.success_per_seed: must be a list of rates in [0, 1], got "
                          f"{rates!r}")
    k, n = entry.get("success_1000_successes"), entry.get("success_1000_trials")
    for key, value in (("success_1000_successes", k), ("success_1000_trials", n)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < 0):
            raise ConfigError(f"{where}.{key}: must be a nonnegative integer, got {value!r}")
    if (k is None) != (n is None) or (k is not None and k > n):
        raise ConfigError(f"{where}: success_1000_successes {k!r} and success_1000_trials "
                          f"{n!r} must both be given, successes ≤ trials")


def _rates(entry: Mapping[str, Any] | None) -> list[float]:
    return [float(r) for r in (entry or {}).get("success_per_seed", [])]


def _verdict(lo: float | None, hi: float | None) -> str:
    if lo is None or hi is None:
        return "too few seeds"
    if lo > 0:
        return "higher"
    if hi < 0:
        return "lower"
    return "no seed-level difference"


def _row(stem: str, method: str, base: Mapping[str, Any],
         cand: Mapping[str, Any]) -> dict[str, Any]:
    """The comparison of one (config, method) that both sides evaluated (≥ 1 seed each)."""
    x, y = _rates(cand), _rates(base)
    row: dict[str, Any] = {"config": stem, "method": method,
                           "baseline_per_seed": y, "candidate_per_seed": x,
                           "baseline_seeds": len(y), "candidate_seeds": len(x)}
    for side, r in (("baseline", y), ("candidate", x)):
        row[f"{side}_mean"], row[f"{side}_std"] = stats.mean_std(r)
    d, lo, hi = stats.welch_difference(x, y)
    row.update(difference=d, welch_ci=None if lo is None else [lo, hi],
               mann_whitney_p_two_sided=stats.mann_whitney_two_sided(x, y),
               verdict=_verdict(lo, hi))
    kb, nb = base.get("success_1000_successes"), base.get("success_1000_trials")
    kc, nc = cand.get("success_1000_successes"), cand.get("success_1000_trials")
    if nb and nc:
        d, lo, hi = stats.newcombe_difference(kc, nc, kb, nb)
        row["large_set"] = {"baseline": [kb, nb], "candidate": [kc, nc], "difference": d,
                            "newcombe_ci": [lo, hi]}
    else:
        row["large_set"] = None
    return row


def compare_summaries(baseline: Mapping[str, Any], candidate: Mapping[str, Any]
                      ) -> tuple[list[dict[str, Any]], list[str]]:
    """(rows, not compared): one row per (config, method) that both summaries evaluated (a
    config of both, in the baseline's order, then the candidate's own), and the
    ``config/method`` labels that only one side evaluated. ConfigError when the two share
    no config."""
    if not any(s in candidate for s in baseline):
        raise ConfigError(f"the two summaries share no config (baseline: "
                          f"{', '.join(baseline) or 'none'}; candidate: "
                          f"{', '.join(candidate) or 'none'})")
    rows, alone = [], []
    for stem in [*baseline, *(s for s in candidate if s not in baseline)]:
        for method in _METHODS:
            b = (baseline.get(stem) or {}).get(method)
            c = (candidate.get(stem) or {}).get(method)
            if _rates(b) and _rates(c):
                rows.append(_row(stem, method, b, c))
            elif _rates(b) or _rates(c):
                alone.append(f"{stem}/{method}")
    return rows, alone


def _pct(x: float | None) -> str:
    return "–" if x is None else f"{100 * x:.1f}"


def _side(row: Mapping[str, Any], side: str) -> str:
    n = row[f"{side}_seeds"]
    if not n:
        return "–"
    if n == 1:
        return f"{_pct(row[f'{side}_mean'])} (1)"
    return f"{_pct(row[f'{side}_mean'])} ± {_pct(row[f'{side}_std'])} ({n})"


def comparison_markdown(rows: Sequence[Mapping[str, Any]], labels: Sequence[str],
                        not_compared: Sequence[str] = ()) -> str:
    """The rows as a Markdown table, with a legend naming the two sides and the tests, and
    the (config, method) pairs that only one side evaluated."""
    from ltlcert.reproduce.report import format_table

    base, cand = labels
    body = []
    for r in rows:
        ci = r["welch_ci"]
        mw = r["mann_whitney_p_two_sided"]
        ls = r["large_set"]
        body.append([
            r["config"], "ours" if r["method"] == "uniform" else "standard",
            _side(r, "baseline"), _side(r, "candidate"),
            "–" if r["difference"] is None else f"{100 * r['difference']:+.1f}",
            "–" if ci is None else f"[{100 * ci[0]:+.1f}, {100 * ci[1]:+.1f}]",
            "–" if mw is None else f"{mw:.3g}",
            "–" if ls is None else (f"{100 * ls['baseline'][0] / ls['baseline'][1]:.1f} → "
                                    f"{100 * ls['candidate'][0] / ls['candidate'][1]:.1f}"),
            r["verdict"]])
    legend = (f"Success on the 30 states, % (mean ± std over seeds, seed count): baseline "
              f"**{base}**, candidate **{cand}**. Gap = candidate − baseline; Welch 95% "
              f"interval and two-sided Mann–Whitney U p over per-seed rates; the verdict "
              f"reads the Welch interval only (\"no seed-level difference\": the seeds "
              f"cannot tell). Large set: pooled success on the 1,000 states, conditional on "
              f"the trained seeds.\n\n")
    tail = (f"\n\nNot compared (evaluated by one side only): {', '.join(not_compared)}."
            if not_compared else "")
    return legend + format_table(
        ["config", "method", base, cand, "gap (pp)", "Welch 95%", "Mann–Whitney p",
         "1,000 states", "verdict"], body) + tail
