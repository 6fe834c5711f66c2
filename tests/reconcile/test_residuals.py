"""Noise estimate, systematic regions and the forward model's agreement with the evaluator."""

from __future__ import annotations

import numpy as np
import pytest
import shipped

from mrvalve.design.parser import load_design
from mrvalve.evaluation.evaluate import evaluate
from mrvalve.reconcile.forward import Forward
from mrvalve.reconcile.measured import CurrentStep, FlowCurve
from mrvalve.reconcile.noise import (
    HUBER,
    Noise,
    measurement_noise,
    noise_level,
    noise_model,
    nominal_settings,
    series_groups,
)
from mrvalve.reconcile.residuals import gap, robust_residuals, runs_z, systematic_regions
from mrvalve.tables.store import load_table

T3_CORE = 1.3654  # Gaussian-core scale (Huber M-scale, c = 2.5) of a unit Student-t(3): see residuals.py


def test_noise_level_of_a_smooth_signal_with_white_noise():
    rng = np.random.default_rng(0)
    x = np.sort(rng.uniform(0, 1, 400))
    for sigma in (1e-3, 1e-2):
        y = np.sin(3 * x) + 0.3 * x**2 + rng.normal(0, sigma, len(x))
        assert noise_level(x, y) == pytest.approx(sigma, rel=0.15)


def test_runs_test_separates_noise_from_a_trend():
    rng = np.random.default_rng(1)
    assert abs(runs_z(rng.normal(size=500))) < 3
    assert runs_z(np.sin(np.linspace(0, 6, 500)) + 0.01 * rng.normal(size=500)) < -10


def _curve(dp, flow, currents=None):
    n = len(flow)
    return FlowCurve("rig.csv", flow, dp, np.zeros((n, 1)) if currents is None else currents, np.arange(2, n + 2))


def test_systematic_regions_flag_a_biased_stretch_and_not_noise():
    rng = np.random.default_rng(2)
    flow = np.linspace(0.02e-3, 0.5e-3, 30)
    truth = 1e5 * flow / 0.5e-3 * 5
    data = truth + rng.normal(0, 2e3, len(flow))
    clean = systematic_regions(_curve(data, flow), truth, 2e3, ("coil",))
    assert clean == []
    model = truth * np.where(np.arange(len(flow)) >= 20, 0.8, 1.0)  # the top third of the flows 20 % low
    regions = systematic_regions(_curve(data, flow), model, 2e3, ("coil",))
    assert len(regions) == 1
    r = regions[0]
    assert r.lo == flow[20] and r.hi == flow[-1] and r.n == 10
    assert r.relative == pytest.approx(-0.2, abs=0.01) and r.z < -4
    assert r.describe().startswith("rig.csv: off state, flow 0.351–0.5 L/s: model 20")


def test_known_noise_overrides_the_estimate():
    t = np.linspace(0, 0.1, 50)
    step = CurrentStep("s.csv", t, 1 - np.exp(-t / 0.02), "coil", {"coil": 12.0}, np.arange(50), noise=0.05)
    assert measurement_noise(step) == 0.05


def test_forward_matches_the_evaluator_on_the_shipped_valve(tmp_path):
    design = load_design(str(shipped.CONFIGS / "original_single_coil.yaml"))
    table = load_table(str(shipped.RESULTS / "original_single_coil"))
    ev = evaluate(design, table)
    on = ev.state("coil")
    flows = on.flows[1:]
    currents = np.full((len(flows), 1), on.state.currents[0])
    resp = ev.step("coil").response
    t = np.linspace(0, resp.t[-1], 60)
    measurements = [_curve(np.zeros(len(flows)), flows, currents),
                    CurrentStep("s.csv", t, np.zeros(60), "coil", {"coil": 13.94}, np.arange(60))]
    forward = Forward(design, measurements, tmp_path)
    predicted = forward.predict(design.raw)
    assert np.allclose(predicted[0], on.dp.total[1:], rtol=2e-3)  # its own, finer table against the committed one
    # 13 nodes to 2.86 A against the committed 11 to 2.2 A: within 0.25 % of the steady current
    assert np.allclose(predicted[1], np.interp(t, resp.t, resp.currents[:, 0]), rtol=0, atol=5.5e-3)


# -- the noise model ---------------------------------------------------------------------------------
_Q = np.linspace(0.02, 0.5, 12) * 1e-3  # m³/s, a 12-point sweep
_I = (0.0, 0.2, 0.4, 0.6, 0.8)  # A


def _sweeps(rng, noise=0.005, ripple=False):
    """Five 12-point ΔP–flow sweeps: a Bingham-like yield part with a low-flow bend, viscous and quadratic
    minor-loss terms; Gaussian noise of `noise` × the range; σ (Pa)."""
    dp = np.concatenate([20e5 * (i / 0.8) ** 0.8 * (1.2 + 0.3 * np.exp(-_Q / 0.05e-3)) + 30e5 * _Q / 0.5e-3
                         + 40e5 * (_Q / 0.5e-3) ** 2 for i in _I])
    sigma = noise * np.ptp(dp)
    data = dp + rng.normal(0, sigma, len(dp))
    currents = np.repeat(_I, len(_Q))
    if ripple:  # the logged coil current: ±0.5 % ripple, ±1 mA sensor noise in the off state
        currents = currents * (1 + rng.uniform(-0.005, 0.005, len(dp))) + rng.uniform(-1e-3, 1e-3, len(dp))
    return _curve(data, np.tile(_Q, len(_I)), currents[:, None]), sigma


def test_sigma_of_curved_12_point_sweeps_is_unbiased():
    """The old chord estimate read 1.29 σ (median) at 0.5 % noise: the curvature leaked in."""
    rng = np.random.default_rng(3)
    ratios = np.array([measurement_noise(m) / s for m, s in (_sweeps(rng) for _ in range(40))])
    assert np.median(ratios) == pytest.approx(1.0, abs=0.08)
    assert np.mean(np.abs(ratios - 1) < 0.25) >= 0.7  # 40 differences, correlated: ±18 % (1 sd) is intrinsic
    m, s = _sweeps(np.random.default_rng(4))
    assert noise_model(m).rho == 0.0 and not noise_model(m).given


_T = np.unique(np.concatenate([np.geomspace(2e-4, 0.5, 120), np.linspace(0, 0.5, 120)]))  # 240 samples, s


def _signal(t):
    return 1.0 * (1 - np.exp(-t / 0.02)) + 0.1 * (1 - np.exp(-t / 0.002))  # A


def _ar1(rng, n, rho):
    e = rng.normal(size=n) * np.sqrt(1 - rho**2)
    e[0] /= np.sqrt(1 - rho**2)  # stationary from the start
    for k in range(1, n):
        e[k] += rho * e[k - 1]
    return e


def _step(y):
    return CurrentStep("s.csv", _T, y, "coil", {"coil": 12.0}, np.arange(len(_T)))


@pytest.mark.parametrize(("kind", "rho", "tolerance"), [("white", 0.0, 0.05), ("ar1", 0.5, 0.1), ("t3", 0.0, 0.15)])
def test_sigma_and_rho_of_step_noise(kind, rho, tolerance):
    """240-sample steps: σ median within 5 % (white), 10 % (AR(1) ρ = 0.5; the old estimate read 0.66 σ) and
    15 % of the Gaussian-core scale (Student-t(3)); ρ median within 0.1, and at most 0.1 for white noise."""
    rng = np.random.default_rng(5)
    scale = 0.005
    sigmas, rhos = [], []
    for _ in range(30):
        noise = {"white": lambda: rng.normal(size=len(_T)), "ar1": lambda: _ar1(rng, len(_T), 0.5),
                 "t3": lambda: rng.standard_t(3, len(_T)) / T3_CORE}[kind]()
        n = noise_model(_step(_signal(_T) + scale * noise))
        sigmas.append(n.sigma / scale)
        rhos.append(n.rho)
        assert n.inflation == pytest.approx((1 + n.rho) / (1 - n.rho))
    assert np.median(sigmas) == pytest.approx(1.0, abs=tolerance)
    assert np.median(rhos) == pytest.approx(rho, abs=0.1 if rho else 0.05)
    if rho:
        assert np.mean(np.abs(np.array(rhos) - rho) < 0.1) >= 0.6
        assert "AR(1)" in n.assumed


def test_heavy_tails_keep_the_gap_at_the_noise():
    """Student-t(3) at the estimated σ: plain RMS/σ reads ≈ 1.3–1.5 (the old verdict "not explained"), the
    Huber figure ≈ 1.13."""
    rng = np.random.default_rng(6)
    figures = []
    for _ in range(20):
        y = _signal(_T) + 0.005 * rng.standard_t(3, len(_T))
        g = gap(_signal(_T) - y, noise_model(_step(y)))
        figures.append(g.normalised)
        assert g.rms / g.noise > g.normalised
    assert np.median(figures) < 1.2 and np.mean(np.array(figures) < 1.3) >= 0.9  # one extreme draw may add 0.2
    white = rng.normal(0, 0.01, 5000)
    assert gap(white, 0.01).normalised == pytest.approx(1.0, abs=0.03)


def test_robust_residuals_are_the_huber_loss():
    r = np.linspace(-10, 10, 2001)
    loss = np.where(np.abs(r) <= HUBER, 0.5 * r**2, HUBER * np.abs(r) - 0.5 * HUBER**2)
    assert np.allclose(robust_residuals(r) ** 2, 2 * loss)
    assert np.all(np.sign(robust_residuals(r)) == np.sign(r))
    inside = np.abs(r) <= HUBER
    assert np.array_equal(robust_residuals(r)[inside], r[inside])


def test_ripple_on_the_logged_current_does_not_split_series():
    """The old grouping made every row its own series: σ fell to the floor (1e-7 of the truth)."""
    exact, sigma = _sweeps(np.random.default_rng(7))
    rippled, _ = _sweeps(np.random.default_rng(7), ripple=True)
    assert len(series_groups(rippled)) == len(series_groups(exact)) == 5
    assert measurement_noise(rippled) == pytest.approx(measurement_noise(exact), rel=0.05)
    settings, index = nominal_settings(rippled)
    assert settings.shape == (5, 1) and index.shape == (60,)
    assert np.allclose(settings[:, 0], _I, atol=2e-3) and settings[0, 0] == 0.0
    assert np.array_equal(index, np.repeat(np.arange(5), 12))
    model = rippled.dp * np.where(np.arange(60) // 12 == 2, 0.8, 1.0)  # the 0.4 A series 20 % low
    regions = systematic_regions(rippled, model, noise_model(rippled), ("coil",))
    assert {r.setting for r in regions} == {"I_coil = 0.4 A"}


def test_an_outlier_is_not_a_region_but_an_offset_is():
    rng = np.random.default_rng(8)
    flow = np.linspace(0.02e-3, 0.5e-3, 30)
    truth = 1e5 * flow / 0.5e-3 * 5
    data = truth + rng.normal(0, 2e3, len(flow))
    data[5] += 30 * 2e3  # one 30σ spike: z = 9.5 for a plain mean of its 10-point bin
    assert systematic_regions(_curve(data, flow), truth, Noise(2e3), ("coil",)) == []
    offset = truth + np.where(np.arange(30) >= 27, 10 * 2e3, 0.0)  # 10σ on the last 3 points
    short = _curve(data[-12:], flow[-12:])
    regions = systematic_regions(short, offset[-12:], Noise(2e3), ("coil",))
    assert len(regions) == 1 and regions[0].z > 4 and regions[0].n == 4


def test_correlated_noise_widens_the_region_test():
    rng = np.random.default_rng(9)
    flow = np.linspace(0.02e-3, 0.5e-3, 90)
    truth = 1e5 * flow / 0.5e-3 * 5
    data = truth + 2e3 * _ar1(rng, 90, 0.9)
    white = systematic_regions(_curve(data, flow), truth, 2e3, ("coil",))
    correlated = systematic_regions(_curve(data, flow), truth, Noise(2e3, 0.9, 19.0), ("coil",))
    assert white and not correlated


@pytest.mark.slow  # 1-7 s: in the slow tier, so the edit loop stays under 2.5 min
def test_no_false_alarm_on_correlated_or_heavy_tailed_noise():
    """200 records of AR(1) ρ = 0.5 and 200 of Student-t(3) noise on a smooth step: a systematic region in < 2 %."""
    rng = np.random.default_rng(10)
    truth = _signal(_T)
    alarms = {"ar1": 0, "t3": 0}
    for kind in alarms:
        for _ in range(200):
            noise = _ar1(rng, len(_T), 0.5) if kind == "ar1" else rng.standard_t(3, len(_T))
            m = _step(truth + 0.005 * noise)
            alarms[kind] += bool(systematic_regions(m, truth, noise_model(m), ("coil",)))
    assert alarms["ar1"] < 4 and alarms["t3"] < 4, alarms
