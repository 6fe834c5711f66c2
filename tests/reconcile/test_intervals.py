"""95 % intervals that keep their coverage when the model form is not quite right: residuals that run together
along a sweep count as fewer independent points."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shipped

from mrvalve.reconcile.fit import reconcile_settings, run_reconcile
from mrvalve.reconcile.measured import FlowCurve
from mrvalve.reconcile.noise import series_correlation
from mrvalve.reconcile.synthetic import campaign, case_design, synthesise

ORIGINAL = str(shipped.CONFIGS / "original_single_coil.yaml")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("interval_tables")


def test_residual_correlation_along_each_series():
    flow = np.tile(np.linspace(1e-5, 5e-4, 20), 2)
    curve = FlowCurve("f.csv", flow, np.zeros(40), np.repeat([[0.0], [1.0]], 20, axis=0), np.arange(40))
    rng = np.random.default_rng(0)
    assert series_correlation(curve, rng.normal(size=40)) < 0.3
    wave = np.sin(np.linspace(0, 2 * np.pi, 20))
    assert series_correlation(curve, np.r_[wave, -wave]) > 0.7  # a shape, not noise; the series do not join


@pytest.mark.slow  # 1-7 s: in the slow tier, so the edit loop stays under 2.5 min
def test_an_interval_covers_the_truth_under_a_model_form_misfit(cache):
    """Minor losses K = 5 with a ±3 % wave over the flow range that no effect holds: K is fitted off by up to
    15 %; its 95 % interval (widened for the residuals that run together) still covers 5 in ≥ 9 of 10 seeds
    (7 of 10 with the reduced χ² alone)."""
    design = case_design(ORIGINAL)
    (clean,) = synthesise(design, campaign(design, ("dp_flow",), flows=12), {"minor_losses": {"K": 5.0}}, 0.0,
                          np.random.default_rng(0), cache)
    q = clean.flow / clean.flow.max()
    covered = 0
    for seed in range(10):
        rng = np.random.default_rng(seed)
        y = clean.values * (1 + 0.03 * np.sin(2.5 * np.pi * q + rng.uniform(0, 2 * np.pi)))
        y = y + rng.normal(0, 0.005 * np.ptp(clean.values), len(q))
        rec = run_reconcile(design, (replace(clean, dp=y),), reconcile_settings(design, candidates=["minor_losses"]),
                        cache_dir=cache)
        lo, hi = rec.final.intervals["minor_losses.K"]
        covered += lo <= 5.0 <= hi
    print(f"covered {covered}/10")
    assert covered >= 9
