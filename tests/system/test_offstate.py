"""The shipped MR4S4 valve's off-state (thesis eqs. 19-21) and seal friction, against closed forms.

The closed forms here are computed from the config's own numbers (gap, core radius, pole and
spacer lengths, C, c), not by calling the code under test: eq. 19's viscous term with eq. 20-21,
C·4·L·τη/D with D = 2g, τη = η(γ̇)·γ̇, η = (1.1e-4·γ̇)^-0.3, γ̇ = 6Q/(w g²), w = 2π r_m; and
Phillips' 12ηQL/(g³w) for the datasheet viscosity the config used before (0.112 Pa·s).
The claims of OFFSTATE_README.md that these check: the off-state follows eq. 21; it is 8-16x
the datasheet viscosity's at 0.05-0.5 L/s; the 0.51 mm valve's off-state then lies above this
valve's lock ΔP from 0.1 L/s (thesis §5.6-5.7), which the datasheet viscosity cannot give; the
zero-flow yield is the earlier config's; c = 2.07 is nearer the measured 28.7 bar blocking than
the thesis' c = 0.7; the strut's damping grows many-fold; the hard setting still leaks near 25 mm.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import shipped

from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.evaluation.gap import gap_annulus, pressure_drop_for
from mrvalve.evaluation.spec import eval_spec
from mrvalve.system.settings import named_setting, operating_currents
from mrvalve.system.spec import system_spec
from mrvalve.system.strut import characterise, force_velocity, strut_valve_map

FLOWS = np.array([0.05, 0.1, 0.2, 0.5]) * 1e-3  # m³/s: γ̇ ≈ 1.2e3-1.2e4 1/s, the thesis' range (Fig. 6.4)
EQ21_RTOL = 2e-3  # evaluator vs the closed form: only the geometry's float rounding differs
MAP_RTOL = 1e-2  # the strut's piecewise-linear valve map (160 geometric flows) vs the closed form
DATASHEET_ETA = 0.112  # Pa·s


def _geometry(raw: dict) -> tuple[float, float, float]:
    """(g, w, L) in m from a config's geometry numbers (mm): the flow path is both poles and the spacer."""
    geo = raw["geometry"]
    g = geo["gap"] * 1e-3
    w = 2 * math.pi * (geo["core_radius"] + 0.5 * geo["gap"]) * 1e-3
    length = (2 * geo["pole_length"] + geo["spacer_length"]) * 1e-3
    return g, w, length


def _eq19_viscous(q, g, w, length, scale_c):
    rate = 6 * np.asarray(q) / (w * g * g)
    tau = (1.1e-4 * rate) ** -0.3 * rate  # eqs. 20-21
    return scale_c * 4 * length * tau / (2 * g)  # eq. 19 with D = 2g


def _phillips(q, g, w, length, eta=DATASHEET_ETA):
    return 12 * eta * np.asarray(q) * length / (g**3 * w)


@pytest.fixture(scope="module")
def shipped_design():
    return load_design(shipped.MR4S4)


def _variant(design, hydraulics=None, friction=None):
    raw = copy.deepcopy(design.raw)
    if hydraulics is not None:
        for key in ("model", "c", "C"):
            raw["hydraulics"].pop(key, None)
        raw["hydraulics"].update(hydraulics)
    if friction is not None:
        raw["strut"]["friction_N"] = friction
    return design_from_dict(raw, source=design.source)


def _states(design):
    strut = system_spec(design).strut
    i_d, i_b = operating_currents(design, strut)
    names = [c.name for c in design.geometry.coils]
    both = [0.0] * len(names)
    both[names.index(strut.damping_coil)], both[names.index(strut.blocking_coil)] = i_d, i_b
    small = [0.0] * len(names)
    small[names.index(strut.damping_coil)] = i_d
    return {"off": [0.0] * len(names), "small": small, "both": both}


def _drop(design, table, flows, state):
    spec = eval_spec(design)
    annulus = gap_annulus(design, spec.hydraulics.extra_length)
    probe = design.geometry.probes[0].name
    z, h = table.profile(probe, _states(design)[state])
    return pressure_drop_for(spec, annulus, np.asarray(flows, dtype=float), z, h)


# -- the valve ------------------------------------------------------------------------------------------------
def test_the_shipped_off_state_is_eq_19_21(shipped_design, table):
    raw = shipped_design.raw
    assert raw["hydraulics"]["model"] == "shear_thinning"
    g, w, length = _geometry(raw)
    expected = _eq19_viscous(FLOWS, g, w, length, raw["hydraulics"]["C"])
    rate = 6 * FLOWS / (w * g * g)
    assert rate[0] > 1e3 and rate[-1] < 1.3e4  # the shear rates the claim is made at
    off = _drop(shipped_design, table, FLOWS, "off")
    np.testing.assert_allclose(off.total, expected, rtol=EQ21_RTOL)
    # and the strut sees the same off-state through its valve map
    spec = system_spec(shipped_design).strut
    vmap = strut_valve_map(shipped_design, table, spec, [named_setting(shipped_design, spec, "soft_0")],
                           eval_spec(shipped_design))
    np.testing.assert_allclose(vmap.pressure(FLOWS, 0.0, 0.0), expected * spec.valve_dp_scale, rtol=MAP_RTOL)


def test_the_thesis_off_state_is_8_to_16_times_the_datasheet_viscosity(shipped_design, table):
    g, w, length = _geometry(shipped_design.raw)
    ratio = _drop(shipped_design, table, FLOWS, "off").total / _phillips(FLOWS, g, w, length)
    assert np.all(np.diff(ratio) < 0)  # shear thinning: the ratio falls with flow
    assert ratio[-1] > 8.0 and ratio[0] < 17.0
    before = _variant(shipped_design, {"model": "bingham", "c": "yang"})
    np.testing.assert_allclose(_drop(before, table, FLOWS, "off").total, _phillips(FLOWS, g, w, length), rtol=EQ21_RTOL)


def test_the_051_valve_off_state_lies_above_this_valves_lock_only_with_eq_21(shipped_design, table):
    """Thesis L844/L860: the 0.51 mm valve's off-state was above the 4S4's high-damping curve, which the
    1.21 mm valve's lock "reaches most of"; so off(0.51 mm) ≳ lock(1.21 mm) at the same flows."""
    narrow = load_design(shipped.DUAL).raw
    g, w, length = _geometry(narrow)
    c_scale = shipped_design.raw["hydraulics"]["C"]
    lock = _drop(shipped_design, table, FLOWS, "both").total
    thesis = _eq19_viscous(FLOWS, g, w, length, c_scale) / lock
    assert np.all(thesis[1:] > 1.0) and thesis[0] > 0.5  # from 0.1 L/s up
    before = _variant(shipped_design, {"model": "bingham", "c": "yang"})
    datasheet = _phillips(FLOWS, g, w, length) / _drop(before, table, FLOWS, "both").total
    assert np.all(datasheet < 0.7)  # the datasheet viscosity cannot put it there at any of these flows


def test_the_zero_flow_yield_is_the_earlier_configs_and_flat_in_flow(shipped_design, table):
    c = shipped_design.raw["hydraulics"]["c"]
    assert c == pytest.approx(2.07)  # Yang's c at zero flow (Yang et al. 2002: 2.07 + ...)
    before = _variant(shipped_design, {"model": "bingham", "c": "yang"})
    flows = np.concatenate([[0.0], FLOWS])
    now, then = _drop(shipped_design, table, flows, "both"), _drop(before, table, flows, "both")
    assert now.field[0] == pytest.approx(then.field[0], rel=1e-9)
    np.testing.assert_allclose(now.field, now.field[0], rtol=1e-12)  # eq. 19's fixed c
    assert then.field[-1] > 1.05 * then.field[0]  # Yang's c made it rise with flow: +9 % by 0.5 L/s
    small_now, small_then = _drop(shipped_design, table, flows, "small"), _drop(before, table, flows, "small")
    np.testing.assert_allclose(small_now.field, small_then.field[0], rtol=1e-9)
    assert small_then.field[-1] > 1.15 * small_then.field[0]  # the small coil's: +21 %


def test_c_2_07_is_nearer_the_measured_blocking_than_the_thesis_c(shipped_design, table):
    """Thesis §5.10 (L963): 28.7 bar across the valve with both coils at 5 mm/s strut speed."""
    area = system_spec(shipped_design).strut.piston_area
    q = [area * 0.005]
    shipped_bar = _drop(shipped_design, table, q, "both").total[0] / 1e5
    printed = _variant(shipped_design, {"model": "shear_thinning", "c": 0.7, "C": 1.0})
    printed_bar = _drop(printed, table, q, "both").total[0] / 1e5
    assert printed_bar < 0.3 * 28.7 < 0.6 * 28.7 < shipped_bar < 28.7
    # the field parts scale with c exactly (eq. 19's second term): an independent check of the two
    field_ratio = _drop(shipped_design, table, q, "both").field[0] / _drop(printed, table, q, "both").field[0]
    assert field_ratio == pytest.approx(2.07 / 0.7, rel=1e-9)


# -- the strut ------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fv(shipped_design, table):
    """F at x = 0 (compression, extension) of soft_0, hard_0, lock at 10 and 100 mm/s: before, eq. 21, shipped."""
    designs = {"before": _variant(shipped_design, {"model": "bingham", "c": "yang"}, 0.0),
               "eq21": _variant(shipped_design, friction=0.0), "shipped": shipped_design}
    out = {}
    for label, design in designs.items():
        spec = system_spec(design).strut
        settings = [named_setting(design, spec, n) for n in ("soft_0", "hard_0", "lock")]
        char = characterise(design, table, spec, settings, eval_spec(design), (0.01, 0.1))
        out[label] = {n: force_velocity(char, n) for n in ("soft_0", "hard_0", "lock")}
        out[label]["hard_0_leaks"] = [leak.x for r in char.runs if r.setting == "hard_0" for leak in r.leak]
        out[label]["friction"] = spec.friction
    return out


def test_the_off_state_multiplies_the_strut_damping(fv):
    for name in ("soft_0", "hard_0"):
        damp = {k: 0.5 * (fv[k][name][1] - fv[k][name][2]) for k in ("before", "eq21")}
        assert np.all(damp["eq21"] > 8 * damp["before"])  # 41 -> 504 N for soft_0 at 100 mm/s
    # the valve's share at 100 mm/s in soft_0 (two paths in parallel) against the closed form of one path
    # carrying at least half the flow: F ≥ A_p·eq19(Q/2), and at most A_p·eq19(Q)
    g, w, length = _geometry(load_design(shipped.MR4S4).raw)
    area = math.pi / 4 * (load_design(shipped.MR4S4).raw["strut"]["piston_diameter_mm"] * 1e-3) ** 2
    q = area * 0.1
    soft = 0.5 * (fv["eq21"]["soft_0"][1][1] - fv["eq21"]["soft_0"][2][1])
    assert area * _eq19_viscous(q / 2, g, w, length, 1.0) * 0.95 < soft < area * _eq19_viscous(q, g, w, length, 1.0)


def test_the_off_state_narrows_the_range_from_soft_to_lock(fv):
    """The lock's damping over soft_0's at 100 mm/s: 81x before, 7.3x with eq. 21 (5.9x with the friction)."""
    def ratio(k):
        return (fv[k]["lock"][1][1] - fv[k]["lock"][2][1]) / (fv[k]["soft_0"][1][1] - fv[k]["soft_0"][2][1])
    assert ratio("before") > 50 > 10 > ratio("eq21") > ratio("shipped") > 4


def test_seal_friction_adds_its_coulomb_force_to_the_f_v_curve(fv):
    friction = fv["shipped"]["friction"]
    assert 45.0 <= friction <= 430.0  # the config's stated range of the estimate
    for name in ("soft_0", "hard_0"):
        _, comp, ext = fv["shipped"][name]
        _, comp0, ext0 = fv["eq21"][name]
        np.testing.assert_allclose(comp - comp0, friction, atol=1e-6)
        np.testing.assert_allclose(ext0 - ext, friction, atol=1e-6)


def test_the_hard_setting_still_leaks_near_the_thesis_kink(fv):
    """Thesis Fig. 6.10: the hard setting's kink at about 25 mm compression."""
    leaks = fv["shipped"]["hard_0_leaks"]
    assert len(leaks) == 2 and all(0.02 < x < 0.026 for x in leaks)
