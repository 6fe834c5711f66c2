"""Coil self-heating during a supply step: R(t) = R(T0 + rise·(1 − e^(−t/τ_th))) in the lumped step response.

Checked against the integrating-factor solution of the linear circuit, an independent integration of a
saturating coil and of a coupled pair, the quadrature path in the limit of no rise, and the config parser.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

from mrvalve.base.errors import ConfigError, MrvalveError, MrvalveWarning
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.evaluation.gap import supply_step
from mrvalve.evaluation.response import SETTLE_RTOL, step_response
from mrvalve.geometry.model import CoilHeating
from mrvalve.materials.wires import COPPER_ALPHA20
from mrvalve.tables.table import Table

L, R, RS, V = 0.5, 10.0, 2.0, 12.0  # H, Ω, Ω, V: τ_el = L/(R + Rs) = 42 ms
DR, TAU = 4.0, 0.3  # Ω, s: the winding warms from R to R + DR with τ_th = 0.3 s


def linear_table() -> Table:
    """One coil "c" with a constant inductance L (H) on a current grid (A)."""
    grid = np.linspace(0.0, 1.2, 13)
    return Table(("c",), (grid,), {"c": R}, {"c.flux_linkage": L * grid, "c.L_incremental": L + 0.0 * grid}, {})


def tanh_table(grid) -> tuple[Table, callable]:
    """A saturating coil: λ = 0.4·tanh(i/0.3) + 0.05·i; returns the table and the exact L_d(i) (H)."""
    def incremental(i):
        return 0.4 / 0.3 / np.cosh(i / 0.3) ** 2 + 0.05
    table = Table(("c",), (grid,), {"c": R},
                  {"c.flux_linkage": 0.4 * np.tanh(grid / 0.3) + 0.05 * grid, "c.L_incremental": incremental(grid)}, {})
    return table, incremental


def heated_linear_current(t: float) -> float:
    """Exact i(t) (A) of L·di/dt = V − (R(t) + Rs)·i, i(0) = 0, R(t) = R + DR·(1 − e^(−t/τ)).

    Integrating factor: i(t) = ∫₀ᵗ (V/L)·exp(G(s) − G(t)) ds with G(t) = ∫₀ᵗ (R(s) + Rs)/L ds
    = ((R + Rs + DR)·t − DR·τ·(1 − e^(−t/τ)))/L, by quadrature.
    """
    def g(s):
        return ((R + RS + DR) * s + DR * TAU * math.expm1(-s / TAU)) / L
    value, _ = quad(lambda s: V / L * math.exp(g(s) - g(t)), 0.0, t, limit=200, epsabs=0.0, epsrel=1e-12)
    return value


def heated(table: Table, **kw):
    return step_response(table, {"c": V}, {"c": R}, {"c": RS}, hot_resistance={"c": R + DR},
                         thermal_time_constant={"c": TAU}, **kw)


# -- the physics ---------------------------------------------------------------------------------------
def test_a_linear_heated_coil_follows_the_integrating_factor_solution():
    resp = heated(linear_table())
    i = resp.current("c")
    cold, hot = V / (R + RS), V / (R + DR + RS)
    every = slice(None, None, 60)
    exact = np.array([heated_linear_current(t) for t in resp.t[every]])
    assert np.max(np.abs(i[every] - exact)) < 1e-8 * cold
    # the current rises on L/(R + Rs) towards the cold V/(R + Rs), then sags on τ_th to the hot one
    assert hot + 0.5 * (cold - hot) < i.max() < cold
    assert resp.steady == pytest.approx([hot], rel=1e-15)
    assert i[-1] == pytest.approx(hot, abs=SETTLE_RTOL * cold)
    # the default run lasts until the thermal sag has settled too, not just the electrical rise
    sag = V * DR / ((R + RS) * (R + DR + RS))
    assert resp.t[-1] >= TAU * math.log(sag / (0.5 * SETTLE_RTOL * cold))
    # t95 is the first crossing of 95 % of the final (hot) current, during the electrical rise (linear
    # interpolation between samples: ~1e-5)
    t63, t95 = resp.times(i)
    for level, t_level in ((1 - math.exp(-1), t63), (0.95, t95)):
        exact_t = brentq(lambda t, lv=level: heated_linear_current(t) - lv * hot, 1e-6, 0.3, xtol=1e-12)
        assert t_level == pytest.approx(exact_t, rel=2e-5)


def test_a_saturating_heated_coil_matches_an_independent_integration():
    table, incremental = tanh_table(np.linspace(0.0, 1.0, 201))
    resp = heated(table, duration=1.5)
    assert resp.t[-1] == pytest.approx(1.5)

    def rhs(t, y):
        return [(V - (R + RS - DR * math.expm1(-t / TAU)) * y[0]) / incremental(y[0])]
    ref = solve_ivp(rhs, (0.0, 1.5), [0.0], method="DOP853", rtol=1e-11, atol=1e-15, dense_output=True)
    cold = V / (R + RS)
    # 201 nodes: the Hermite L_d of the table is within ~1e-6 of the exact tanh law
    assert np.max(np.abs(resp.current("c") - ref.sol(resp.t)[0])) < 2e-5 * cold
    late = V / (R + RS - DR * math.expm1(-1.5 / TAU))  # quasi-static V/(R(t) + Rs) at the end
    assert resp.current("c")[-1] == pytest.approx(late, rel=1e-4)


def test_a_heated_coupled_pair_matches_an_independent_integration():
    lmat = np.array([[0.5, 0.3], [0.3, 0.8]])
    axes = (np.linspace(-0.2, 1.2, 15), np.linspace(-0.6, 0.6, 13))
    ia, ib = np.meshgrid(*axes, indexing="ij")
    ones = np.ones_like(ia)
    table = Table(("a", "b"), axes, {"a": 10.0, "b": 5.0}, {
        "a.flux_linkage": 0.5 * ia + 0.3 * ib, "b.flux_linkage": 0.3 * ia + 0.8 * ib,
        "a.L_incremental": 0.5 * ones, "b.L_incremental": 0.8 * ones, "L_incremental[a,b]": 0.3 * ones}, {})
    resp = step_response(table, {"a": 12.0}, source_resistance={"a": 2.0}, hot_resistance={"a": 14.0},
                         thermal_time_constant={"a": TAU}, duration=1.0)
    inverse = np.linalg.inv(lmat)

    def rhs(t, y):
        return inverse @ (np.array([12.0, 0.0]) - np.array([12.0 - 4.0 * math.expm1(-t / TAU), 5.0]) * y)
    # rates L⁻¹R of 6–33 /s: not stiff over 1 s, so an explicit 8th-order reference, independent of Radau
    ref = solve_ivp(rhs, (0.0, 1.0), [0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-14, dense_output=True)
    every = slice(None, None, 20)
    assert np.max(np.abs(resp.currents[every] - ref.sol(resp.t[every]).T)) < 1e-7
    assert resp.steady == pytest.approx([12.0 / 16.0, 0.0])
    # b first carries the Lenz current of a's rise (< 0), then the sag of a's current (di_a/dt < 0) induces
    # one of the other sign
    b = resp.current("b")
    assert b.min() < -0.05 and np.all(b[resp.t > 0.8] > 0.0)


def test_no_rise_is_bit_identical_and_a_tiny_rise_meets_the_quadrature_path():
    table, _ = tanh_table(np.linspace(0.0, 1.0, 11))
    plain = step_response(table, {"c": V}, source_resistance={"c": RS})
    zero = step_response(table, {"c": V}, source_resistance={"c": RS}, hot_resistance={"c": R},
                         thermal_time_constant={"c": TAU})
    assert np.array_equal(plain.t, zero.t) and np.array_equal(plain.currents, zero.currents)
    # a rise of 1e-9 Ω takes the integrated path: it must land on the quadrature's curve (both runs share the
    # uniform samples over the same duration); the quadrature's own error is ~3e-6 near 99 % of the rise,
    # the integrated path's ~3e-9 (both against Radau at rtol 1e-13)
    tiny = step_response(table, {"c": V}, source_resistance={"c": RS}, hot_resistance={"c": R + 1e-9},
                         thermal_time_constant={"c": TAU}, duration=plain.t[-1])
    common, a, b = np.intersect1d(tiny.t, plain.t, return_indices=True)
    assert len(common) >= 2001
    assert np.max(np.abs(tiny.current("c")[a] - plain.current("c")[b])) < 1e-5 * plain.steady[0]


def test_a_30_s_record_with_a_10_s_thermal_lag_integrates_quickly():
    table, _ = tanh_table(np.linspace(0.0, 1.0, 11))
    start = time.perf_counter()
    resp = step_response(table, {"c": 8.0}, hot_resistance={"c": 1.2 * R}, thermal_time_constant={"c": 10.0},
                         duration=30.0)
    elapsed = time.perf_counter() - start
    assert resp.t[-1] == pytest.approx(30.0)
    assert elapsed < 1.5  # ~0.2 s measured; loose for a shared machine
    quasi_static = 8.0 / (R * (1.0 + 0.2 * -math.expm1(-3.0)))
    assert resp.current("c")[-1] == pytest.approx(quasi_static, rel=1e-4)
    with pytest.raises(MrvalveError, match="still changing"):  # the sag has not settled after 3 τ_th
        resp.times(resp.current("c"))


def test_heating_arguments_are_checked():
    table = linear_table()
    with pytest.raises(MrvalveError, match="same coils"):
        step_response(table, {"c": V}, hot_resistance={"c": 12.0})
    with pytest.raises(MrvalveError, match="positive time"):
        step_response(table, {"c": V}, hot_resistance={"c": 12.0}, thermal_time_constant={"c": 0.0})


# -- the config and the supply step of a shipped valve ----------------------------------------------------
def with_heating(design, heating) -> dict:
    raw = design.raw
    for coil in raw["coils"]:
        coil["heating"] = heating
    return raw


def test_a_heated_config_warms_only_the_step_response(original_design, original_table):
    hot = design_from_dict(with_heating(original_design, {"rise_K": 40, "time_constant_s": 10}))
    coil, plain = hot.geometry.coils[0], original_design.geometry.coils[0]
    assert coil.heating == CoilHeating(rise=40.0, time_constant=10.0)
    assert coil.resistance == plain.resistance  # tables, L/R and current density stay at temperature_C
    ratio = 1.0 + COPPER_ALPHA20 * 40.0 / (1.0 + COPPER_ALPHA20 * (coil.temperature_c - 20.0))
    assert coil.hot_resistance == pytest.approx(coil.resistance * ratio, rel=1e-12)
    _, resp = supply_step(hot, original_table, {coil.name: coil.supply_voltage}, 30.0)
    cold_i = coil.supply_voltage / (coil.resistance + coil.source_resistance)
    hot_i = coil.supply_voltage / (coil.hot_resistance + coil.source_resistance)
    quasi_static = coil.supply_voltage / (coil.resistance - (coil.hot_resistance - coil.resistance)
                                          * math.expm1(-3.0) + coil.source_resistance)
    assert resp.steady[0] == pytest.approx(hot_i)
    assert hot_i < resp.current(coil.name)[-1] < cold_i
    assert resp.current(coil.name)[-1] == pytest.approx(quasi_static, rel=1e-4)
    # no rise: the very same response as without heating
    flat = design_from_dict(with_heating(original_design, {"rise_K": 0, "time_constant_s": 10}))
    _, a = supply_step(flat, original_table, {coil.name: coil.supply_voltage})
    _, b = supply_step(original_design, original_table, {coil.name: coil.supply_voltage})
    assert np.array_equal(a.t, b.t) and np.array_equal(a.currents, b.currents)


def write(tmp_path, raw) -> str:
    path = tmp_path / "valve.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False, default_flow_style=None, width=1000), encoding="utf-8")
    return str(path)


def line_of(path: str, pattern: str) -> int:
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    hits = [n for n, ln in enumerate(lines, 1) if re.search(pattern, ln)]
    assert len(hits) == 1
    return hits[0]


@pytest.mark.parametrize(("heating", "key", "phrase"), [
    ({"rise_K": -5, "time_constant_s": 10}, "rise_K", "must be >= 0 (K), got -5"),
    ({"rise_K": 40, "time_constant_s": 0}, "time_constant_s", "must be > 0 (s), got 0"),
    ({"rise_K": 40}, "time_constant_s", "is required but missing"),
    ({"rise_K": 40, "time_constant": 10}, "time_constant", "unknown key; did you mean 'time_constant_s'?"),
    (40, None, "must be a mapping"),
])
def test_bad_heating_is_refused_at_its_line(tmp_path, original_design, heating, key, phrase):
    path = write(tmp_path, with_heating(original_design, heating))
    with pytest.raises(ConfigError) as info:
        load_design(path)
    exc = info.value
    assert exc.key == "coils[0].heating" + (f".{key}" if key else "")
    assert exc.where == f"{path}:{line_of(path, r'heating: ')}"
    assert phrase in exc.message


def test_a_hot_winding_beyond_copper_s_range_warns(tmp_path, original_design):
    path = write(tmp_path, with_heating(original_design, {"rise_K": 300, "time_constant_s": 10}))
    with pytest.warns(MrvalveWarning, match=r"coils\[0\]\.heating\.rise_K: the winding would reach 3\d\d °C") as rec:
        load_design(path)
    assert str(rec[0].message).startswith(f"{path}:{line_of(path, r'heating: ')}: ")


def test_the_heated_runs_hand_interpolation_equals_the_tables():
    """Heated coupled runs interpolate L_d by hand (for speed): it must equal the table's interpolator."""
    from mrvalve.evaluation.response import _fast_inductance, _inductance_function

    axes = (np.linspace(-0.2, 1.2, 8), np.linspace(-0.6, 0.6, 5), np.linspace(0.0, 0.4, 3))
    grids = np.meshgrid(*axes, indexing="ij")
    rng = np.random.default_rng(3)
    q = {}
    for a, name in enumerate("abc"):
        q[f"{name}.L_incremental"] = 0.5 + 0.1 * np.cos(grids[0] + 2 * grids[1] + a) + 0.05 * grids[2]
        q[f"{name}.flux_linkage"] = grids[a]
    for x, y in (("a", "b"), ("a", "c"), ("b", "c")):
        q[f"L_incremental[{x},{y}]"] = 0.1 * np.sin(3 * grids[0] - grids[1] + grids[2])
    table = Table(("a", "b", "c"), axes, {"a": 1.0, "b": 1.0, "c": 1.0}, q, {})
    slow = _inductance_function(table)
    fast = _fast_inductance(table, slow)
    for point in rng.uniform([-0.25, -0.65, -0.02], [1.25, 0.65, 0.42], (200, 3)):  # a little extrapolation too
        assert np.max(np.abs(fast(point) - slow(point))) < 1e-14
