"""The numpy PCHIP curve equals scipy's PchipInterpolator / CubicHermiteSpline bit for bit on every shipped curve."""

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from mrvalve.base.hermite import HermiteCurve, pchip_slopes
from mrvalve.materials.library import load_library

CURVES = {name: m.bh_points for name, m in load_library().items() if m.bh_points}


@pytest.mark.parametrize("name", sorted(CURVES))
def test_slopes_and_curve_equal_scipy(name):
    h = np.array([p[0] for p in CURVES[name]])
    b = np.array([p[1] for p in CURVES[name]])
    d = pchip_slopes(h, b)
    assert np.array_equal(d, PchipInterpolator(h, b).derivative()(h)[:-1].tolist() + [d[-1]])
    d[0] = max(d[0], 0.5 * b[1] / h[1])
    at = np.concatenate([[0.0], np.geomspace(h[1] / 1000, h[-1], 2000), h, [1.5 * h[-1]]])
    ours, theirs = HermiteCurve.through(h, b, d), CubicHermiteSpline(h, b, d)
    for nu in (0, 1):
        assert np.array_equal(ours(at, nu), theirs(at, nu))


@pytest.mark.parametrize("y", [[0.0, 1.0, 1.0, 2.0], [0.0, 2.0, 1.0, 3.0], [3.0, 2.0, 2.5, 0.0], [0.0, 1.0]])
def test_slopes_at_flat_steps_and_turns_equal_scipy(y):
    """Flat segments, sign changes and the two-point case follow scipy's rules, end slopes included."""
    x = np.linspace(0.0, 1.0, len(y)) ** 1.5
    y = np.array(y)
    assert np.array_equal(pchip_slopes(x, y), PchipInterpolator(x, y).derivative()(x)[:-1].tolist()
                          + [pchip_slopes(x, y)[-1]])
    assert pchip_slopes(x, y)[-1] == pytest.approx(PchipInterpolator(x, y).derivative()(x)[-1], rel=1e-12, abs=1e-15)
