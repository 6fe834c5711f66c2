"""σ's own uncertainty: its effective degrees of freedom match the scatter of σ² over repeated noise, replicates
add to them, and the thresholds (systematic bins, the gap of noise alone) widen with them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mrvalve.reconcile.measured import FlowCurve
from mrvalve.reconcile.noise import Z_SYSTEMATIC, Noise, noise_model, z_limit
from mrvalve.reconcile.residuals import gap_spread, systematic_regions

SIGMA = 1e3  # Pa


def _sweeps(series: int, points: int, replicates: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(flow, currents, clean ΔP) of `series` curved sweeps of `points` flows, each flow recorded `replicates`
    times."""
    q = np.repeat(np.linspace(0.04, 0.5, points), replicates) * 1e-3
    flow = np.tile(q, series)
    currents = np.repeat(np.arange(series) * 0.5, points * replicates)[:, None]
    clean = 1e5 * (3 * flow / 5e-4 + (flow / 5e-4) ** 2) * (1 + currents[:, 0])
    return flow, currents, clean


def _curve(flow, currents, dp):
    return FlowCurve("f.csv", flow, dp, currents, np.arange(2, len(flow) + 2))


@pytest.mark.parametrize("series, points, replicates", [(1, 12, 1), (3, 12, 1), (3, 6, 2)])
def test_sigma_degrees_of_freedom_match_its_scatter(series, points, replicates):
    """Var(σ̂²/σ²) = 2/ν for a σ² of ν degrees of freedom: the claimed ν is within 25 % of 2/Var over 400 draws."""
    flow, currents, clean = _sweeps(series, points, replicates)
    rng = np.random.default_rng(series * 100 + points)
    s2, dof = [], []
    for _ in range(400):
        n = noise_model(_curve(flow, currents, clean + rng.normal(0.0, SIGMA, len(flow))))
        s2.append((n.sigma / SIGMA) ** 2)
        dof.append(n.dof)
    empirical = 2.0 / np.var(s2)
    print(f"{series}×{points}×{replicates}: claimed ν = {np.median(dof):.1f}, empirical 2/Var(σ̂²) = {empirical:.1f}")
    assert np.median(dof) == pytest.approx(empirical, rel=0.25)


def test_replicates_add_degrees_of_freedom():
    flow, currents, clean = _sweeps(3, 6, 1)
    once = noise_model(_curve(flow, currents, clean))
    flow2, currents2, clean2 = _sweeps(3, 6, 2)
    rng = np.random.default_rng(3)
    twice = noise_model(_curve(flow2, currents2, clean2 + rng.normal(0.0, SIGMA, len(flow2))))
    assert twice.dof > 2 * once.dof
    assert twice.sigma == pytest.approx(SIGMA, rel=0.5)


def test_thresholds_widen_with_sigmas_uncertainty():
    assert z_limit(math.inf) == Z_SYSTEMATIC and z_limit(1e3) == pytest.approx(Z_SYSTEMATIC, rel=0.02)
    assert z_limit(7.0) > 8.0 > z_limit(12.0) > 5.5
    assert gap_spread(36, 7.3) > 2.0 > gap_spread(55, 11.0) > gap_spread(240, 650) > 1.0


def test_a_bin_at_z_6_is_systematic_for_a_known_sigma_only():
    """An offset of 6 standard errors over a third of one sweep: systematic with σ known, noise when σ comes
    from 12 points (ν ≈ 2.4, where a σ̂ half the true one is common)."""
    flow, currents, clean = _sweeps(1, 12)
    offset = np.zeros(len(flow))
    offset[8:] = 6.0 * SIGMA / math.sqrt(4) * 1.05  # the last third: 4 points
    assert systematic_regions(_curve(flow, currents, clean), clean + offset, Noise(SIGMA), ("coil",))
    short = Noise(SIGMA, dof=2.4)
    assert systematic_regions(_curve(flow, currents, clean), clean + offset, short, ("coil",)) == []
