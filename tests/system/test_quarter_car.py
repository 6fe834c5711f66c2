"""The quarter car on the strut's force law: closed forms, convergence, and the thesis' ride orderings (§7.2–7.3)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shipped
from ride_doubles import LinearStrut, _random, _Road, _sine

from mrvalve.design.parser import load_design
from mrvalve.evaluation.spec import eval_spec
from mrvalve.system.control import Skyhook, lag_factor, skyhook_force, valve_lag
from mrvalve.system.quarter_car import DEFAULT_TOLERANCE, ride
from mrvalve.system.quarter_car import quarter_car_for as run
from mrvalve.system.settings import SETTING_NAMES, named_setting, operating_currents
from mrvalve.system.spec import GRAVITY, VehicleSpec, system_spec
from mrvalve.system.strut import Strut, strut_force_law, strut_valve_map
from mrvalve.tables.store import load_table

MR4S4 = shipped.MR4S4
LOCKED_FREQUENCY_RTOL = 5e-3
TRANSMISSIBILITY_RTOL = 1e-2  # linear strut, 3 s of settled sine (the road is sampled at 4 kHz)


def _closed_form(f: float, car: VehicleSpec, k: float, c: float) -> float:
    s = 2j * np.pi * f
    ks, kt = c * s + k, car.tyre_damping * s + car.tyre_stiffness
    m = np.array([[car.sprung_mass * s**2 + ks, -ks], [-ks, car.unsprung_mass * s**2 + ks + kt]])
    return float(abs(np.linalg.solve(m, np.array([0.0, kt]))[0]))


def _amplitude(t, y, f):
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t), np.ones_like(t)])
    coef = np.linalg.lstsq(basis, y, rcond=None)[0]
    return math.hypot(coef[0], coef[1])


@pytest.fixture(scope="module")
def world():
    design = load_design(MR4S4)
    table = load_table(shipped.WIDE_TABLE)
    sys_ = system_spec(design)
    return design, table, sys_


def _strut(world, name, scale=1.0, friction=0.0):
    design, table, sys_ = world
    spec = dataclasses.replace(sys_.strut, valve_dp_scale=scale, friction=friction)
    settings = [named_setting(design, spec, n) for n in SETTING_NAMES]
    vmap = strut_valve_map(design, table, spec, settings, eval_spec(design))
    return Strut(spec, vmap, named_setting(design, spec, name))


def _wb(r):
    from mrvalve.system.comfort import weighted_rms

    return weighted_rms(r.acc_s, r.rate, "Wb")


# -- closed forms ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name, friction", [("lock", 0.0), ("soft_0", 1e5)])
def test_a_locked_strut_is_rigid_and_bounces_on_the_tyre_at_3_hz(world, name, friction):
    """Locked by its valves, or stuck by a seal friction far above the forces: rigid, exactly."""
    _, _, sys_ = world
    strut = _strut(world, name, friction=friction)
    t = np.linspace(0.0, 4.0, 4001)
    road = _Road("step", t, np.where(t > 0.05, 0.002, 0.0))  # 2 mm: the dynamic ΔP stays below the yield
    r = run(strut_force_law(strut), sys_.vehicle, road)
    assert np.ptp(r.travel) < 1e-12  # rigid: no flow through either valve
    assert np.all(r.p_acc == strut.spec.static_pressure)
    y = r.z_s[r.t > 0.2] - 0.002
    tt = r.t[r.t > 0.2]
    up = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    crossings = tt[up] - y[up] * (tt[up + 1] - tt[up]) / (y[up + 1] - y[up])
    f = (len(crossings) - 1) / (crossings[-1] - crossings[0])
    assert f == pytest.approx(sys_.vehicle.locked_frequency, rel=LOCKED_FREQUENCY_RTOL)
    assert sys_.vehicle.locked_frequency == pytest.approx(3.0, abs=0.02)  # thesis §7.2.1


@pytest.mark.parametrize("f", [0.7, 1.5, 3.0, 8.0, 12.0])
def test_a_linear_strut_matches_the_closed_form_transmissibility(world, f):
    car = world[2].vehicle
    k, c = 20e3, 1500.0
    law = LinearStrut(k, c, car.sprung_mass * GRAVITY)
    r = ride(law, car, _sine(f, 0.005, 8.0), car.sprung_mass * GRAVITY, tolerance=1e-6)
    late = r.t > 5.0
    gain = _amplitude(r.t[late], r.z_s[late], f) / 0.005
    assert gain == pytest.approx(_closed_form(f, car, k, c), rel=TRANSMISSIBILITY_RTOL)


def test_tolerance_convergence(world):
    """Wb converges as the tolerance falls; the default is within 1 % of a run at a tenth of it."""
    car = world[2].vehicle
    road = _random(4.0)
    for name in ("soft_0", "hard_30"):
        law = strut_force_law(_strut(world, name))
        wb = [_wb(run(law, car, road, tolerance=DEFAULT_TOLERANCE * f)) for f in (10.0, 1.0, 0.1, 0.01)]
        assert abs(wb[1] - wb[2]) < 1e-2 * wb[2]
        assert abs(wb[2] - wb[3]) < abs(wb[0] - wb[3])  # closer as the tolerance falls


def test_coulomb_friction_sticks_and_slips(world):
    car = world[2].vehicle
    road = _random(3.0)
    free = run(strut_force_law(_strut(world, "soft_0")), car, road)
    rubbing = run(strut_force_law(_strut(world, "soft_0", friction=300.0)), car, road)
    stuck = np.abs(np.diff(rubbing.travel)) < 1e-12
    assert 0.0 < stuck.mean() < 1.0  # it sticks at times and slips at others
    assert np.ptp(rubbing.travel) < np.ptp(free.travel)


# -- control ----------------------------------------------------------------------------------------------------
def test_skyhook_law_and_lags():
    assert skyhook_force(1000.0, 0.2, 0.1) == pytest.approx(200.0)
    assert skyhook_force(1000.0, 0.2, 0.3) == 0.0  # ż_s·(ż_s − ż_us) < 0: minimum
    assert skyhook_force(1000.0, -0.2, -0.1) == pytest.approx(-200.0)
    assert lag_factor(1e-3, 0.0) == 1.0
    assert lag_factor(1e-3, 1e-2) == pytest.approx(1 - math.exp(-0.1))


def test_the_valve_lag_is_the_evaluators(world):
    from mrvalve.evaluation.evaluate import evaluate

    design, table, _ = world
    expected = evaluate(design, table).step("small").times["pressure"][0]
    assert valve_lag(design, table, "small", eval_spec(design)) == pytest.approx(expected)


@pytest.mark.slow  # the eddy-current evaluation of every step: about 20 s
def test_the_transient_valve_lag_is_the_eddy_current_evaluators(world):
    """With response.model: transient the lag is evaluate's field-ΔP t63 from the eddy-current solver."""
    from mrvalve.design.parser import design_from_dict
    from mrvalve.evaluation.evaluate import evaluate

    design, table, _ = world
    raw = {**design.raw, "response": {"model": "transient"}}
    transient = design_from_dict(raw, source=design.source)
    expected = evaluate(transient, table).step("small").times["pressure"][0]
    lag = valve_lag(transient, table, "small", eval_spec(transient))
    assert lag == pytest.approx(expected, rel=1e-9)
    assert lag > valve_lag(design, table, "small", eval_spec(design))  # the eddy currents slow the field


def test_skyhook_currents_stay_within_the_supply(world):
    design, table, sys_ = world
    strut = _strut(world, "soft_0")
    i_d, _ = operating_currents(design, strut.spec)
    control = Skyhook(1e6, strut.setting, delay=0.0, lag=2e-3, max_current=i_d)
    r = run(strut_force_law(strut), sys_.vehicle, _random(1.0), control)
    assert r.currents.min() >= 0.0 and r.currents.max() <= i_d * (1 + 1e-12)
    assert r.currents.max() == pytest.approx(i_d)  # a huge gain saturates the coil
    idle = run(strut_force_law(strut), sys_.vehicle, _random(1.0), Skyhook(0.0, strut.setting))
    passive = run(strut_force_law(strut), sys_.vehicle, _random(1.0))
    np.testing.assert_allclose(idle.acc_s, passive.acc_s, rtol=0, atol=1e-12)


def test_the_ride_api_and_its_errors(world):
    from mrvalve.base.errors import ConfigError
    from mrvalve.system.quarter_car import ride_figures, ride_for

    design, table, sys_ = world
    specs = (sys_, eval_spec(design))
    road = _random(2.0)
    passive = ride_figures(ride_for(design, table, *specs, road, "medium_30"))
    sky = ride_figures(ride_for(design, table, *specs, road, "soft_0", skyhook=3000.0, delay=0.01))
    for figures in (passive, sky):
        assert figures.wb_rms > 0 and 0 < figures.travel_rms < figures.travel_max and figures.tyre_load_rms > 0
    with pytest.raises(ConfigError, match="--setting.*soft_0"):
        ride_for(design, table, *specs, road, "comfy")
    with pytest.raises(ConfigError, match="--skyhook"):
        ride_for(design, table, *specs, road, skyhook=-1.0)


# -- the thesis' orderings (§7.2.2, §7.3) -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rough():
    return _random(10.0)


@pytest.mark.slow  # 1-7 s: in the slow tier, so the edit loop stays under 2.5 min
def test_soft_rides_best_on_a_rough_road(world, rough):
    car = world[2].vehicle
    wb = {n: _wb(run(strut_force_law(_strut(world, n)), car, rough)) for n in ("soft_0", "medium_0", "hard_0", "lock")}
    assert wb["soft_0"] < min(wb["medium_0"], wb["hard_0"], wb["lock"])


@pytest.mark.slow  # 5-25 s: in the slow tier, so the edit loop stays short
def test_skyhook_worsens_the_thesis_valve_and_delays_change_little(world, rough):
    """The thesis' §7.3.4–7.3.5 on the valve as designed; the 10 % valve's orderings are in the ride study."""
    design, table, sys_ = world
    strut = _strut(world, "soft_0")
    i_d, _ = operating_currents(design, strut.spec)
    lag = valve_lag(design, table, strut.spec.damping_coil, eval_spec(design))
    passive = _wb(run(strut_force_law(strut), sys_.vehicle, rough))
    sky = [_wb(run(strut_force_law(strut), sys_.vehicle, rough, Skyhook(5000.0, strut.setting, d, lag, i_d)))
           for d in (0.0, 0.01, 0.02)]
    assert sky[0] > passive
    assert max(abs(s / sky[0] - 1) for s in sky[1:]) < 0.1  # a control delay under 30 ms changes little
