"""Sensor calibration effects: pressure, current and flow-meter gains (with a current offset), each what it
says, and each named when hidden in a small campaign, against the physics that could mimic it."""

from __future__ import annotations

import numpy as np
import pytest
import shipped

from mrvalve.reconcile.fit import reconcile_settings, run_reconcile
from mrvalve.reconcile.measured import FlowCurve
from mrvalve.reconcile.sensors import flow_gain, gain
from mrvalve.reconcile.synthetic import campaign, case_design, synthesise

ORIGINAL = str(shipped.CONFIGS / "original_single_coil.yaml")
DUAL = str(shipped.CONFIGS / "dual_coil_051.yaml")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("calibration_tables")


def test_a_flow_meter_reading_high_shows_the_curve_at_flow_over_gain():
    q = np.tile(np.linspace(1e-5, 5e-4, 6), 2)
    curve = FlowCurve("f.csv", q, np.zeros(12), np.repeat([[0.0], [1.0]], 6, axis=0), np.arange(12))
    model = np.where(curve.currents[:, 0] > 0, 5e6 + 2e10 * q, 3e10 * q)  # two straight series
    shown = flow_gain(curve, model, 1.25)
    expected = np.where(curve.currents[:, 0] > 0, 5e6 + 2e10 * q / 1.25, 3e10 * q / 1.25)
    assert shown == pytest.approx(expected, rel=1e-12)  # exact for lines, extrapolated past the ends too
    assert gain(curve, model, 1.1, 2.0) == pytest.approx(1.1 * model + 2.0)



def test_a_flow_meter_gain_on_replicated_end_points_stays_finite():
    """Two readings at each end flow (replicates): the end segments have zero length, which made the
    extrapolation divide by zero and the fit crash on NaN residuals; replicates are averaged first."""
    q = np.array([1e-4, 1e-4, 2e-4, 3e-4, 4e-4, 4e-4])
    curve = FlowCurve("f.csv", q, np.zeros(6), np.zeros((6, 1)), np.arange(6))
    shown = flow_gain(curve, 3e10 * q + np.array([1.0, -1.0, 0.0, 0.0, 1.0, -1.0]), 1.1)
    assert np.all(np.isfinite(shown))
    assert shown == pytest.approx(3e10 * q / 1.1, rel=1e-6)

@pytest.mark.parametrize("effect_id, values, which, kinds, others", [
    ("pressure_sensor_gain", {"gain": 1.06}, ORIGINAL, ("dp_flow",),
     ["yield_stress_scale", "minor_losses", "friction_offset", "flow_meter_gain"]),
    ("flow_meter_gain", {"gain": 0.93}, ORIGINAL, ("dp_flow",),
     ["yield_stress_scale", "minor_losses", "friction_offset", "pressure_sensor_gain"]),
    pytest.param("current_sensor_gain", {"gain": 1.05}, DUAL, ("current_step",),
                 ["source_resistance", "coil_heating"], marks=pytest.mark.slow),  # eddy-free but a 1-minute fit
])
def test_a_hidden_calibration_error_is_named(effect_id, values, which, kinds, others, cache):
    design = case_design(which)
    rng = np.random.default_rng(3)
    data = synthesise(design, campaign(design, kinds, flows=12), {effect_id: values}, 0.005, rng, cache)
    rec = run_reconcile(design, data, reconcile_settings(design, candidates=[effect_id, *others]), cache_dir=cache)
    assert rec.final.effects == (effect_id,), rec.verdict
    assert rec.outcome == "explained", rec.verdict
    (name, true), = values.items()
    lo, hi = rec.final.intervals[f"{effect_id}.{name}"]
    assert lo <= true <= hi and rec.final.values[f"{effect_id}.{name}"] == pytest.approx(true, rel=0.01)
