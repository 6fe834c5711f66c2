"""What reconciliation concludes when the data do not follow the library: negligible effects, effects that
leave a measurement unexplained, effects outside the library, non-white noise, a parameter on its bound, and
a search that runs out of time.

The data are synthetic rig tests (synthetic.campaign) with their values then
changed by something the library does not hold, or noise that is not white.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shipped

from mrvalve.reconcile.fit import reconcile_settings, run_reconcile
from mrvalve.reconcile.measured import CurrentStep, FlowCurve
from mrvalve.reconcile.synthetic import STATIC, campaign, case_design, synthesise

ORIGINAL = str(shipped.CONFIGS / "original_single_coil.yaml")
DUAL = str(shipped.CONFIGS / "dual_coil_051.yaml")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("verdict_tables")


def _with(m, values):
    return replace(m, **{m.values_field: values})


def _clean(design, kinds, cache, hidden=None, **options):
    """Noise-free campaign data (tiny noise keeps σ finite)."""
    rng = np.random.default_rng(0)
    return synthesise(design, campaign(design, kinds, **options), hidden or {}, 0.0, rng, cache)


def _range(m) -> float:
    return float(np.ptp(m.values))


@pytest.mark.slow
def test_a_parameter_whose_scan_starts_on_its_zero_bound_still_moves(cache):
    """Coil heating of 4 K is far below the coarse scan's first step (33 K): the fit starts at dT = 0 and must
    still find it (a relative finite-difference step at 0 gave a zero Jacobian)."""
    design = case_design(DUAL)
    rng = np.random.default_rng(1)
    data = synthesise(design, campaign(design, ("current_step",)), {"coil_heating": {"dT_K": 4.0}}, 0.002, rng,
                      cache)
    rec = run_reconcile(design, data, reconcile_settings(design, candidates=["coil_heating", "source_resistance"]),
                    cache_dir=cache)
    assert rec.final.effects == ("coil_heating",), rec.verdict
    assert rec.final.values["coil_heating.dT_K"] == pytest.approx(4.0, rel=0.1)


def test_a_tiny_sensor_zero_error_is_not_named_but_reported(cache):
    """A zero error of 0.2 % of the range on a long record is 'significant' by ΔBIC but changes nothing that
    matters: no effect is named, and the report lists it as negligible."""
    design = case_design(ORIGINAL)
    (flow,) = _clean(design, STATIC, cache, flows=80)
    rng = np.random.default_rng(4)
    sigma = 0.004 * _range(flow)
    data = (_with(flow, flow.values + 0.002 * _range(flow) + rng.normal(0, sigma, len(flow.values))),)
    rec = run_reconcile(design, data, reconcile_settings(design, candidates=["friction_offset", "minor_losses"]),
                    cache_dir=cache)
    assert not rec.final.effects, rec.verdict
    assert rec.outcome == "agrees", rec.verdict
    offsets = [c for r in rec.rounds for c in r.candidates if c.id == "friction_offset"]
    assert offsets and offsets[0].size.sigmas < 1.0


def test_a_fluid_effect_cannot_explain_a_coil_current_that_stays_off(cache):
    """Minor losses hidden in the ΔP–flow data, and the coil current of the step 40 % slower than any circuit
    the library holds: the fluid effect is named, and the verdict says it leaves the current unexplained."""
    design = case_design(ORIGINAL)
    data = _clean(design, ("dp_flow", "current_step"), cache, hidden={"minor_losses": {"K": 5.0}})
    rng = np.random.default_rng(5)
    out = []
    for m in data:
        y = m.values
        if isinstance(m, CurrentStep):
            y = np.interp(m.t / 1.4, m.t, y)  # out of the library: a slower rise with the same end
        out.append(_with(m, y + rng.normal(0, 0.004 * _range(m), len(y))))
    rec = run_reconcile(design, tuple(out), reconcile_settings(design, candidates=["minor_losses", "friction_offset",
                                                                               "yield_stress_scale"]),
                    cache_dir=cache)
    assert "minor_losses" in rec.final.effects, rec.verdict
    assert rec.outcome == "partly explained", rec.verdict
    assert any("cannot change step_coil.csv" in n for n in rec.notes), rec.notes


@pytest.mark.slow  # 5-25 s: in the slow tier, so the edit loop stays short
def test_a_quadratic_sensor_nonlinearity_is_never_confidently_named(cache):
    """Out of the library: the pressure sensor reads y + 0.15·y²/range. The verdict must be 'unexplained' or
    'partly explained', or name only the sensors' calibration: a pressure-sensor gain and zero (the
    nonlinearity's affine part), with at most a flow-meter gain for its curvature (since the pair pre-screen
    of issue 24, these three are fitted together at 1.50 σ); never a valve effect as 'explained'."""
    design = case_design(ORIGINAL)
    (flow,) = _clean(design, STATIC, cache)
    rng = np.random.default_rng(6)
    y, span = flow.values, _range(flow)
    data = (_with(flow, y + 0.15 * y**2 / span + rng.normal(0, 0.005 * span, len(y))),)
    rec = run_reconcile(design, data, reconcile_settings(design), cache_dir=cache)
    calibration = {"pressure_sensor_gain", "friction_offset", "flow_meter_gain"}  # friction_offset: the zero
    fair = "pressure_sensor_gain" in rec.final.effects and set(rec.final.effects) <= calibration
    assert rec.outcome in ("unexplained", "partly explained") or fair, rec.verdict


@pytest.mark.slow
@pytest.mark.parametrize("noise", ["ar1", "student_t"])
def test_noise_that_is_not_white_raises_no_false_alarm(noise, cache):
    """Noise-only controls: AR(1) drift with ρ = 0.5 and Student-t (ν = 3) noise on the current step and the
    flow sweep: nothing named, the verdict says the model agrees within the noise."""
    design = case_design(ORIGINAL)
    data = _clean(design, ("dp_flow", "current_step"), cache)
    rng = np.random.default_rng(8)
    out = []
    for m in data:
        n, sigma = len(m.values), 0.005 * _range(m)
        if noise == "ar1":
            e = np.empty(n)
            e[0] = rng.normal(0, sigma)
            for i in range(1, n):
                e[i] = 0.5 * e[i - 1] + rng.normal(0, sigma * np.sqrt(1 - 0.25))
        else:
            e = sigma * rng.standard_t(3, n)
        out.append(_with(m, m.values + e))
    rec = run_reconcile(design, tuple(out), reconcile_settings(design), cache_dir=cache)
    assert not rec.final.effects, rec.verdict
    assert rec.outcome == "agrees", rec.verdict


def test_a_time_budget_stops_the_search_with_the_best_verdict_so_far(cache):
    design = case_design(ORIGINAL)
    data = _clean(design, STATIC, cache, hidden={"minor_losses": {"K": 5.0}})
    rng = np.random.default_rng(9)
    data = tuple(_with(m, m.values + rng.normal(0, 0.005 * _range(m), len(m.values))) for m in data)
    rec = run_reconcile(design, data, reconcile_settings(design, time_budget=1e-3), cache_dir=cache)
    assert rec.stopped.startswith("stopped at the time budget")
    assert rec.verdict.startswith("stopped at the time budget")


def test_a_flow_file_logging_the_measured_current_per_row_groups_by_nominal_current(cache):
    """Each row carries its own measured current (±0.5 % ripple): the series are the nominal settings, so σ and
    the gap stay those of the same data at exact currents."""
    design = case_design(ORIGINAL)
    (flow,) = _clean(design, STATIC, cache)
    rng = np.random.default_rng(10)
    y = flow.values + rng.normal(0, 0.005 * _range(flow), len(flow.values))
    exact = _with(flow, y)
    ripple = replace(exact, currents=flow.currents * (1 + rng.uniform(-0.005, 0.005, flow.currents.shape)))
    assert isinstance(ripple, FlowCurve)
    settings = reconcile_settings(design, candidates=["friction_offset"])
    a = run_reconcile(design, (exact,), settings, cache_dir=cache)
    b = run_reconcile(design, (ripple,), settings, cache_dir=cache)
    assert b.noise[0] == pytest.approx(a.noise[0], rel=0.1)
    assert b.baseline.gap < 3.0 and not b.baseline.regions, b.verdict


@pytest.mark.slow
def test_coil_self_heating_over_a_long_step_is_named_with_its_time_constant(cache):
    """30 s supply steps of both coils while the windings warm by 40 K with τ = 10 s: the current sags after
    its rise. The heating family's thermal-lag form is named, with ΔT and τ recovered."""
    design = case_design(DUAL)
    rng = np.random.default_rng(12)
    hidden = {"coil_heating_transient": {"rise_K": 40.0, "tau_s": 10.0}}
    data = synthesise(design, campaign(design, ("current_step",), duration=30.0), hidden, 0.005, rng, cache)
    rec = run_reconcile(design, data, reconcile_settings(design, candidates=["coil_heating", "source_resistance"]),
                    cache_dir=cache)
    assert rec.final.effects == ("coil_heating_transient",), rec.verdict
    assert rec.outcome == "explained", rec.verdict
    assert rec.final.values["coil_heating_transient.rise_K"] == pytest.approx(40.0, rel=0.1)
    assert rec.final.values["coil_heating_transient.tau_s"] == pytest.approx(10.0, rel=0.2)


@pytest.mark.slow
@pytest.mark.parametrize("effect_id, values", [("current_sensor_dead_time", {"delay_ms": 6.0}),
                                               ("pressure_sensor_lag", {"tau_ms": 3.0})])
def test_a_sensor_dead_time_or_lag_is_named_on_its_own_channel(effect_id, values, cache):
    """A first-order lag of the pressure reading is the chain-formation lag of the field part at constant flow:
    the report must say they are indistinguishable when it names the other one."""
    design = case_design(ORIGINAL)
    rng = np.random.default_rng(13)
    data = synthesise(design, campaign(design, ("current_step", "dp_step")), {effect_id: values}, 0.005, rng, cache)
    candidates = ["current_sensor", "pressure_sensor", "chain_formation", "source_resistance"]
    rec = run_reconcile(design, data, reconcile_settings(design, candidates=candidates), cache_dir=cache)
    assert len(rec.final.effects) == 1 and rec.outcome == "explained", rec.verdict
    if rec.final.effects != (effect_id,):
        assert effect_id == "pressure_sensor_lag" and rec.final.effects == ("chain_formation",), rec.verdict
        assert "pressure_sensor" in rec.rounds[0].alternatives, rec.verdict
        return
    (name, true), = values.items()
    assert rec.final.values[f"{effect_id}.{name}"] == pytest.approx(true, rel=0.05)
