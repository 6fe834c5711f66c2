"""Absurd operating points warn (issue 12 §1.3): a wire current density no enamel survives, steel far past its
B–H data; once per coil and per steel material for each solve or table, and never for the shipped configs.

Also here: a coil region partly covered by a later region is driven over what is left of it, by the
built-in solver, the `solve` report and the FEMM model alike (issue 12 §1.1).
"""

from __future__ import annotations

import copy
import warnings

import numpy as np
import pytest
import shipped
import yaml
from typer.testing import CliRunner

from mrvalve.base.errors import MrvalveWarning
from mrvalve.base.units import MM2
from mrvalve.cli import app
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.design.solve import point_solver, solve_design
from mrvalve.magnetics.fd import prepare
from mrvalve.magnetics.femm import build_problem
from mrvalve.magnetics.operating_point import FLUX_MARGIN, WIRE_J_LIMIT, steel_flux_doubt, wire_current_doubt
from mrvalve.magnetics.report import summary
from mrvalve.magnetics.solution import PartSaturation
from mrvalve.tables.build import build_table

# A pot core (as tests/io/test_config_errors.py's): steel post, fluid gap, steel sleeve, shell and plates.
POT = {
    "name": "pot",
    "geometry": {
        "regions": [
            {"name": "post", "material": "en3a", "rect": [0, 5, -10, 10]},
            {"name": "gap", "material": "mrf_132dg", "rect": [5, 5.5, -10, 10]},
            {"name": "sleeve", "material": "en3a", "rect": [5.5, 7, -10, 10]},
            {"name": "shell", "material": "en3a", "rect": [12, 14, -10, 10]},
            {"name": "top", "material": "en3a", "rect": [7, 12, 6, 10]},
            {"name": "bottom", "material": "en3a", "rect": [7, 12, -10, -6]},
            {"name": "winding", "material": "copper", "rect": [7, 12, -6, 6]},
        ],
        "background": "air",
        "box": [40, -40, 40],
    },
    "coils": [{"name": "main", "region": "winding", "turns": 150,
               "wire": {"diameter_mm": 0.315, "insulation": "grade1"}, "fill": 0.75, "current": 0.5}],
    "probes": [{"name": "gap", "r": 5.25, "z": [-10, 10]}],
}
SHIPPED = sorted([*shipped.CONFIGS.glob("*.yaml"), *shipped.CONFIGS.glob("sweeps/*.yaml"),
                  *shipped.CONFIGS.glob("optimise/*.yaml")])


def pot(current: float = 0.5, insert: bool = False):
    cfg = copy.deepcopy(POT)
    cfg["coils"][0]["current"] = current
    if insert:  # steel over the outer half of the winding: 30 of its 60 mm² are left, r = 7 … 9.5 mm
        cfg["geometry"]["regions"].append({"name": "insert", "material": "en3a", "rect": [9.5, 12, -6, 6]})
    return design_from_dict(cfg)


def recorded(run) -> list[str]:
    """The MrvalveWarning messages `run()` raises (every one, not Python's once-per-place)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run()
    return [str(w.message) for w in caught if issubclass(w.category, MrvalveWarning)]


# -- the rules ------------------------------------------------------------------------------------------
def test_wire_current_density_limit():
    coil = pot().geometry.coils[0]
    at_limit = WIRE_J_LIMIT * coil.wire.copper_area
    assert WIRE_J_LIMIT * MM2 == 100.0
    assert wire_current_doubt(coil, at_limit) is None and wire_current_doubt(coil, -at_limit) is None
    message = wire_current_doubt(coil, -1.01 * at_limit)
    assert message.startswith("coil 'main': ") and "101 A/mm²" in message and "beyond the 100 A/mm²" in message


def test_steel_flux_limit():
    en3a = pot().materials["en3a"]
    h_last, b_last = en3a.bh_points[-1]

    def part(b_peak):
        return PartSaturation("core", "en3a", b_peak, 1.0, 1.0, 0.0, 1.0, 1.0, 1.5, 1.0, "saturated")

    assert steel_flux_doubt(part(b_last + FLUX_MARGIN), en3a) is None
    message = steel_flux_doubt(part(b_last + FLUX_MARGIN + 0.01), en3a)
    assert message.startswith("steel 'en3a' (part 'core'): peak |B| = 3.44 T")
    assert f"last point ({h_last:g} A/m, {b_last:g} T)" in message
    assert steel_flux_doubt(part(100.0), pot().materials["aluminium"]) is None  # no curve, no last point


# -- where they fire ---------------------------------------------------------------------------------------
def test_absurd_current_warns_once_per_coil_and_material():
    design = pot(current=1e6)  # issue 12: J = 3e7 A/mm², B = 8000 T, P = 1e13 W, exit 0
    messages = recorded(lambda: solve_design(design))
    assert len(messages) == 2, messages  # one for the coil, one for en3a (in five parts)
    coil, steel = sorted(messages)
    assert coil.startswith("<dict>: coil 'main': 1e+06 A gives a current density of 1.283e+07 A/mm²")
    assert steel.startswith("<dict>: steel 'en3a' (part ") and "far beyond the B–H curve's last point" in steel


def test_a_checked_table_warns_once_per_coil_and_material_not_per_point():
    design = pot()
    axes = (np.array([0.0, 0.5, 1e5, 1e6]),)
    messages = recorded(lambda: build_table(design, point_solver(design, check=True), axes))
    assert sorted(m.split(": ")[1].split(" (")[0] for m in messages) == ["coil 'main'", "steel 'en3a'"]
    assert "100000 A gives" in next(m for m in messages if "coil 'main'" in m)  # the first doubtful point


def test_a_table_grid_is_not_an_operating_point_and_stays_quiet():
    """Reverse reach and headroom put table corners beyond any operating current: no warning by default."""
    design = pot()
    assert recorded(lambda: build_table(design, point_solver(design), (np.array([0.0, 0.5, 1e5]),))) == []


def test_normal_current_is_quiet():
    assert recorded(lambda: solve_design(pot())) == []


def test_cli_solve_prints_the_warnings_and_succeeds(tmp_path):
    path = tmp_path / "pot.yaml"
    path.write_text(yaml.safe_dump(POT), encoding="utf-8")
    result = CliRunner().invoke(app, ["solve", str(path), "--current", "main=1e6"])
    assert result.exit_code == 0
    lines = result.stderr.splitlines()
    assert len(lines) == 2 and all(ln.startswith(f"warning: {path}: ") for ln in lines), lines


@pytest.mark.parametrize("config", SHIPPED, ids=lambda p: p.relative_to(shipped.CONFIGS).as_posix())
def test_shipped_configs_at_their_currents_are_quiet(config):
    messages = recorded(lambda: solve_design(load_design(config)))
    assert messages == []


def test_sweep_and_optimiser_designs_stay_below_the_current_density_limit():
    """The coils the shipped sweep and optimiser try, at 12 V, are far below the limit (no warning per design)."""
    sweep = yaml.safe_load((shipped.CONFIGS / "sweeps" / "dual_coil_gap_turns.yaml").read_text())
    sweep["coils"][0]["turns"] = 100  # the sweep's fewest turns
    optimise = yaml.safe_load((shipped.CONFIGS / "optimise" / "dual_coil_thesis.yaml").read_text())
    for coil in optimise["coils"]:
        coil["turns"] = 50  # the optimiser's fewest turns: the highest current density at a fixed voltage
    for raw in (sweep, optimise):
        for coil in design_from_dict(raw).geometry.coils:
            assert wire_current_doubt(coil, coil.operating_current) is None
            assert coil.operating_current / coil.wire.copper_area < 0.8 * WIRE_J_LIMIT


# -- a partly covered coil is driven over what is left ---------------------------------------------------------
def test_fd_drives_a_partly_covered_coil_over_what_is_left():
    design = pot(insert=True)
    geo = design.geometry
    model = prepare(geo, design.materials, design.settings)
    k = [r.name for r in geo.regions].index("winding")
    cells = model.region_index == k
    dr, dz = np.diff(model.grid.r), np.diff(model.grid.z)
    area = float(np.sum(np.outer(dz, dr)[cells]))  # the cells that carry J = N·I / area
    assert area == pytest.approx(30e-6, rel=1e-9)
    assert np.all(np.meshgrid(model.grid.r_centres, model.grid.z_centres)[0][cells] < 9.5e-3)
    figures = summary(geo, solve_design(design))["coils"]["main"]
    assert figures["current_density_winding_A_mm2"] == pytest.approx(150 * 0.5 / 30)


def test_femm_drives_a_partly_covered_coil_over_what_is_left():
    design = pot(insert=True)
    problem = build_problem(design.geometry, design.materials, [0.5])
    winding = [lb for lb in problem.labels if lb.circuit == "main"]
    assert sum(lb.turns for lb in winding) == 150
    assert all(7.0 < lb.r < 9.5 for lb in winding)  # mm: the labels sit in what the insert leaves
