"""Binomial intervals for success rates: Clopper–Pearson for a rate, Newcombe for a gap.

Clopper–Pearson (1934) is the exact ("conservative") 95% interval of a binomial proportion,
the one the paper's comparison needs with 30 trials (``ltlcert.rl.evaluate`` computes it). The gap between two methods is a
difference of independent proportions; its interval is Newcombe's (1998, method 10) hybrid
score interval built from the two Wilson intervals, which keeps its coverage at small n.

Both treat every (seed, state) trace as an independent trial, so they are conditional on the
seeds that were trained: they say how well *these* policies do, not how well the method does
for a new seed. Seeds differ far more than binomial noise allows (example 1, standard: 76.7%,
0%, 73.3%), so the seed-level question needs the per-seed rates themselves:
:func:`welch_difference` is Welch's t interval for the difference of the mean per-seed rates
(the 30 states held fixed). With 3 seeds per method it is wide, as it should be.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

__all__ = ["clopper_pearson", "wilson", "newcombe_difference", "welch_difference", "mean_std",
           "mann_whitney_greater", "mann_whitney_two_sided", "t_greater_than",
           "binomial_greater_than"]


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact interval (lo, hi) of k successes in n trials (``ltlcert.rl.evaluate``'s), and
    (0, 1) when there are no trials (e.g. no satisfiable state)."""
    from ltlcert.rl.evaluate import clopper_pearson as cp

    return (0.0, 1.0) if n <= 0 else cp(int(k), int(n), 1.0 - level)


def wilson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval (lo, hi) of k successes in n trials."""
    if n <= 0:
        return (0.0, 1.0)
    z = float(stats.norm.ppf(0.5 + level / 2.0))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def newcombe_difference(k1: int, n1: int, k2: int, n2: int,
                        level: float = 0.95) -> tuple[float, float, float]:
    """(d, lo, hi) for d = k1/n1 − k2/n2 (Newcombe 1998, method 10)."""
    p1, p2 = k1 / max(n1, 1), k2 / max(n2, 1)
    l1, u1 = wilson(k1, n1, level)
    l2, u2 = wilson(k2, n2, level)
    d = p1 - p2
    lo = d - math.sqrt((p1 - l1) ** 2 + (u2 - p2) ** 2)
    hi = d + math.sqrt((u1 - p1) ** 2 + (p2 - l2) ** 2)
    return (d, max(-1.0, lo), min(1.0, hi))


def welch_difference(x, y, level: float = 0.95) -> tuple[float, float | None, float | None]:
    """(d, lo, hi) for d = mean(x) − mean(y) of per-seed rates, Welch's t interval with the
    Welch–Satterthwaite degrees of freedom; (d, None, None) with fewer than 2 seeds a side.
    Zero spread on both sides gives the point interval (d, d)."""
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    d = float(x.mean() - y.mean())
    if x.size < 2 or y.size < 2:
        return (d, None, None)
    vx, vy = x.var(ddof=1) / x.size, y.var(ddof=1) / y.size
    se = math.sqrt(vx + vy)
    if se == 0.0:
        return (d, d, d)
    df = (vx + vy) ** 2 / (vx ** 2 / (x.size - 1) + vy ** 2 / (y.size - 1))
    half = float(stats.t.ppf(0.5 + level / 2.0, df)) * se
    return (d, max(-1.0, d - half), min(1.0, d + half))


def mean_std(values) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof = 1; 0 for a single value) over seeds."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return (float("nan"), float("nan"))
    return (float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else 0.0)


def mann_whitney_greater(x, y) -> float | None:
    """One-sided p-value of the Mann–Whitney U test that per-seed rates ``x`` tend to exceed
    ``y`` (H1: P(X > Y) > 1/2), exact where scipy can be (no ties, small n), else the normal
    approximation with tie correction; None with fewer than 2 seeds a side. With 6 seeds a
    side the smallest attainable p is 1/924 ≈ 0.0011."""
    return _mann_whitney(x, y, "greater")


def mann_whitney_two_sided(x, y) -> float | None:
    """Two-sided p-value of the same test (H1: P(X > Y) ≠ 1/2), for comparisons without a
    direction fixed in advance (``ltlcert compare``)."""
    return _mann_whitney(x, y, "two-sided")


def _mann_whitney(x, y, alternative: str) -> float | None:
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.size < 2 or y.size < 2:
        return None
    if np.all(x == x[0]) and np.all(y == x[0]):
        return 1.0    # identical samples: no evidence either way (scipy would divide by 0)
    return float(stats.mannwhitneyu(x, y, alternative=alternative, method="auto").pvalue)


def t_greater_than(x, value: float) -> float | None:
    """One-sided p-value of the one-sample t test H1: mean(x) > ``value`` over per-seed
    rates ``x`` (the seed-level question: does a new seed beat ``value`` on average?); None
    with fewer than 2 seeds. Zero spread gives 0 or 1 (the mean is exact)."""
    x = np.asarray(x, dtype=np.float64)
    if x.size < 2:
        return None
    if np.all(x == x[0]):
        return 0.0 if x[0] > value else 1.0
    return float(stats.ttest_1samp(x, value, alternative="greater").pvalue)


def binomial_greater_than(k: int, n: int, value: float) -> float | None:
    """One-sided exact binomial p-value H1: p > ``value`` for k successes in n pooled traces
    (conditional on the trained seeds, like the pooled intervals); None without trials."""
    if n <= 0:
        return None
    return float(stats.binomtest(int(k), int(n), float(value), alternative="greater").pvalue)
