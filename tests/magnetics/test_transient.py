"""The transient eddy-current solver against closed forms, energy conservation and the thesis' measurements.

Tolerances are stated in each test; the measured errors are in its docstring.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq
from scipy.special import jn_zeros

from mrvalve.base.errors import MrvalveError
from mrvalve.design.parser import design_from_dict
from mrvalve.evaluation.transient import eddy_current_model, transient_step_response
from mrvalve.io.csvtable import write_csv_table
from mrvalve.magnetics.discretise import eddy_mass
from mrvalve.magnetics.settings import SolverSettings
from mrvalve.magnetics.transient import SwitchOff, step_times
from mrvalve.materials.library import MU0

FLUID = {"yield_stress": {"model": "carlson", "phi": 0.32}}


@pytest.fixture(scope="module")
def dual(dual_design):
    return dual_design


@pytest.fixture(scope="module")
def dual_model(dual):
    return eddy_current_model(dual, conductivity={})


# -- designs -------------------------------------------------------------------------------------------
A, MU_R, SIGMA = 10e-3, 100.0, 1e6  # cylinder radius (m), relative permeability, S/m


def _cylinder_design(h_max_mm: float = 0.5):
    """A solid linear conducting cylinder (r < 10 mm, 40 mm long) in a uniform winding.

    A non-conducting μr = 10⁵ yoke (tube outside the winding, plates on the
    cylinder's end faces) returns the flux, so the surface field is NI/l and
    H_r = 0 on the end faces: the 1-D diffusion solution holds exactly.
    """
    raw = {
        "name": "cylinder",
        "materials": {"cyl": {"mu_r": MU_R, "kind": "steel", "conductivity": SIGMA},
                      "yoke": {"mu_r": 1e5, "kind": "steel", "conductivity": 0.0}},
        "geometry": {"regions": [
            {"name": "cylinder", "material": "cyl", "rect": [0, 10, -20, 20]},
            {"name": "winding", "material": "copper", "rect": [10.5, 11.5, -20, 20]},
            {"name": "tube", "material": "yoke", "rect": [11.5, 14, -20, 20]},
            {"name": "top", "material": "yoke", "rect": [0, 14, 20, 23]},
            {"name": "bottom", "material": "yoke", "rect": [0, 14, -23, -20]},
        ], "background": "air", "box": [20, -30, 30]},
        "coils": [{"name": "c", "region": "winding", "turns": 100, "wire": {"diameter_mm": 0.3}, "current": 1.0}],
        "probes": [{"name": "inside", "r": 5, "z": [0, 10]}],
        "solver": {"h_max": h_max_mm, "h_far": 4, "min_cells": 2},
    }
    return design_from_dict(raw)


def _linear_valve(coils):
    """The two-coil template valve with linear, non-conducting materials (σ = 0 everywhere)."""
    raw = {
        "name": "linear",
        "materials": {"lin_steel": {"mu_r": 1000, "kind": "steel"},
                      "lin_fluid": {"mu_r": 5, "kind": "fluid", "viscosity_pa_s": 0.1}},
        "geometry": {
            "template": "annular_housing_coil",
            "core_radius": 20, "gap": 0.6, "pole_length": 14, "spacer_length": 16,
            "window_depth": 7, "housing_thickness": 10,
            "materials": {"core": "lin_steel", "poles": "lin_steel", "housing": "lin_steel",
                          "fluid": "lin_fluid", "spacer": "air"},
        },
        "coils": coils,
        "fluid": FLUID,
    }
    return design_from_dict(raw)


TWO_COILS = [{"name": "a", "turns": 200, "wire": {"diameter_mm": 0.2}, "supply": {"voltage": 12}},
             {"name": "b", "turns": 350, "wire": {"diameter_mm": 0.4}, "supply": {"voltage": 12}}]


# -- building blocks -----------------------------------------------------------------------------------
def test_eddy_mass_integrates_a_uniform_axial_field_exactly():
    """ψ = B·s/2 is a uniform B_z; ψ̇ᵀMψ̇ must equal ∫σ(Ḃr/2)²dV = σḂ²πl·a⁴/8 over the cylinder (1e-9)."""
    model = eddy_current_model(_cylinder_design(1.0), conductivity={})
    grid = model.fd.grid
    s = np.tile(grid.r**2, len(grid.z))
    psi_dot = 0.5 * s[model.fd.system.free]  # Ḃ = 1 T/s
    length = 40e-3
    assert float(psi_dot @ (model.mass @ psi_dot)) == pytest.approx(SIGMA * np.pi * length * A**4 / 8, rel=1e-9)
    assert eddy_mass(grid).shape == (grid.cells, 4, 4)
    assert np.all(model.conductivity[model.fd.region_index.ravel() == 1] == 0.0)  # the winding


def test_step_times_grow_geometrically_and_end_on_the_duration():
    t = step_times(0.1, 120, 1e-6)
    h = np.diff(t)
    assert len(t) == 121 and t[0] == 0.0 and t[-1] == 0.1
    assert h[0] == pytest.approx(1e-6)
    assert np.allclose(h[1:-1] / h[:-2], h[1] / h[0], rtol=1e-9)
    capped = step_times(0.1, 120, 1e-6, max_step=2e-3)
    assert np.max(np.diff(capped)) <= 2e-3 * (1 + 1e-9)
    assert np.allclose(step_times(0.12, 120, 1e-3), np.linspace(0, 0.12, 121))
    with pytest.raises(MrvalveError, match="cannot fit"):
        step_times(1e-4, 120, 1e-5)
    with pytest.raises(MrvalveError, match="grow"):
        step_times(10.0, 10, 1e-6)


# -- analytic checks -----------------------------------------------------------------------------------
@pytest.mark.slow
def test_magnetic_diffusion_into_a_long_conducting_cylinder():
    """Current step on the solenoid: Φ(t)/Φ∞ = 1 − Σ 4/λn²·exp(−λn²t/τd), τd = μσa² (2 %).

    Measured: t63 −0.2 % (0.1110 τd against 0.1113 τd), slowest-mode time
    constant −0.4 % (fitted over 0.3–0.8 τd), Φ within 0.2 % of the series at
    0.02–0.4 τd.
    """
    model = eddy_current_model(_cylinder_design(), conductivity={})
    tau_d = MU_R * MU0 * SIGMA * A**2
    run = model.step({}, 0.8 * tau_d, currents={"c": 1.0}, steps=240, first_step=1e-4 * tau_d, keep_fields=True)
    grid = model.fd.grid
    i_a, j_0 = int(np.argmin(abs(grid.r - A))), int(np.argmin(abs(grid.z)))
    assert grid.r[i_a] == pytest.approx(A) and grid.z[j_0] == pytest.approx(0.0, abs=1e-12)
    flux = 2 * np.pi * run.psi[:, j_0, i_a]
    final = 2 * np.pi * model.static([1.0]).field.psi[j_0, i_a]
    progress = flux / final

    lam = jn_zeros(0, 400)

    def series(x):
        return 1.0 - np.sum(4.0 / lam**2 * np.exp(-(lam**2) * x))

    x63 = brentq(lambda x: series(x) - (1 - math.exp(-1)), 1e-4, 1.0)
    t63 = float(np.interp(1 - math.exp(-1), progress, run.t))
    assert t63 / tau_d == pytest.approx(x63, rel=0.02)
    late = (run.t > 0.3 * tau_d) & (run.t < 0.8 * tau_d)
    slope = np.polyfit(run.t[late], np.log(1.0 - progress[late]), 1)[0]
    assert -1.0 / slope == pytest.approx(tau_d / lam[0] ** 2, rel=0.02)
    for x in (0.02, 0.1, 0.4):
        assert float(np.interp(x * tau_d, run.t, progress)) == pytest.approx(series(x), rel=0.005)


def test_without_conductivity_the_current_step_is_first_order():
    """σ = 0: i = V/R·(1 − e^(−tR/L)) with L = λ/I from the static solver (1 % of V/R).

    Measured: 0.06 % of V/R over five time constants; the reported L/R equals L/R.
    """
    design = _linear_valve(TWO_COILS[:1])
    model = eddy_current_model(design, conductivity={})
    assert not np.any(model.conductivity)
    r = design.geometry.coils[0].resistance
    tau = model.static([1.0]).flux_linkage[0] / r
    run = model.step({"a": 12.0}, 5 * tau)
    exact = 12.0 / r * (1.0 - np.exp(-run.t / tau))
    assert np.max(np.abs(run.current("a") - exact)) < 0.01 * 12.0 / r
    assert run.l_over_r["a"] == pytest.approx(tau, rel=1e-9)
    assert run.times["current.a"][0] == pytest.approx(tau, rel=0.01)
    assert run.times["current.a"][1] == pytest.approx(tau * math.log(20), rel=0.01)


@pytest.mark.parametrize("mode, r_off", [("diode", 0.0), ("resistor", 50.0)])
def test_switch_off_of_coupled_coils_through_diodes_or_a_resistor(mode, r_off):
    """σ = 0, two coupled coils: coil a on (b idle behind its flyback diode), then off.

    While a rises, b's diode blocks (b's induced current would be negative).
    After switch-off both loops conduct forwards: i(t) = exp(−L⁻¹R t)·i(t_off),
    with R = diag(R_a + R_off, R_b) (1 % of i_a(t_off)). Measured: 0.08 % (diode), 0.25 % (resistor).
    """
    design = _linear_valve(TWO_COILS)
    model = eddy_current_model(design, conductivity={})
    inductance = model.static([1.0, 0.0]).inductance_incremental
    resistance = np.array([c.resistance for c in design.geometry.coils])
    tau_a = inductance[0, 0] / resistance[0]
    run = model.step({"a": 12.0}, 4 * tau_a, switch_off=SwitchOff(mode, r_off))
    k = int(np.searchsorted(run.t, run.t_off))
    assert np.all(run.currents[: k + 1, 1] == 0.0)  # blocked while a switches on
    loop = np.diag(resistance + np.array([r_off, 0.0]))
    rate = -np.linalg.solve(inductance, loop)
    exact = np.array([expm(rate * (t - run.t_off)) @ run.currents[k] for t in run.t[k:]])
    assert np.max(np.abs(run.currents[k:] - exact)) < 0.01 * run.currents[k, 0]
    assert np.all(run.currents[k:, 1] >= 0.0) and np.max(run.currents[k:, 1]) > 0.3


@pytest.mark.slow
def test_energy_balance_over_switch_on_and_off(dual_model):
    """Dual-coil valve (EN3A, eddy currents, saturation), small coil on for 50 ms, then freewheeling for 50 ms:
    ∫V·i dt = coil Joule + eddy Joule ∫∫σE²dV dt + stored field energy at the end (1 %).

    Measured: 1e-5 relative.
    """
    run = dual_model.step({"small": 12.0}, 0.05, switch_off=SwitchOff("diode"))
    e = run.energy
    assert e.eddy_joule > 0.05 * e.source  # the steel's losses are a real share
    assert abs(e.imbalance) < 0.01
    on = run.t <= run.t_off
    source_on = 12.0 * np.trapezoid(run.current("small")[on], run.t[on])
    assert e.source == pytest.approx(source_on, rel=1e-12)  # the freewheeling diode delivers nothing


# -- convergence -----------------------------------------------------------------------------------------
@pytest.mark.slow
def test_time_step_and_grid_convergence_of_the_small_coil_current(dual, dual_model):
    """t63 of the dual-coil valve's small-coil current (≈ 28 µs: the leakage inductance against the shorted
    aluminium spacer and steel skins). Halving every step: < 1 % change; halving every cell: < 6 %.

    Measured: +0.1 % (steps), +4.7 % (grid); a 4× grid adds +0.9 % more, i.e. second-order convergence.
    """
    def t63(model, steps, first):
        return model.step({"small": 12.0}, 2e-3, steps=steps, first_step=first).times["current.small"][0]

    base = t63(dual_model, 80, 1e-6)
    assert 1e-5 < base < 1e-4
    assert t63(dual_model, 160, 5e-7) == pytest.approx(base, rel=0.01)
    fine = eddy_current_model(dual, conductivity={},
                              settings=SolverSettings(grid=dual.settings.grid.refined(2), newton=dual.settings.newton))
    assert t63(fine, 80, 1e-6) == pytest.approx(base, rel=0.06)


@pytest.mark.slow
def test_same_step_sequence_gives_bit_identical_results(dual_model):
    a = dual_model.step({"small": 12.0}, 5e-3, steps=30)
    b = dual_model.step({"small": 12.0}, 5e-3, steps=30)
    assert np.array_equal(a.currents, b.currents) and np.array_equal(a.gap_h_active, b.gap_h_active)
    assert np.array_equal(a.field_dp, b.field_dp)


# -- the thesis' qualitative finding -------------------------------------------------------------------
@pytest.mark.slow
def test_dual_coil_valve_small_coil_current_is_fast_while_the_field_lags(dual_model):
    """12 V on the small coil (EN3A and aluminium σ from the library): the current covers 63 % within a few
    ms (thesis: ≈ 4 ms), while the gap field takes far longer: field t63 > 20 × current t63.
    The large coil's current rises much more slowly than the small coil's (thesis: ≈ 17 ms at 63 %).
    """
    small = dual_model.step({"small": 12.0}, 0.6, steps=150)
    t_current, t_field = small.times["current.small"][0], small.times["field"][0]
    assert t_current < 5e-3
    assert t_field > 20 * t_current
    assert small.times["pressure"][0] < t_field  # τy saturates: ΔP leads the mean field
    assert small.l_over_r["small"] == pytest.approx(0.0214, rel=0.02)  # the static estimate (README)
    large = dual_model.step({"large": 12.0}, 0.6, steps=150)
    assert large.times["current.large"][0] > 10 * t_current
    assert np.all(large.current("small") >= 0.0)  # the idle small coil's diode blocks the induced current


# -- outputs and errors --------------------------------------------------------------------------------
@pytest.mark.slow
def test_csv_and_plot(dual_model, tmp_path):
    run = dual_model.step({"small": 12.0}, 2e-3, steps=20)
    path = write_csv_table(tmp_path / "transient.csv", *run.table())
    with path.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:3] == ["t_s", "i_small_A", "i_large_A"] and len(rows) == len(run.t) + 1
    assert float(rows[-1][1]) == pytest.approx(run.current("small")[-1], rel=1e-9)
    from mrvalve.plots.transient import plot_transient

    for log_time in (False, True):
        png = plot_transient(run, tmp_path / f"transient_{log_time}.png", log_time=log_time)
        assert png.stat().st_size > 10_000
    response = transient_step_response(run)
    assert response.driven == ("small",) and np.array_equal(response.t, run.t)


def test_input_errors_name_the_problem(dual, dual_model):
    with pytest.raises(MrvalveError, match="no coil named 'tiny'"):
        dual_model.step({"tiny": 12.0}, 0.01)
    with pytest.raises(MrvalveError, match="both a voltage and a current"):
        dual_model.step({"small": 12.0}, 0.01, currents={"small": 0.1})
    with pytest.raises(MrvalveError, match="nothing steps"):
        dual_model.step({}, 0.01)
    with pytest.raises(MrvalveError, match="stranded"):
        eddy_current_model(dual, conductivity={"coil_small": 1e6})
    with pytest.raises(MrvalveError, match="no region named 'hub'"):
        eddy_current_model(dual, conductivity={"hub": 0.0})
    with pytest.raises(MrvalveError, match="switch_off.mode"):
        SwitchOff("crowbar")
