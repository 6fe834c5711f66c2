"""Lumped step response of the coils: analytic linear circuits, saturation, coupling, range errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm

from mrvalve.base.errors import MrvalveError
from mrvalve.evaluation.response import StepResponse, along, step_response, time_constant
from mrvalve.tables.table import Table

LN20 = math.log(20.0)  # t95 / τ of a first-order lag


# -- synthetic tables ---------------------------------------------------------------------------
def single_coil_table(grid, flux, incremental, resistance=10.0) -> Table:
    """One coil "c" on a current grid (A) with λ(i) (Wb-turn) and L_d(i) (H) given as functions."""
    z = np.linspace(-0.01, 0.01, 5)
    h = np.outer(grid, 1e5 * (1.0 + z / 0.02))  # a probe whose |H| is proportional to the current
    return Table(("c",), (grid,), {"c": resistance},
                 {"c.flux_linkage": flux(grid), "c.L_incremental": incremental(grid)}, {"gap": (z, h)})


def linear_pair_table(lmat, axes, resistance=(10.0, 5.0)) -> Table:
    """Coils "a" and "b" with a constant inductance matrix `lmat` (H) on the given current axes (A)."""
    ia, ib = np.meshgrid(*axes, indexing="ij")
    ones = np.ones_like(ia)
    q = {
        "a.flux_linkage": lmat[0, 0] * ia + lmat[0, 1] * ib,
        "b.flux_linkage": lmat[1, 0] * ia + lmat[1, 1] * ib,
        "a.L_incremental": lmat[0, 0] * ones,
        "b.L_incremental": lmat[1, 1] * ones,
        "L_incremental[a,b]": lmat[0, 1] * ones,
    }
    return Table(("a", "b"), tuple(axes), dict(zip(("a", "b"), resistance, strict=True)), q, {})


def tanh_coil(lam_s=0.4, i_s=0.3, leak=0.05):
    """λ = λs·tanh(i/is) + L_leak·i: incremental inductance falling from λs/is + L_leak to L_leak."""
    return (lambda i: lam_s * np.tanh(i / i_s) + leak * i,
            lambda i: lam_s / i_s / np.cosh(i / i_s) ** 2 + leak)


def late_coil(l0=0.05, l1=0.5, i_c=0.6, w=0.08):
    """Incremental inductance rising smoothly from l0 to l1 around i_c: small at first, large later."""
    def flux(i):
        return l0 * i + 0.5 * (l1 - l0) * (i + w * np.log(np.cosh((i - i_c) / w)) - w * np.log(np.cosh(i_c / w)))
    return flux, lambda i: l0 + 0.5 * (l1 - l0) * (1.0 + np.tanh((i - i_c) / w))


# -- linear circuits ------------------------------------------------------------------------------
def test_linear_coil_reproduces_the_first_order_response():
    L, R, Rs, V = 0.5, 10.0, 2.0, 12.0
    table = single_coil_table(np.linspace(0.0, 1.2, 13), lambda i: L * i, lambda i: L + 0 * i, R)
    resp = step_response(table, {"c": V}, {"c": R}, {"c": Rs})
    tau, final = L / (R + Rs), V / (R + Rs)
    t63, t95 = resp.times(resp.current("c"))
    assert t63 == pytest.approx(tau, rel=5e-3)
    assert t95 == pytest.approx(3 * tau, rel=5e-3)
    assert t95 == pytest.approx(LN20 * tau, rel=5e-5)  # the run stops 1e-6 short of the final current
    exact = final * (1.0 - np.exp(-resp.t / tau))
    assert np.max(np.abs(resp.current("c") - exact)) < 1e-4 * final
    assert resp.current("c")[-1] == pytest.approx(final, rel=2e-6)
    assert resp.driven == ("c",)
    short = step_response(table, {"c": V}, source_resistance={"c": Rs}, duration=3 * tau)
    assert short.t[-1] == pytest.approx(3 * tau)
    with pytest.raises(MrvalveError, match="still changing"):
        short.times(short.current("c"))


@pytest.mark.parametrize("mutual", [0.3, -0.3])
def test_coupled_linear_coils_match_the_matrix_exponential(mutual):
    lmat = np.array([[0.5, mutual], [mutual, 0.8]])
    table = linear_pair_table(lmat, (np.linspace(-0.2, 1.2, 15), np.linspace(-0.6, 0.6, 13)))
    r_total = np.array([10.0 + 2.0, 5.0])
    voltages = np.array([12.0, 3.0])
    initial = np.array([0.1, -0.1])
    resp = step_response(table, {"a": 12.0, "b": 3.0}, source_resistance={"a": 2.0}, initial={"a": 0.1, "b": -0.1})
    steady = voltages / r_total
    a = -np.linalg.solve(lmat, np.diag(r_total))
    every = slice(None, None, 7)  # expm is slow; a few hundred samples suffice
    exact = np.array([steady + expm(a * t) @ (initial - steady) for t in resp.t[every]])
    assert np.max(np.abs(resp.currents[every] - exact)) < 1e-4 * np.max(np.abs(steady))
    assert resp.steady == pytest.approx(steady)


@pytest.mark.parametrize("mutual", [0.3, -0.3])
def test_a_coil_held_at_zero_volts_carries_a_lenz_current_that_dies_away(mutual):
    """Stepping coil a up makes coil b's flux linkage grow as M·i_a; b's current opposes it: sign −M."""
    lmat = np.array([[0.5, mutual], [mutual, 0.8]])
    table = linear_pair_table(lmat, (np.linspace(0.0, 1.2, 13), np.linspace(-0.6, 0.6, 13)))
    resp = step_response(table, {"a": 12.0}, source_resistance={"a": 2.0})
    induced = resp.current("b")
    peak = induced[np.argmax(np.abs(induced))]
    assert np.sign(peak) == -np.sign(mutual)
    assert abs(peak) > 0.05 * resp.steady[0]
    assert np.all(np.sign(induced[1:]) * np.sign(peak) >= 0)  # one-signed, no ringing
    assert abs(induced[-1]) < 1e-5 * resp.steady[0]
    assert resp.steady[1] == 0.0 and resp.driven == ("a",)


def test_an_open_coil_carries_nothing_and_leaves_the_driven_coil_alone():
    lmat = np.array([[0.5, 0.3], [0.3, 0.8]])
    table = linear_pair_table(lmat, (np.linspace(0.0, 1.2, 13), np.linspace(0.0, 0.6, 7)))
    resp = step_response(table, {"a": 12.0}, source_resistance={"a": 2.0, "b": math.inf})
    assert np.all(resp.current("b") == 0.0)
    t63, _ = resp.times(resp.current("a"))
    assert t63 == pytest.approx(0.5 / 12.0, rel=1e-5)


# -- saturation: what sets t63 and t95 ------------------------------------------------------------
@pytest.mark.parametrize("shape", [tanh_coil, late_coil])
def test_step_times_follow_the_separated_integral(shape):
    """For one coil V = R·i + L_d(i)·di/dt separates: t(i) = ∫₀ⁱ L_d(i') / (V − R·i') di'."""
    flux, incremental = shape()
    table = single_coil_table(np.linspace(0.0, 1.0, 201), flux, incremental)
    resp = step_response(table, {"c": 12.0}, source_resistance={"c": 2.0})
    t63, t95 = resp.times(resp.current("c"))
    for t, level in ((t63, 1 - math.exp(-1)), (t95, 0.95)):
        exact = quad(lambda i: incremental(i) / (12.0 - 12.0 * i), 0.0, level, limit=200, epsrel=1e-10)[0]
        assert t == pytest.approx(exact, rel=1e-4)


@pytest.mark.parametrize("shape", [tanh_coil, late_coil])
def test_a_coarse_table_still_gives_the_step_times(shape):
    """The one-coil response uses dλ/di of the Hermite cubic through the table's λ and L_d: 11 nodes (the
    default grid) are within 1.5 %; linear interpolation of L_d was 10–20 % off on saturating valves."""
    flux, incremental = shape()
    table = single_coil_table(np.linspace(0.0, 1.0, 11), flux, incremental)
    resp = step_response(table, {"c": 12.0}, source_resistance={"c": 2.0})
    for t, level in zip(resp.times(resp.current("c")), (1 - math.exp(-1), 0.95), strict=True):
        exact = quad(lambda i: incremental(i) / (12.0 - 12.0 * i), 0.0, level, limit=200, epsrel=1e-10)[0]
        assert t == pytest.approx(exact, rel=0.015)


def test_which_inductance_shape_makes_t95_exceed_three_secant_time_constants():
    """t95 exceeds 3·L_sec/R only when L_d is large near the final current, not when the coil saturates.

    With x = i/I (I = V/R), t95 = (1/R)·∫₀^0.95 L_d(xI)/(1 − x) dx, while
    ln 20·L_sec/R = (ln 20/R)·∫₀¹ L_d(xI) dx (L_sec = λ(I)/I is the plain mean of
    L_d). The weight 1/(1 − x) puts half of its total ln 20 ≈ 3 beyond x = 0.78,
    so t95 is governed by L_d over the last fifth of the rise, where V − R·i → 0.
    A saturating coil (tanh: L_d falls) has its smallest L_d there: its current
    rises slowly at first (t63 > L_sec/R) and fast at the end (t95 < 3·L_sec/R).
    Only an L_d that is small at first and large near the final current gives
    t95 > 3·L_sec/R.
    """
    v, r, rs = 12.0, 10.0, 2.0
    grid = np.linspace(0.0, 1.0, 201)
    ratios = {}
    for name, shape in (("tanh", tanh_coil), ("late", late_coil)):
        flux, incremental = shape()
        table = single_coil_table(grid, flux, incremental, r)
        resp = step_response(table, {"c": v}, source_resistance={"c": rs})
        t63, t95 = resp.times(resp.current("c"))
        tau_sec = time_constant(table, "c", v / (r + rs), source_resistance=rs)
        assert tau_sec == pytest.approx(flux(1.0) / (r + rs), rel=1e-12)
        ratios[name] = (t63 / tau_sec, t95 / tau_sec)
    assert ratios["tanh"][0] > 1.0 and ratios["tanh"][1] < 3.0
    assert ratios["late"][1] > 3.0
    # nor is the large initial L_d of a saturating coil a guide: t95 stays below even one τ0 = L_d(0)/R
    flux, incremental = tanh_coil()
    assert ratios["tanh"][1] * flux(1.0) / (r + rs) < incremental(0.0) / (r + rs)


# -- errors ------------------------------------------------------------------------------------
def test_a_current_leaving_the_table_is_an_error_naming_the_coil():
    lmat = np.array([[0.5, 0.3], [0.3, 0.8]])
    table = linear_pair_table(lmat, (np.linspace(0.0, 1.2, 13), np.linspace(0.0, 0.6, 7)))
    with pytest.raises(MrvalveError, match=r"coil 'b' left the table's range \(0 … 0.6 A\).*tables.currents.b"):
        step_response(table, {"a": 12.0}, source_resistance={"a": 2.0})
    with pytest.raises(MrvalveError, match=r"steady current .* 1.5 A of coil 'a' lies outside.*tables.currents.a"):
        step_response(table, {"a": 18.0}, source_resistance={"a": 2.0, "b": math.inf})
    with pytest.raises(MrvalveError, match="no coil named 'x'"):
        step_response(table, {"x": 1.0})


# -- reading times off a signal ------------------------------------------------------------------
def _response(t: np.ndarray) -> StepResponse:
    return StepResponse(t, np.zeros((len(t), 1)), ("c",), ("c",), np.zeros(1))


def test_times_of_a_known_exponential():
    tau = 0.02
    resp = _response(np.linspace(0.0, 20 * tau, 4001))
    rising = 2.0 + 3.0 * (1.0 - np.exp(-resp.t / tau))  # from 2 to 5: fractions of the change
    assert resp.times(rising) == pytest.approx((tau, LN20 * tau), rel=1e-5)
    falling = np.exp(-resp.t / tau)
    assert resp.times(falling, levels=(0.5,)) == pytest.approx((math.log(2) * tau,), rel=1e-5)
    assert math.isnan(resp.times(rising, levels=(1.2,))[0])  # never reached
    assert all(math.isnan(x) for x in resp.times(np.ones_like(resp.t)))  # nothing changed


def test_times_refuses_a_signal_that_has_not_settled():
    tau = 0.02
    resp = _response(np.linspace(0.0, 4 * tau, 801))
    with pytest.raises(MrvalveError, match="still changing"):
        resp.times(1.0 - np.exp(-resp.t / tau))
    with pytest.raises(MrvalveError, match="still changing"):
        resp.times(resp.t)  # a ramp never settles


def test_along_evaluates_scalars_and_profiles():
    L = 0.5
    table = single_coil_table(np.linspace(0.0, 1.2, 13), lambda i: L * i, lambda i: L + 0 * i)
    resp = step_response(table, {"c": 12.0}, source_resistance={"c": 2.0})
    i = resp.current("c")
    assert along(table, resp, "c.flux_linkage") == pytest.approx(L * i, rel=1e-12, abs=1e-15)
    z, h = table.profiles["gap"]
    profile = along(table, resp, "gap")
    assert profile.shape == (len(resp.t), len(z))
    assert profile == pytest.approx(np.outer(i, 1e5 * (1.0 + z / 0.02)), rel=1e-10, abs=1e-9)
    with pytest.raises(MrvalveError, match="no quantity 'nope'"):
        along(table, resp, "nope")


# -- the real valve -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def valve(dual_table):
    return dual_table


@pytest.mark.parametrize(("coil", "other"), [("small", "large"), ("large", "small")])
def test_the_dual_coil_valve_settles_faster_than_three_secant_time_constants(valve, coil, other):
    """Each coil at 12 V, the other open: its L_d falls with current, so t95 < 3·L/R < 3·L_d(0)/R."""
    resp = step_response(valve, {coil: 12.0}, source_resistance={other: math.inf})
    final = 12.0 / valve.resistance[coil]
    assert resp.current(coil)[-1] == pytest.approx(final, rel=2e-6)
    t63, t95 = resp.times(resp.current(coil))
    tau = time_constant(valve, coil, final)
    k = valve.coil_names.index(coil)
    off = int(np.flatnonzero(valve.axes[1 - k] == 0.0)[0])  # the other coil's 0 A grid point
    assert tau == pytest.approx(valve.quantities[f"{coil}.L_over_R"][(-1, off) if k == 0 else (off, -1)], rel=1e-9)
    assert tau < t63 < t95 < 3 * tau
    h63, h95 = resp.times(along(valve, resp, "gap.active_H[0]"))
    assert t63 < h63 and t95 < h95  # the gap field is convex in the current, so it lags the current


def test_a_closed_partner_coil_carries_a_reverse_induced_current(valve):
    """Small coil stepped, large coil closed at 0 V: Lenz's law drives a reverse current in the large
    coil, which the committed table (large axis from −¼ of its current) holds; it decays to zero."""
    resp = step_response(valve, {"small": 12.0})
    large = resp.current("large")
    assert large.min() < -0.05 and large.min() >= valve.axes[1][0]
    assert abs(large[-1]) < 1e-4


def test_a_table_without_negative_currents_has_no_room_for_the_induced_current(valve):
    keep = valve.axes[1] >= 0
    positive = Table(
        coil_names=valve.coil_names,
        axes=(valve.axes[0], valve.axes[1][keep]),
        resistance=valve.resistance,
        quantities={n: v[:, keep] for n, v in valve.quantities.items()},
        profiles={n: (z, h[:, keep]) for n, (z, h) in valve.profiles.items()},
    )
    with pytest.raises(MrvalveError, match=r"coil 'large' left the table's range"):
        step_response(positive, {"small": 12.0})
