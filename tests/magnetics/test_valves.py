"""The shipped valves: grid convergence, determinism, and the thesis' published trends."""

from __future__ import annotations

import numpy as np
import pytest
import shipped

from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.design.solve import solve_design
from mrvalve.magnetics.fd import prepare
from mrvalve.magnetics.settings import SolverSettings

DUAL = str(shipped.CONFIGS / "dual_coil_051.yaml")
ORIGINAL = str(shipped.CONFIGS / "original_single_coil.yaml")


@pytest.fixture(scope="module")
def dual(dual_design):
    return dual_design


def _solve(design, currents, grid=None):
    settings = design.settings if grid is None else SolverSettings(grid=grid, newton=design.settings.newton)
    return prepare(design.geometry, design.materials, settings).solve(currents)


@pytest.mark.slow  # 1-7 s: in the slow tier, so the edit loop stays under 2.5 min
def test_halving_the_cells_changes_the_gap_field_by_under_one_percent(dual):
    currents = [c.steady_current for c in dual.geometry.coils]
    base = _solve(dual, currents)
    fine = _solve(dual, currents, dual.settings.grid.refined(2))
    assert fine.solver.unknowns > 3.5 * base.solver.unknowns
    gb, gf = base.probe("gap"), fine.probe("gap")
    assert abs(gf.mean_h / gb.mean_h - 1) < 0.01
    for sb, sf in zip(gb.segments, gf.segments, strict=True):
        assert abs(sf.mean_h / sb.mean_h - 1) < 0.01
    assert np.allclose(fine.flux_linkage, base.flux_linkage, rtol=0.01)


def test_same_config_gives_bit_identical_results(dual):
    a = solve_design(dual)
    b = solve_design(load_design(DUAL))
    assert np.array_equal(a.probe("gap").h, b.probe("gap").h)
    assert np.array_equal(a.flux_linkage, b.flux_linkage)
    assert np.array_equal(a.inductance_incremental, b.inductance_incremental)


def test_original_valve_follows_table_3_3():
    """Thesis Table 3.3: R = 6.3 Ω measured (FEMM 6.13 Ω); secant L falls from 1.44 H (1.095 A) to
    0.83 H (2.213 A) as the core saturates; FEMM L/R 234.7 and 134.7 ms. The reconstruction keeps R
    within 2 % and each L/R within 20 % of FEMM's; the fall of L with current within 10 % of the thesis'."""
    design = load_design(ORIGINAL)
    coil = design.geometry.coils[0]
    assert coil.resistance == pytest.approx(6.3, rel=0.02)
    model = prepare(design.geometry, design.materials, design.settings)
    low, high = model.solve([1.095]), model.solve([2.213])
    l_low, l_high = low.inductance_secant[0], high.inductance_secant[0]
    assert l_high < l_low
    assert l_high / l_low == pytest.approx(0.8261 / 1.4394, rel=0.10)
    assert l_low / coil.resistance == pytest.approx(0.23468, rel=0.20)
    assert l_high / coil.resistance == pytest.approx(0.1347, rel=0.20)
    # the incremental inductance is far below the secant one in saturation
    assert high.inductance_incremental[0, 0] < 0.5 * l_high
    core = next(s for s in high.saturation if s.region == "core")
    assert core.state == "saturated"


def test_dual_coil_valve_thesis_findings(dual):
    """§4.2: the small coil alone gives well under half of the both-coils field, its L/R stays near
    the thesis' 23–26 ms, and the large coil's L/R is several times longer."""
    small, large = dual.geometry.coils
    model = prepare(dual.geometry, dual.materials, dual.settings)
    s_only = model.solve([small.steady_current, 0.0])
    both = model.solve([small.steady_current, large.steady_current])
    l_only = model.solve([0.0, large.steady_current])
    h_small = np.mean([s.mean_h for s in s_only.probe("gap").segments])
    h_both = np.mean([s.mean_h for s in both.probe("gap").segments])
    assert h_small < 0.5 * h_both
    tau_small = s_only.inductance_secant[0] / small.resistance
    tau_large = l_only.inductance_secant[1] / large.resistance
    assert 0.015 < tau_small < 0.03
    assert tau_large > 2.5 * tau_small


def _slanted_pole_design(h_max: float) -> object:
    """A pot core whose upper pole tapers at 45° from the gap outwards (a polygon edge)."""
    raw = {
        "name": "slanted",
        "geometry": {
            "regions": [
                {"name": "core", "material": "steel_1018", "rect": [0, 10, -15, 15]},
                {"name": "gap", "material": "mrf_132dg", "rect": [10, 10.5, -15, 15]},
                {"name": "pole_lower", "material": "steel_1018", "rect": [10.5, 24, -15, -5]},
                {"name": "pole_upper", "material": "steel_1018",
                 "polygon": [[14.5, 5], [24, 5], [24, 15], [10.5, 15], [10.5, 9]]},
                {"name": "wall", "material": "steel_1018", "rect": [20, 24, -5, 5]},
                {"name": "winding", "material": "copper", "rect": [12, 19, -4.5, 4.5]},
            ],
            "background": "air",
            "box": [80, -80, 80],
        },
        "coils": [{"name": "c", "region": "winding", "turns": 300, "wire": {"diameter_mm": 0.3}, "current": 1.5}],
        "probes": [{"name": "gap", "r": 10.25, "z": [-15, 15]}],
        "solver": {"h_max": h_max},
    }
    return design_from_dict(raw)


@pytest.mark.slow  # 5-25 s: in the slow tier, so the edit loop stays short
def test_slanted_pole_converges_under_staircase_sampling():
    """Cells take the material at their centre, so a 45° edge becomes a staircase; the gap field
    and flux linkage still converge: the default grid is within 1.5 % of a 4× finer one (0.9 % and
    0.3 % when written), and halving the cells brings it closer."""
    results = {h: solve_design(_slanted_pole_design(h)) for h in (1.0, 0.5, 0.25)}
    upper = {h: r.probe("gap").segments[-1].mean_h for h, r in results.items()}
    lam = {h: r.flux_linkage[0] for h, r in results.items()}
    assert abs(upper[1.0] / upper[0.25] - 1) < 0.015
    assert abs(lam[1.0] / lam[0.25] - 1) < 0.015
    assert abs(upper[0.5] / upper[0.25] - 1) <= abs(upper[1.0] / upper[0.25] - 1) + 1e-4
