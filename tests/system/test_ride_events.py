"""The quarter car's located events and its energy balance, against closed forms.

- yield onset: a locked strut rides rigid on the tyre; on a ramp road the force it must carry grows as the
  damped tyre oscillation's, and the strut breaks free when that force reaches the valves' holding force;
- lift-off: a strut stuck by its seal, on a road falling away as a ramp, leaves the road when the tyre's
  spring and damper force reaches zero;
- a drop onto a linear bump stop: contact speed, deepest deflection, contact time;
- the energy balance over a rough ride.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shipped
from ride_doubles import LinearStrut, _random, _Road
from scipy.optimize import brentq

from mrvalve.design.parser import load_design
from mrvalve.evaluation.spec import eval_spec
from mrvalve.system.quarter_car import STICK, quarter_car_for, ride, ride_figures
from mrvalve.system.settings import named_setting
from mrvalve.system.spec import GRAVITY, VehicleSpec, system_spec
from mrvalve.system.stops import Stops, StopSpec
from mrvalve.system.strut import Strut, strut_force_law, strut_valve_map
from mrvalve.tables.store import load_table

EVENT_TIME_TOL = 2e-5  # s, at tolerance 1e-7
DROP_RTOL = 2e-4  # the unsprung mass is 2·10⁴ times the sprung one: it moves a little


@pytest.fixture(scope="module")
def world():
    design = load_design(shipped.MR4S4)
    return design, load_table(shipped.WIDE_TABLE), system_spec(design)


def _law(world, name: str, friction: float):
    design, table, sys_ = world
    spec = dataclasses.replace(sys_.strut, friction=friction)
    setting = named_setting(design, spec, name)
    return strut_force_law(Strut(spec, strut_valve_map(design, table, spec, [setting], eval_spec(design)), setting))


def _ramp(speed: float, duration: float = 1.0) -> _Road:
    t = np.linspace(0.0, duration, int(duration * 1000) + 1)
    return _Road("ramp", t, speed * t)


def _rigid_tyre_force(car: VehicleSpec, speed: float):
    """Dynamic tyre force (N) of both masses riding rigid on the tyre, a road ramp of `speed` (m/s) from t = 0."""
    m = car.sprung_mass + car.unsprung_mass
    w0 = math.sqrt(car.tyre_stiffness / m)
    zeta = car.tyre_damping / (2 * math.sqrt(car.tyre_stiffness * m))
    wd = w0 * math.sqrt(1 - zeta**2)

    def force(t: float) -> float:  # u = road − body: u(0) = 0, u'(0) = speed, m·u'' = −k·u − c·u'
        e = math.exp(-zeta * w0 * t)
        u = speed / wd * e * math.sin(wd * t)
        du = speed * e * (math.cos(wd * t) - zeta * w0 / wd * math.sin(wd * t))
        return car.tyre_stiffness * u + car.tyre_damping * du

    return force


def test_a_locked_strut_breaks_free_when_its_load_reaches_the_valves_yield(world):
    car = world[2].vehicle
    law = _law(world, "lock", friction=0.0)
    held = law.hold(0.0, law.internal_start(), None).high
    static = law.static_force() + car.unsprung_mass * GRAVITY
    share = car.sprung_mass / (car.sprung_mass + car.unsprung_mass)
    tyre = _rigid_tyre_force(car, 0.5)
    expected = brentq(lambda t: share * (static + tyre(t)) - held, 0.0, 0.08)
    r = quarter_car_for(law, car, _ramp(0.5), tolerance=1e-7, duration=expected + 0.005)  # just past the onset
    onset = next(e.t for e in r.events if e.index == 0 and e.mode != STICK)
    assert onset == pytest.approx(expected, abs=EVENT_TIME_TOL)
    assert np.ptp(r.travel[r.t < expected - 1e-3]) < 1e-12  # rigid until then


def test_the_tyre_leaves_a_road_falling_away_when_its_force_reaches_zero(world):
    car = world[2].vehicle
    law = _law(world, "soft_0", friction=1e6)  # stuck: rigid
    static = law.static_force() + car.unsprung_mass * GRAVITY
    tyre = _rigid_tyre_force(car, -1.0)
    expected = brentq(lambda t: static + tyre(t), 1e-4, 0.08)
    r = quarter_car_for(law, car, _ramp(-1.0), tolerance=1e-7, duration=0.3)
    lift = next(e.t for e in r.events if e.index == 3)  # at rest, guard 3 is the tyre's force
    assert lift == pytest.approx(expected, abs=EVENT_TIME_TOL)
    assert ride_figures(r).lift_off_time > 0.0


def test_a_drop_onto_a_linear_bump_stop():
    """The sprung mass, carried by 800 N less than its weight, falls 20 mm onto a linear 50 kN/m stop."""
    car = VehicleSpec(sprung_mass=100.0, unsprung_mass=2e6, tyre_stiffness=1e12, tyre_damping=0.0)
    shortfall, free, k = 800.0, 0.02, 5e4
    weight = car.sprung_mass * GRAVITY
    law = LinearStrut(0.0, 0.0, weight - shortfall, Stops(bump=StopSpec(free, k)))
    flat = _Road("flat", np.linspace(0.0, 1.0, 1001), np.zeros(1001))
    r = ride(law, car, flat, static_load=weight, tolerance=1e-7, output_rate=20000.0)
    a = shortfall / car.sprung_mass
    touch = math.sqrt(2 * free / a)
    v = a * touch
    w = math.sqrt(k / car.sprung_mass)
    sag = shortfall / k
    deepest = sag + math.hypot(sag, v / w)
    contact = (math.pi + 2 * math.atan2(sag * w, v)) / w  # d(t) = sag·(1 − cos wt) + v/w·sin wt = 0 again
    figures = ride_figures(r)
    assert figures.stop_force_max == pytest.approx(k * deepest, rel=DROP_RTOL)
    assert r.travel.max() == pytest.approx(free + deepest, rel=DROP_RTOL)
    bump = [e.t for e in r.events if e.index == 2][:2]
    assert bump[0] == pytest.approx(touch, rel=DROP_RTOL)
    assert bump[1] - bump[0] == pytest.approx(contact, rel=DROP_RTOL)
    assert figures.stop_contacts >= 1


@pytest.mark.parametrize("name", ["soft_0", "hard_30"])
def test_the_road_work_balances_dissipation_and_stored_energy(world, name):
    """Road work = strut and tyre dissipation + Δ(kinetic + gravity + tyre + gas + stop energy)."""
    car = world[2].vehicle
    law = _law(world, name, friction=150.0)
    for tol, bound in ((1e-3, 2e-3), (1e-5, 5e-5)):
        r = quarter_car_for(law, car, _random(3.0), tolerance=tol)
        assert np.max(np.abs(r.energy_balance)) < bound * np.max(np.abs(r.road_work))
