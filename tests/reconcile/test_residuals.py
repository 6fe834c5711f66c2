"""Noise estimate, systematic regions and the forward model's agreement with the evaluator."""

from __future__ import annotations

import numpy as np
import pytest
import shipped

from mrvalve.evaluation.evaluate import evaluate
from mrvalve.io.config import load_design
from mrvalve.reconcile.forward import Forward
from mrvalve.reconcile.measured import CurrentStep, FlowCurve
from mrvalve.reconcile.residuals import measurement_noise, noise_level, runs_z, systematic_regions
from mrvalve.tables.store import load_table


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
