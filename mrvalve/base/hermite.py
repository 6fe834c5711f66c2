"""Piecewise-cubic Hermite curves in numpy alone: PCHIP slopes and evaluation.

The B–H curves need only this much of scipy.interpolate. Importing that
package costs most of a short command's start-up (it pulls in scipy.optimize
and scipy.special), so the two pieces are written out here, following scipy's
`PchipInterpolator` (Fritsch–Butland interior slopes, the three-point end
formula) and `CubicHermiteSpline` (power-basis coefficients per interval,
evaluated in the same order as scipy's `PPoly`). The results equal scipy's to
the last bit; `tests/test_hermite.py` holds them to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


def pchip_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The slopes dy/dx at the knots of scipy's PCHIP (monotone) interpolant through (x, y).

    `x` strictly increasing, at least two points.

    >>> pchip_slopes(np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 2.0]))
    array([1., 1., 1.])
    """
    h = np.diff(x)
    m = np.diff(y) / h
    if len(x) == 2:
        return np.full(2, m[0])
    sign = np.sign(m)
    flat = (sign[1:] != sign[:-1]) | (m[1:] == 0) | (m[:-1] == 0)
    w1 = 2 * h[1:] + h[:-1]
    w2 = h[1:] + 2 * h[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = (w1 / m[:-1] + w2 / m[1:]) / (w1 + w2)
    d = np.zeros_like(y, dtype=float)
    d[1:-1][flat] = 0.0
    d[1:-1][~flat] = 1.0 / harmonic[~flat]
    d[0] = _end_slope(h[0], h[1], m[0], m[1])
    d[-1] = _end_slope(h[-1], h[-2], m[-1], m[-2])
    return d


def _end_slope(h0: float, h1: float, m0: float, m1: float) -> float:
    """The one-sided three-point end slope, limited to keep the curve monotone."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > abs(3 * m0):
        return 3 * m0
    return float(d)


@dataclass(frozen=True)
class HermiteCurve:
    """The cubic Hermite curve through (x, y) with slopes `d` at the knots, extrapolated by the end cubics."""

    x: np.ndarray
    c: np.ndarray  # (4, n-1) power-basis coefficients of each interval, highest degree first

    @classmethod
    def through(cls, x: ArrayLike, y: ArrayLike, d: ArrayLike) -> HermiteCurve:
        """The curve through knots `x` (increasing), values `y` and slopes `d`."""
        x, y, d = (np.asarray(a, dtype=float) for a in (x, y, d))
        dx = np.diff(x)
        slope = np.diff(y) / dx
        t = (d[:-1] + d[1:] - 2 * slope) / dx
        c = np.empty((4, len(dx)))
        c[0] = t / dx
        c[1] = (slope - d[:-1]) / dx - t
        c[2] = d[:-1]
        c[3] = y[:-1]
        return cls(x, c)

    def __call__(self, at: ArrayLike, nu: int = 0) -> np.ndarray:
        """The curve (`nu` = 0) or its first derivative (`nu` = 1) at `at`."""
        at = np.asarray(at, dtype=float)
        k = np.clip(np.searchsorted(self.x, at, side="right") - 1, 0, len(self.x) - 2)
        s = at - self.x[k]
        c = self.c[:, k]
        if nu == 0:  # scipy's PPoly sums c_j s^j from the lowest degree up
            return c[3] + c[2] * s + c[1] * (s * s) + c[0] * (s * s * s)
        if nu == 1:
            return c[2] + c[1] * s * 2 + c[0] * (s * s) * 3
        raise ValueError(f"derivative order {nu} is not supported (0 or 1)")
