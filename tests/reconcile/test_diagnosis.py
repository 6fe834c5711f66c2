"""The diagnosis of a residual nothing in the library fits: per kind, what it looks like in physical terms and
which quantities could produce it; unit slips name the column to check. Out-of-library changes of clean
campaign data (synthetic.campaign), with noise."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shipped

from mrvalve.reconcile.diagnosis import diagnose
from mrvalve.reconcile.fit import reconcile_settings, run_reconcile
from mrvalve.reconcile.measured import CurrentStep, FieldCurve, FlowCurve, PressureStep
from mrvalve.reconcile.noise import noise_model, observed
from mrvalve.reconcile.synthetic import campaign, case_design, synthesise

ORIGINAL = str(shipped.CONFIGS / "original_single_coil.yaml")


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """Noise-free campaign of the original valve: every kind, the model's own values."""
    design = case_design(ORIGINAL)
    cache = tmp_path_factory.mktemp("diagnosis_tables")
    kinds = ("dp_flow", "current_step", "field", "dp_step")
    return design, cache, synthesise(design, campaign(design, kinds, flows=12), {}, 0.0, np.random.default_rng(0),
                                     cache)


def _of(data, kind):
    return next(m for m in data if isinstance(m, kind))


def _noisy(m, y, seed=1, level=0.003):
    rng = np.random.default_rng(seed)
    return replace(m, **{m.values_field: y + rng.normal(0.0, level * np.ptp(observed(m)), len(y))})


def _findings(m, model):
    return [f.describe() for f in diagnose([m], [model], [noise_model(m)])]


def test_a_model_that_fits_has_no_finding(clean):
    _, _, data = clean
    for m in data:
        assert _findings(_noisy(m, observed(m)), observed(m)) == [], m.label


def test_a_current_column_in_ma_is_a_unit_slip(clean):
    _, _, data = clean
    step = _of(data, CurrentStep)
    (text,) = _findings(_noisy(step, 1000 * observed(step)), observed(step))
    assert "1e+03× the model's V/R" in text and "check the unit of the current column" in text


def test_a_time_column_in_seconds_headed_ms_is_a_unit_slip(clean):
    """t_ms over seconds: every time reads 1000× short, so the data rise 1000× faster than L/R."""
    design, cache, data = clean
    step = _of(data, CurrentStep)
    fast = replace(step, t=step.t / 1000)
    (model,) = synthesise(design, (fast,), {}, 0.0, np.random.default_rng(0), cache)
    texts = _findings(replace(fast, current=observed(_noisy(step, observed(step)))), observed(model))
    (text,) = texts
    assert "faster than the coil's L/R" in text and "the time column (t_ms over seconds?)" in text


def test_steady_current_and_rise_time_against_v_over_r_and_l_over_r(clean):
    _, _, data = clean
    step = _of(data, CurrentStep)
    y = observed(step)
    texts = _findings(_noisy(step, 0.92 * np.interp(step.t / 1.5, step.t, y)), y)
    assert any("steady current is 8." in t and "% low against the model's V/R" in t and "supply voltage" in t
               for t in texts), texts
    assert any("as slowly as the coil's L/R" in t and "inductance" in t for t in texts), texts


def test_field_per_ampere_low(clean):
    _, _, data = clean
    field = _of(data, FieldCurve)
    (text,) = _findings(_noisy(field, 0.9 * observed(field)), observed(field))
    assert "field per ampere is 9.9% low" in text or "field per ampere is 10.0% low" in text, text
    assert "gap width" in text


def test_off_state_scaling_with_flow_and_field_part_low(clean):
    _, _, data = clean
    flow = _of(data, FlowCurve)
    y = observed(flow).copy()
    off = ~np.any(flow.currents, axis=1)
    q = flow.flow / np.exp(np.mean(np.log(flow.flow)))
    y[off] *= q[off] ** 0.15  # off-state grows faster with flow than the model's
    texts = _findings(_noisy(flow, y), observed(flow))
    assert any("off-state ΔP" in t and "scales as Q^+0.1" in t and "minor losses" in t for t in texts), texts
    y = observed(flow).copy()
    base = np.interp(flow.flow, flow.flow[off], y[off])
    y[~off] = base[~off] + 0.85 * (y[~off] - base[~off])  # field part 15 % low
    texts = _findings(_noisy(flow, y), observed(flow))
    assert any("field part of ΔP is 15" in t and "low" in t and "yield stress" in t for t in texts), texts


def test_a_setting_recorded_again_reads_differently(clean):
    """The off state recorded first and again last; the second time 8 % high (remanence, warming), at a noise of
    0.1 % of the file's range (about 1 % of the off state's ΔP)."""
    _, _, data = clean
    flow = _of(data, FlowCurve)
    off = np.nonzero(~np.any(flow.currents, axis=1))[0]
    again = replace(flow, flow=np.r_[flow.flow, flow.flow[off]], dp=np.r_[flow.dp, 1.08 * flow.dp[off]],
                    currents=np.vstack([flow.currents, flow.currents[off]]),
                    lines=np.r_[flow.lines, flow.lines[-1] + 1 + np.arange(len(off))])
    model = np.r_[flow.dp, flow.dp[off]]
    texts = _findings(_noisy(again, observed(again), level=0.001), model)
    assert any("when recorded again" in t and "recording order" in t and "remanent" in t for t in texts), texts


def test_pressure_step_rise_time(clean):
    _, _, data = clean
    step = _of(data, PressureStep)
    y = observed(step)
    texts = _findings(_noisy(step, np.interp(step.t / 2.0, step.t, y)), y)
    assert any("ΔP builds up 2" in t and "chain-formation" in t for t in texts), texts


def test_the_verdict_names_the_column_of_a_unit_slip(clean):
    design, cache, data = clean
    step = _of(data, CurrentStep)
    milli = _noisy(step, 1000 * observed(step))
    rec = run_reconcile(design, (milli,), reconcile_settings(design, candidates=["source_resistance"]), cache_dir=cache)
    assert "a unit slip is likely" in rec.verdict and "current column" in rec.verdict, rec.verdict
    assert rec.findings and rec.findings[0].unit_check


def test_a_sparse_record_of_crossing_points_is_diagnosed_without_warnings(clean):
    """The thesis' steps are a handful of crossing points: no empty tail, no numpy warning."""
    import warnings

    _, _, data = clean
    step = _of(data, CurrentStep)
    keep = np.r_[0, np.searchsorted(step.t, [0.01, 0.05, 0.1, 0.2]), len(step.t) - 1]
    sparse = replace(step, t=step.t[keep], current=observed(step)[keep], lines=step.lines[keep], noise=0.01)  # A
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _findings(sparse, 1.2 * observed(sparse))[0].startswith("step_coil.csv: the steady current is 16.7% low")
