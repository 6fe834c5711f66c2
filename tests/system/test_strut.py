"""The MR4S4 strut: eqs. 17–18 with Bingham valves, against closed forms (gas laws, the leak onset)."""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
import shipped

from mrvalve.base.errors import ConfigError
from mrvalve.design.parser import design_from_dict
from mrvalve.evaluation.spec import eval_spec
from mrvalve.system.settings import SETTING_NAMES, TABLE_6_1, explicit_setting, named_setting, operating_currents
from mrvalve.system.spec import GRAVITY, system_spec
from mrvalve.system.strut import Strut, characterise, force_velocity, gas_force, run_triangle, strut_valve_map

MR4S4 = shipped.MR4S4
GAS_RTOL = 2e-4  # open valves (ΔP × 1e-3): force vs the ideal-gas curve of the combined volume


def _strut(design, table, name, **changes):
    spec = dataclasses.replace(system_spec(design).strut, **changes)
    setting = named_setting(design, spec, name)
    return Strut(spec, strut_valve_map(design, table, spec, [setting], eval_spec(design)), setting)


def _with_index(strut, n):
    spec = strut.spec
    paths = {p.name: dataclasses.replace(p, polytropic_index=n) for p in spec.paths}
    return dataclasses.replace(spec, **paths)


# -- spec and settings --------------------------------------------------------------------------------------
def test_defaults_and_statics(design):
    sys_ = system_spec(design)
    strut, car = sys_.strut, sys_.vehicle
    assert strut.static_load == pytest.approx(497 * GRAVITY)
    assert strut.static_pressure * strut.piston_area == pytest.approx(car.sprung_mass * GRAVITY)
    large, small = strut.static_volumes()
    assert large * strut.static_pressure == pytest.approx(strut.large.gas_volume * strut.large.precharge)
    assert (large, small) == pytest.approx((0.5e-3, 0.1e-3), rel=0.03)  # Grobler's MR4S4 (thesis Fig. 2.9)
    assert car.locked_frequency == pytest.approx(3.0, abs=0.02)


def test_a_precharge_above_the_static_pressure_is_refused_at_its_line(design):
    raw = copy.deepcopy(design.raw)
    raw["strut"]["small"]["precharge_bar"] = 40
    with pytest.raises(ConfigError, match=r"strut\.small\.precharge_bar.*static pressure"):
        system_spec(design_from_dict(raw, "x.yaml"))
    raw = copy.deepcopy(design.raw)
    raw["strut"]["large"]["polytropic_index"] = 1.6
    with pytest.raises(ConfigError, match="polytropic_index"):
        system_spec(design_from_dict(raw, "x.yaml"))


def test_table_6_1_settings(design):
    strut = system_spec(design).strut
    i_d, i_b = operating_currents(design, strut)
    assert len(SETTING_NAMES) == 14
    lock = named_setting(design, strut, "lock")
    assert lock.large == lock.small == (pytest.approx(i_d), pytest.approx(i_b))
    medium = named_setting(design, strut, "medium_30")
    assert medium.large == (pytest.approx(0.3 * i_d), 0.0) and medium.small == (pytest.approx(i_d), pytest.approx(i_b))
    assert TABLE_6_1["hard_70"] == (1.0, 1.0, 0.7, 0.0)
    with pytest.raises(ConfigError, match="soft_0, soft_30.*lock"):
        named_setting(design, strut, "sporty")
    with pytest.raises(ConfigError, match="large_blocking"):
        explicit_setting(design, strut, 0.1, 5.0, 0.1, 0.0)


# -- the force law --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [1.0, 1.4])
def test_open_valves_follow_the_polytropic_curve_of_the_combined_volume(design, table, n):
    strut = _strut(design, table, "soft_0", valve_dp_scale=1e-3, friction=0.0)
    strut = Strut(_with_index(strut, n), strut.vmap, strut.setting)
    run = run_triangle(strut, 0.01, amplitude=0.04, cycles=2, step=2e-4)
    volume = sum(strut.spec.static_volumes())
    np.testing.assert_allclose(run.force, gas_force(strut.spec, volume, run.x, n), rtol=GAS_RTOL)
    np.testing.assert_allclose(run.p_acc[0], run.p_acc[1], rtol=GAS_RTOL)  # the two share the force
    if n > 1.0:  # stiffer than the isothermal curve by the closed form (V/(V − A x))^(n − 1)
        top = np.argmax(run.x)
        ratio = run.force[top] / gas_force(strut.spec, volume, run.x[top], 1.0)
        assert ratio == pytest.approx((volume / (volume - strut.spec.piston_area * run.x[top])) ** 0.4, rel=GAS_RTOL)


def test_a_blocked_path_holds_its_pressure_until_the_yield_pressure_then_leaks(design, table):
    strut = _strut(design, table, "hard_0")  # large path blocked, small open
    velocity = 0.001
    run = run_triangle(strut, velocity, amplitude=0.04, cycles=1, step=1e-4)
    (leak,) = run.leak
    assert leak.path == "large"
    before = run.t < leak.t
    assert np.all(run.p_acc[0][before] == strut.spec.static_pressure)  # exactly: no flow below the yield
    assert np.all(run.flow[0][before] == 0.0)
    assert leak.dp_before <= leak.yield_pressure < leak.dp
    assert leak.yield_pressure == pytest.approx(strut.yield_pressures()[0])
    # closed form: the small gas alone (n = 1) plus its valve's viscous ΔP reaches P_s + yield at x_leak
    spec = strut.spec
    v_small = spec.static_volumes()[1]
    visc = strut.vmap.pressure([spec.piston_area * velocity], 0.0, 0.0)[0]
    target = spec.static_pressure + leak.yield_pressure - visc
    x_leak = v_small * (1 - spec.static_pressure / target) / spec.piston_area
    assert leak.x == pytest.approx(x_leak, abs=1.5e-4)  # within the 0.1 mm step
    assert 0.02 < leak.x < 0.03  # the thesis' kink: 25 mm (Fig. 6.10)
    after = run.t > leak.t
    assert run.p_acc[0][after].max() > spec.static_pressure  # leaked oil is trapped in the large accumulator
    assert run.p_acc[0][-1] > spec.static_pressure


def test_the_strut_sticks_when_nothing_moves(design, table):
    strut = _strut(design, table, "soft_100")
    state = strut.initial_state()
    p_rest = state[2] + 0.5 * min(strut.yield_pressures())  # inside both valves' yield band
    p, q1, q2, new = strut.solve(0.0, 0.0, 1e-3, (state[0], state[1], p_rest))
    assert (p, q1, q2) == (p_rest, 0.0, 0.0) and new[:2] == state[:2]


def test_a_rigid_demand_is_solved_exactly(design, table):
    strut = _strut(design, table, "lock")
    state = strut.initial_state()
    for a, b in ((2e-4, 1e-10), (-3e-4, 1e-11), (1e-6, 1e-9)):
        p, q1, q2, _ = strut.solve(a, b, 1e-3, state)
        assert q1 + q2 == pytest.approx(a - b * p, rel=1e-10, abs=1e-16)


def test_seal_friction_adds_coulomb_force_to_a_prescribed_motion(design, table):
    plain = run_triangle(_strut(design, table, "soft_30", friction=0.0), 0.05, cycles=1, step=5e-4)
    rubbing = run_triangle(_strut(design, table, "soft_30", friction=150.0), 0.05, cycles=1, step=5e-4)
    np.testing.assert_allclose(rubbing.force - plain.force, 150.0 * np.sign(plain.v), rtol=0, atol=1e-6)


def test_time_step_convergence(design, table):
    strut = _strut(design, table, "hard_30")
    runs = [run_triangle(strut, 0.1, amplitude=0.04, cycles=2, step=s) for s in (4e-4, 2e-4, 1e-4)]
    grid = runs[0].x.size
    forces = [np.interp(np.linspace(0, 1, grid), np.linspace(0, 1, r.x.size), r.force) for r in runs]
    d1, d2 = np.max(np.abs(forces[0] - forces[1])), np.max(np.abs(forces[1] - forces[2]))
    span = np.ptp(forces[2])
    assert d2 < d1 and d2 < 0.02 * span  # first order; 0.1 mm steps within 2 % of the force range


def test_characterisation_outputs(design, table):
    spec = system_spec(design).strut
    settings = [named_setting(design, spec, n) for n in ("soft_0", "soft_100", "lock")]
    char = characterise(design, table, spec, settings, eval_spec(design), velocities=(0.05, 0.2), cycles=2, step=5e-4)
    v, comp, ext = force_velocity(char, "soft_100")
    assert list(v) == [0.05, 0.2]
    assert np.all(comp > spec.static_load) and np.all(ext < spec.static_load)
    assert comp[1] > comp[0] and ext[1] < ext[0]  # more force at the higher velocity
    _, lock_comp, _ = force_velocity(char, "lock")
    assert np.all(lock_comp > comp)
    assert [c.name for c in char.gas_curves] == ["soft", "medium", "hard"]
    assert char.run("lock", 0.2).leak  # prescribed motion forces flow through the lock's valves
