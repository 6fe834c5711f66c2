"""The strut's valve map: the evaluator's ΔP(q, I_damping, I_blocking) and its Bingham inverse."""

from __future__ import annotations

import numpy as np
import pytest
import shipped

from mrvalve.design.parser import load_design
from mrvalve.evaluation.evaluate import evaluate
from mrvalve.evaluation.gap import gap_annulus, pressure_drop_for
from mrvalve.evaluation.spec import eval_spec
from mrvalve.system.settings import operating_currents
from mrvalve.system.spec import system_spec
from mrvalve.system.valve_flow import valve_map
from mrvalve.tables.store import load_table

MR4S4 = shipped.MR4S4
INTERPOLATION_RTOL = 5e-3  # map vs the evaluator at off-grid currents and flows


@pytest.fixture(scope="module")
def setup():
    design = load_design(MR4S4)
    table = load_table(shipped.WIDE_TABLE)
    strut = system_spec(design).strut
    i_d, i_b = operating_currents(design, strut)
    vmap = valve_map(design, table, strut.damping_coil, strut.blocking_coil, [0.0, i_b], strut.max_flow,
                     spec=eval_spec(design))
    return design, table, strut, vmap, i_d, i_b


def test_the_shipped_config_reuses_the_committed_table(setup):
    design, table, *_ = setup
    assert table.meta["magnetics_hash"] == design.magnetics_hash


def test_the_map_is_the_evaluators_pressure_drop_at_off_grid_points(setup):
    design, table, strut, vmap, i_d, i_b = setup
    spec, annulus = eval_spec(design), gap_annulus(design)
    rng = np.random.default_rng(7)
    flows = np.geomspace(1e-7, strut.max_flow, 41) * 1.013  # between the map's flows
    for blocking in (0.0, i_b):
        for current in rng.uniform(0.0, i_d, 8):
            z, h = table.profile("gap", [current, blocking])
            direct = pressure_drop_for(spec, annulus, flows, z, h).total
            np.testing.assert_allclose(vmap.pressure(flows, current, blocking), direct, rtol=INTERPOLATION_RTOL)
            np.testing.assert_allclose(vmap.pressure(-flows, current, blocking), -direct, rtol=INTERPOLATION_RTOL)


def test_blocking_pressure_equals_the_evaluators(setup):
    design, table, _, vmap, i_d, i_b = setup
    ev = evaluate(design, table)
    q_b = eval_spec(design).hydraulics.blocking_flow
    for state, (current, blocking) in {"off": (0.0, 0.0), "small": (i_d, 0.0), "large": (0.0, i_b),
                                       "all": (i_d, i_b)}.items():
        expected = ev.state(state).blocking_dp
        assert vmap.pressure([q_b], current, blocking)[0] == pytest.approx(expected, rel=1e-3, abs=1.0)


@pytest.mark.parametrize("current_fraction", [0.0, 0.37, 1.0])
@pytest.mark.parametrize("blocked", [False, True])
def test_inverse_round_trip_zero_below_yield_and_odd(setup, current_fraction, blocked):
    *_, vmap, i_d, i_b = setup
    current, blocking = current_fraction * i_d, i_b if blocked else 0.0
    y = vmap.yield_pressure(current, vmap.level(blocking))
    dps = y + np.geomspace(1.0, 1e7, 30)  # Pa above the yield
    q = vmap.flow(dps, current, blocking)
    assert np.all(q > 0) and np.all(np.diff(q) > 0)  # monotone above the yield
    np.testing.assert_allclose(vmap.pressure(q, current, blocking), dps, rtol=1e-12)
    np.testing.assert_allclose(vmap.flow(-dps, current, blocking), -q, rtol=0, atol=0)
    below = np.linspace(-y, y, 11)
    assert np.all(vmap.flow(below, current, blocking) == 0.0)


def test_the_yield_pressure_inverts_in_damping_current(setup):
    *_, vmap, i_d, _ = setup
    for current in (0.05 * i_d, 0.5 * i_d, 0.93 * i_d):
        y = vmap.yield_pressure(current, 0)
        assert vmap.current_for_yield(y, 0) == pytest.approx(current, rel=1e-6)
    assert vmap.current_for_yield(0.0, 0) == 0.0
    assert vmap.current_for_yield(1e12, 0) == pytest.approx(i_d)


def test_the_dp_scale_scales_every_pressure(setup):
    design, table, strut, vmap, i_d, i_b = setup
    tenth = valve_map(design, table, strut.damping_coil, strut.blocking_coil, [0.0, i_b], strut.max_flow, scale=0.1,
                      spec=eval_spec(design))
    q = np.geomspace(1e-6, 1e-3, 5)
    np.testing.assert_allclose(tenth.pressure(q, 0.4 * i_d, i_b), 0.1 * vmap.pressure(q, 0.4 * i_d, i_b), rtol=1e-12)
