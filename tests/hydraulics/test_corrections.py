"""Model corrections that reconciliation can switch on: closed-form checks and their config keys."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import shipped
import yaml

from mrvalve.base.errors import ConfigError
from mrvalve.design.parser import design_from_dict
from mrvalve.evaluation.evaluate import evaluate
from mrvalve.evaluation.spec import eval_spec
from mrvalve.hydraulics.annulus import Annulus, pressure_drop, viscous_drop, wall_shear_rate
from mrvalve.hydraulics.dynamics import first_order_lag, pressure_build_up
from mrvalve.hydraulics.rheology import Viscosity, YieldStress
from mrvalve.tables.store import load_table

ANNULUS = Annulus(gap=0.5e-3, mean_radius=27e-3, length=50e-3)
Z = np.linspace(0.0, 20e-3, 41)
H = np.full_like(Z, 150e3)
TAU = YieldStress(kind="carlson", phi=0.32)
Q = np.linspace(0.0, 0.5e-3, 11)


def test_thinning_viscosity_is_newtonian_far_below_onset_and_a_power_law_above():
    law = Viscosity.thinning(0.1, onset=1e3, k=0.4)
    assert law(0.0) == pytest.approx(0.1)
    assert law(1e7) == pytest.approx(0.1 * (1 + 1e4) ** -0.4, rel=1e-12)
    assert law.stress(2e3) == pytest.approx(0.1 * 3**-0.4 * 2e3, rel=1e-12)
    with pytest.raises(ValueError, match="k: must be in"):
        Viscosity.thinning(0.1, onset=1e3, k=1.0)


def test_thinning_bingham_viscous_part_in_closed_form():
    law = Viscosity.thinning(0.1, onset=2e4, k=0.3)
    drop = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, law)
    eta = 0.1 * (1 + wall_shear_rate(Q, ANNULUS) / 2e4) ** -0.3
    assert np.allclose(drop.viscous, 12 * eta * Q * ANNULUS.length / (ANNULUS.gap**3 * ANNULUS.width), rtol=1e-12)
    newtonian = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, 0.1)
    slow = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, Viscosity.thinning(0.1, onset=1e15, k=0.3))
    assert np.allclose(slow.total, newtonian.total, rtol=1e-9)
    for c in ("yang", "exact"):  # a thinner fluid leaves less of the yield term's flow dependence
        thin = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, law, c=c)
        assert np.all(thin.field[1:] <= pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, 0.1, c=c).field[1:])


def test_field_loss_halves_the_field_part_at_its_flow_and_offset_adds():
    base = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, 0.1)
    lossy = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, 0.1, field_loss_flow=Q[4], offset=2e5)
    assert lossy.field[4] == pytest.approx(0.5 * base.field[4], rel=1e-12)
    assert lossy.field[0] == pytest.approx(base.field[0], rel=1e-12)
    assert np.allclose(lossy.viscous, viscous_drop(Q, ANNULUS, 0.1), rtol=1e-12)
    assert np.allclose(lossy.total, lossy.viscous + lossy.field + 2e5, rtol=1e-12)


def test_first_order_lag_of_a_step_and_a_ramp():
    t = np.concatenate([[0.0], np.geomspace(1e-6, 0.1, 400)])
    tau = 5e-3
    step = first_order_lag(t, np.where(t > 0, 1.0, 0.0), tau)
    # the sample at 1 µs ramps 0 → 1 within the first interval: the lag of that ramp, then a free decay
    assert np.allclose(step[5:], 1 - np.exp(-(t[5:] - 0.5e-6) / tau), atol=2e-4)
    ramp = first_order_lag(t, t, tau)  # exact: y = t − τ(1 − e^(−t/τ))
    assert np.allclose(ramp, t - tau * (1 - np.exp(-t / tau)), rtol=1e-9, atol=1e-15)
    assert np.array_equal(first_order_lag(t, t, 0.0), t)


def test_compliance_lag_follows_the_valve_slope():
    t = np.linspace(0.0, 0.05, 2001)
    field = np.where(t > 0, 1e5, 0.0)
    c, slope = 2e-13, 2e10  # m³/Pa and Pa·s/m³ → τ = 4 ms
    built = pressure_build_up(t, field, slope, compliance=c)
    k = np.searchsorted(t, 4e-3)
    assert built[k] / 1e5 == pytest.approx(1 - np.exp(-(t[k] - t[1] / 2) / 4e-3), abs=2e-3)
    both = pressure_build_up(t, field, slope, chain_time=2e-3, compliance=c)
    assert np.all(both[1:] < built[1:])  # two lags in series are slower than one


RAW = yaml.safe_load(shipped.DUAL.read_text())


def _spec(**sections):
    raw = copy.deepcopy(RAW)
    for key, value in sections.items():
        raw.setdefault(key, {}).update(value)
    return design_from_dict(raw), raw


def test_config_keys_reach_the_evaluator():
    design, _ = _spec(
        fluid={"shear_thinning": {"onset_per_s": 3e4, "index": 0.25}, "chain_time_ms": 3},
        hydraulics={"field_loss_flow_lps": 0.4, "offset_bar": 0.5, "compliance_ml_per_bar": 0.05},
        response={"model": "transient", "steel_conductivity_MS_m": 2.0},
    )
    spec = eval_spec(design)
    assert spec.fluid.thinning == Viscosity.thinning(spec.fluid.viscosity, 3e4, 0.25)
    assert spec.fluid.chain_time == pytest.approx(3e-3)
    assert spec.hydraulics.field_loss_flow == pytest.approx(0.4e-3)
    assert spec.hydraulics.offset == pytest.approx(0.5e5)
    assert spec.hydraulics.compliance == pytest.approx(0.05e-6 / 1e5)
    assert spec.response.model == "transient"
    assert spec.response.steel_conductivity == pytest.approx(2e6)


@pytest.mark.slow
def test_evaluator_uses_the_corrections():
    table = load_table(str(shipped.RESULTS / "dual_coil_051"))
    base_design, _ = _spec()
    base = evaluate(base_design, table)
    design, _ = _spec(hydraulics={"offset_bar": 1.0}, fluid={"chain_time_ms": 5.0})
    corrected = evaluate(design, table)
    off_base, off = base.state("off"), corrected.state("off")
    assert np.allclose(off.dp.total, off_base.dp.total + 1e5, rtol=1e-12)
    step_base, step = base.step("small"), corrected.step("small")
    assert step.times["pressure"][0] > step_base.times["pressure"][0] + 2e-3
    assert step.times["current"] == step_base.times["current"]


@pytest.mark.parametrize("sections, key", [
    ({"fluid": {"shear_thinning": {"onset_per_s": 1e4, "index": 1.2}}}, "fluid.shear_thinning.index"),
    ({"fluid": {"shear_thinning": {"onset": 1e4, "index": 0.2}}}, "fluid.shear_thinning.onset"),
    ({"fluid": {"shear_thinning": {"onset_per_s": 1e4, "index": 0.2}}, "hydraulics": {"model": "grobler", "c": 2}},
     "fluid.shear_thinning"),
    ({"hydraulics": {"field_loss_flow_lps": -1}}, "hydraulics.field_loss_flow_lps"),
    ({"hydraulics": {"compliance_ml_per_bar": -1}}, "hydraulics.compliance_ml_per_bar"),
    ({"response": {"model": "eddy"}}, "response.model"),
    ({"response": {"steel_conductivity_MS_m": "high"}}, "response.steel_conductivity_MS_m"),
])
def test_bad_correction_keys_name_the_key(sections, key):
    design, _ = _spec(**sections)
    with pytest.raises(ConfigError) as err:
        eval_spec(design)
    assert key in str(err.value)
