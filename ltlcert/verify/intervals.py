"""Interval arithmetic on numpy arrays (Moore 1966), the building block of the bounds.

An interval is a pair of arrays ``(lo, hi)`` of one shape with ``lo ≤ hi``. Every function
returns an interval that contains ``f(x)`` for every ``x`` of its input intervals (inclusion
isotonicity), computed in float64 with round-to-nearest. The rounding of these few operations
(relative 2⁻⁵³ each, on magnitudes ≤ 10) is covered by the padding the callers add
(:data:`PAD`), which is many orders of magnitude larger.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PAD", "pad", "imul", "icos", "isin", "iscale"]

#: Absolute padding added to every successor bound: it covers the float64 rounding of both
#: the simulator and the bound (a few dozen operations of relative error 2⁻⁵³ on values ≤ 10
#: give < 10⁻¹³) with a wide margin.
PAD = 1e-9

_TWO_PI = 2.0 * np.pi


def pad(lo: np.ndarray, hi: np.ndarray, eps: float = PAD) -> tuple[np.ndarray, np.ndarray]:
    """Widen an interval by ``eps`` (absolute) plus ``eps`` relative to its magnitude."""
    return lo - eps * (1.0 + np.abs(lo)), hi + eps * (1.0 + np.abs(hi))


def imul(alo: np.ndarray, ahi: np.ndarray, blo: np.ndarray, bhi: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray]:
    """[a] · [b]: min and max of the four endpoint products."""
    p = np.stack([alo * blo, alo * bhi, ahi * blo, ahi * bhi])
    return p.min(axis=0), p.max(axis=0)


def iscale(c: float, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """c · [x] for a scalar c."""
    return (c * lo, c * hi) if c >= 0 else (c * hi, c * lo)


def icos(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The exact range of cos over [lo, hi] (padded by :data:`PAD`).

    The extremes are at the endpoints or at the multiples of π inside: cos = 1 at 2kπ and
    −1 at (2k+1)π. Intervals of width ≥ 2π give [−1, 1].
    """
    clo, chi = np.cos(lo), np.cos(hi)
    out_lo, out_hi = np.minimum(clo, chi), np.maximum(clo, chi)
    has_max = np.ceil(lo / _TWO_PI) * _TWO_PI <= hi
    has_min = np.ceil((lo - np.pi) / _TWO_PI) * _TWO_PI + np.pi <= hi
    wide = hi - lo >= _TWO_PI
    out_hi = np.where(has_max | wide, 1.0, out_hi)
    out_lo = np.where(has_min | wide, -1.0, out_lo)
    return np.maximum(out_lo - PAD, -1.0), np.minimum(out_hi + PAD, 1.0)


def isin(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The range of sin over [lo, hi]: sin x = cos(x − π/2)."""
    return icos(lo - 0.5 * np.pi, hi - 0.5 * np.pi)
