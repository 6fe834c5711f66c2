"""The built-in solver against closed-form magnetostatics (tolerances in each test)."""

from __future__ import annotations

import numpy as np
import pytest
import shipped

from mrvalve.design.parser import design_from_dict
from mrvalve.design.solve import solve_design
from mrvalve.magnetics.fd import prepare
from mrvalve.magnetics.fields import b_at
from mrvalve.materials.library import MU0


def _explicit(regions, coils, probes, box, materials=None, solver=None):
    raw = {
        "name": "case",
        "geometry": {"regions": regions, "background": "air", "box": box},
        "coils": coils,
        "probes": probes,
    }
    if materials:
        raw["materials"] = materials
    if solver:
        raw["solver"] = solver
    return design_from_dict(raw)


@pytest.mark.filterwarnings("ignore::mrvalve.base.errors.MrvalveWarning")  # 127 A/mm² in 0.1 mm wire: linear check
def test_long_solenoid_matches_mu0_n_i_over_l():
    """Thick solenoid, 400 mm long, 10–11 mm radius: B inside vs μ0NI/l and the exact finite-length form (1 %)."""
    a, b, length, turns, amps = 10e-3, 11e-3, 0.4, 1000, 1.0
    design = _explicit(
        [{"name": "winding", "material": "copper", "rect": [10, 11, -200, 200]}],
        [{"name": "c", "region": "winding", "turns": turns, "wire": {"diameter_mm": 0.1}, "current": amps}],
        [{"name": "inside", "r": 5, "z": [-10, 10]}],
        [1000, -1500, 1500],
        solver={"h_max": 2.0, "h_far": 50, "min_cells": 2, "growth": 1.3},
    )
    sol = solve_design(design)
    bz = sol.probe("inside").bz
    long_formula = MU0 * turns * amps / length
    j = turns * amps / ((b - a) * length)
    half = length / 2
    exact_centre = MU0 * j * half * np.log((b + np.hypot(b, half)) / (a + np.hypot(a, half)))
    assert np.mean(bz) == pytest.approx(long_formula, rel=0.01)
    assert np.mean(bz) == pytest.approx(exact_centre, rel=0.01)
    assert np.std(bz) / np.mean(bz) < 1e-3  # uniform inside


def test_current_loop_axis_field():
    """A 20 mm loop of small cross-section: B_z on the axis up to 1.5 radii away within 1 %."""
    radius = 20e-3
    design = _explicit(
        [{"name": "loop", "material": "copper", "rect": [19.75, 20.25, -0.25, 0.25]}],
        [{"name": "c", "region": "loop", "turns": 1, "wire": {"diameter_mm": 0.2}, "current": 1.0}],
        [{"name": "axis", "r": 0, "z": [0, 30]}],
        [1200, -1200, 1200],
        solver={"h_max": 0.5, "h_far": 50, "min_cells": 4, "growth": 1.2},
    )
    probe = solve_design(design).probe("axis")
    exact = MU0 * radius**2 / (2 * (radius**2 + probe.z**2) ** 1.5)
    assert np.max(np.abs(probe.bz / exact - 1)) < 0.01


def _pot_core(mu_r: float, amps: float = 1.0):
    raw = {
        "name": "pot",
        "materials": {"ideal_steel": {"mu_r": mu_r, "kind": "steel"}, "gap_fluid": {"mu_r": 1.0, "kind": "fluid"}},
        "geometry": {
            "template": "annular_housing_coil",
            "core_radius": 10, "gap": 0.5, "pole_length": 20, "spacer_length": 10,
            "spacer_thickness": 1, "window_depth": 8, "housing_thickness": 6,
            "materials": {"core": "ideal_steel", "poles": "ideal_steel", "housing": "ideal_steel",
                          "spacer": "air", "fluid": "gap_fluid"},
        },
        "coils": [{"name": "c", "turns": 200, "wire": {"diameter_mm": 0.3}, "current": amps}],
    }
    return design_from_dict(raw)


def test_pot_core_gap_field_tends_to_ni_over_2g():
    """High-μ pot core: mid-pole H across the annular gap → NI/(2·r·ln(1+g/rc)) ≈ NI/(2g) (1 %)."""
    design = _pot_core(1e6)
    sol = solve_design(design)
    probe = sol.probe("gap")
    seg = probe.segments[1]
    centre = 0.5 * (seg.z0 + seg.z1)
    h_centre = float(np.interp(centre, probe.z, probe.h))
    rc, g, ni = 10e-3, 0.5e-3, 200 * 1.0
    r_probe = rc + g / 2
    exact = ni / (2 * r_probe * np.log((rc + g) / rc))
    assert h_centre == pytest.approx(exact, rel=0.01)
    assert h_centre == pytest.approx(ni / (2 * g), rel=0.02)  # the thin-gap form
    # a finite permeability drops part of the MMF in the steel: less gap field
    h_soft = float(np.interp(centre, *(lambda p: (p.z, p.h))(solve_design(_pot_core(300)).probe("gap"))))
    assert h_soft < 0.98 * h_centre


def test_linear_limit_of_a_nonlinear_material():
    """A B–H table on a straight line reproduces the linear material exactly; a real curve at
    small current approaches its initial permeability (1 %)."""
    mu_r = 800.0
    h = np.linspace(0, 2.4 / (MU0 * mu_r), 7)
    straight = [[float(x), float(MU0 * mu_r * x)] for x in h]
    lin = _pot_core_material({"mu_r": mu_r, "kind": "steel"}, 0.5)
    tab = _pot_core_material({"bh": straight}, 0.5)
    assert tab.flux_linkage[0] == pytest.approx(lin.flux_linkage[0], rel=1e-6)
    assert tab.probe("gap").mean_h == pytest.approx(lin.probe("gap").mean_h, rel=1e-6)

    from mrvalve.materials.library import load_library

    steel = load_library()["steel_1018"]
    mu_initial = 1.0 / (MU0 * float(steel.reluctivity(np.array([0.0]))[0][0]))
    small = 1e-3
    nonlinear = _pot_core_material({"like": "steel_1018"}, small)
    linear = _pot_core_material({"mu_r": mu_initial, "kind": "steel"}, small)
    assert nonlinear.flux_linkage[0] == pytest.approx(linear.flux_linkage[0], rel=0.01)


def _pot_core_material(spec: dict, amps: float):
    design = _pot_core(1.0, amps)
    raw = dict(design.raw)
    raw["materials"] = dict(raw["materials"], ideal_steel=spec)
    return solve_design(design_from_dict(raw))


def _linear_two_coil() -> dict:
    """A two-coil valve of linear steel (μr 1000) and fluid (μr 5)."""
    return {
        "name": "lin",
        "materials": {"lin_steel": {"mu_r": 1000, "kind": "steel"}, "lin_fluid": {"mu_r": 5, "kind": "fluid"}},
        "geometry": {
            "template": "annular_housing_coil",
            "core_radius": 20, "gap": 0.6, "pole_length": 14, "spacer_length": 16,
            "window_depth": 7, "housing_thickness": 10,
            "materials": {"core": "lin_steel", "poles": "lin_steel", "housing": "lin_steel", "fluid": "lin_fluid"},
        },
        "coils": [
            {"name": "a", "turns": 200, "wire": {"diameter_mm": 0.2}, "current": 0.6},
            {"name": "b", "turns": 350, "wire": {"diameter_mm": 0.4}, "current": -0.4},
        ],
    }


def test_linear_energy_equals_half_sum_lambda_i():
    """Linear two-coil valve: ½ΣλI equals ∫B²/(2μ)dV by an independent 3×3 Gauss quadrature of B (0.5 %)."""
    design = design_from_dict(_linear_two_coil())
    model = prepare(design.geometry, design.materials, design.settings)
    sol = model.solve([0.6, -0.4])
    half_sum = 0.5 * float(np.dot(sol.flux_linkage, sol.currents))
    assert sol.energy == pytest.approx(half_sum, rel=1e-9)  # the discrete identity

    grid = model.grid
    x, w = np.polynomial.legendre.leggauss(3)
    nu_cell = np.array([m.reluctivity(np.zeros(1))[0][0] for m in model.cells.materials])[model.cells.index]
    r0, r1 = grid.r[:-1], grid.r[1:]
    z0, z1 = grid.z[:-1], grid.z[1:]
    total = 0.0
    for xi, wi in zip(x, w, strict=True):
        for yj, wj in zip(x, w, strict=True):
            rr = (0.5 * (r0 + r1) + 0.5 * (r1 - r0) * xi)[None, :]
            zz = (0.5 * (z0 + z1) + 0.5 * (z1 - z0) * yj)[:, None]
            rr, zz = np.broadcast_arrays(rr, zz)
            br, bz = b_at(grid, sol.field.psi, rr.ravel(), zz.ravel())
            jac = (0.25 * np.outer(z1 - z0, r1 - r0)).ravel() * 2 * np.pi * rr.ravel()
            total += wi * wj * float(np.sum(0.5 * nu_cell * (br**2 + bz**2) * jac))
    assert total == pytest.approx(half_sum, rel=0.005)
    # reciprocity of the mutual inductance
    ld = sol.inductance_incremental
    assert ld[0, 1] == pytest.approx(ld[1, 0], rel=1e-6)


def test_incremental_inductance_matches_finite_difference():
    """dλ/dI from the converged Jacobian equals a central difference of λ(I) on a saturated valve (0.5 %)."""
    from mrvalve.design.parser import load_design

    design = load_design(str(shipped.CONFIGS / "original_single_coil.yaml"))
    model = prepare(design.geometry, design.materials, design.settings)
    i0, di = 1.5, 0.01
    sol = model.solve([i0])
    lam_hi = model.solve([i0 + di]).flux_linkage[0]
    lam_lo = model.solve([i0 - di]).flux_linkage[0]
    fd = (lam_hi - lam_lo) / (2 * di)
    assert sol.inductance_incremental[0, 0] == pytest.approx(fd, rel=0.005)


def test_fe_linear_energy_equals_half_sum_lambda_i():
    """fe on the linear two-coil valve: ½ΣλI equals the solver's energy (the discrete identity) and
    ∫B²/(2μ)dV integrated independently with the 6-point degree-4 rule on every triangle (0.1 %)."""
    from mrvalve.magnetics.fe import prepare_fe
    from mrvalve.magnetics.p2 import _LOAD_L, _LOAD_W, field_operators

    design = design_from_dict(_linear_two_coil())
    model = prepare_fe(design.geometry, design.materials, design.settings)
    sol = model.solve([0.6, -0.4])
    half_sum = 0.5 * float(np.dot(sol.flux_linkage, sol.currents))
    assert sol.energy == pytest.approx(half_sum, rel=1e-7)
    nt = len(model.mesh.triangles)
    element = np.repeat(np.arange(nt), len(_LOAD_W))
    lam = np.tile(_LOAD_L, (nt, 1))
    op_r, op_z = field_operators(model.system.p2, element, lam)
    a = sol.field.a
    b2 = (op_r @ a) ** 2 + (op_z @ a) ** 2
    corners = model.mesh.vertices[model.mesh.triangles[element]]
    r = np.einsum("mk,mk->m", lam, corners[..., 0])
    nu = np.array([m.reluctivity(np.zeros(1))[0][0] for m in model.materials])[model.material_index[element]]
    dv = 2 * np.pi * r * np.repeat(model.mesh.areas, len(_LOAD_W)) * np.tile(_LOAD_W, nt)
    assert float(np.sum(0.5 * nu * b2 * dv)) == pytest.approx(half_sum, rel=1e-3)
    ld = sol.inductance_incremental
    assert ld[0, 1] == pytest.approx(ld[1, 0], rel=1e-6)


def test_fe_incremental_inductance_matches_finite_difference():
    """fe: dλ/dI from the converged Jacobian equals a central difference of λ(I) on the saturated valve (0.5 %)."""
    from mrvalve.design.parser import load_design
    from mrvalve.magnetics.fe import prepare_fe

    design = load_design(str(shipped.CONFIGS / "original_single_coil.yaml"))
    model = prepare_fe(design.geometry, design.materials, design.settings)
    i0, di = 1.5, 0.01
    sol = model.solve([i0])
    lam_hi = model.solve([i0 + di]).flux_linkage[0]
    lam_lo = model.solve([i0 - di]).flux_linkage[0]
    assert sol.inductance_incremental[0, 0] == pytest.approx((lam_hi - lam_lo) / (2 * di), rel=0.005)
