"""The templates' pole_fillet and pole_chamfer: at 0 every template builds the sharp geometry it built before
they existed (coordinates compared with a snapshot, `sharp_templates.json`, taken before); rounded poles keep
their areas' closed forms, their active segments and a small grid, and solve; mistakes name the parameter."""

from __future__ import annotations

import copy
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import shapely
import shipped
import yaml

from mrvalve.base.errors import ConfigError
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.design.solve import solve_design
from mrvalve.geometry.outline import ARC_SAGITTA

SNAPSHOT = json.loads((Path(__file__).parent / "sharp_templates.json").read_text(encoding="utf-8"))
CORE_COIL = {  # the snapshot's annular_core_coil_2_stages
    "name": "cc",
    "geometry": {"template": "annular_core_coil", "core_radius": 10, "gap": 1, "pole_length": 5,
                 "groove_width": 6, "groove_depth": 3, "housing_thickness": 6, "stages": 2},
    "coils": [{"name": "main", "turns": 100, "wire": {"diameter_mm": 0.315}, "current": 0.5}],
}
MM2 = 1e-6


def dual(**geometry) -> dict:
    raw = yaml.safe_load(shipped.DUAL.read_text(encoding="utf-8"))
    raw["geometry"].update(geometry)
    return raw


def core_coil(**geometry) -> dict:
    raw = copy.deepcopy(CORE_COIL)
    raw["geometry"].update(geometry)
    return raw


def sharp_designs():
    for name in SNAPSHOT:
        if name.startswith("annular_core_coil"):
            yield name, lambda **g: design_from_dict(core_coil(**g))
        else:
            path = shipped.ROOT / name
            yield name, lambda path=path, **g: design_from_dict(
                {**yaml.safe_load(path.read_text(encoding="utf-8")),
                 "geometry": {**yaml.safe_load(path.read_text(encoding="utf-8"))["geometry"], **g}}, str(path))


@pytest.mark.parametrize(("name", "build"), list(sharp_designs()), ids=[n for n, _ in sharp_designs()])
@pytest.mark.parametrize("given", [{}, {"pole_fillet": 0, "pole_chamfer": 0}])
def test_templates_at_zero_build_the_sharp_geometry(name, build, given):
    """Bit for bit: each region's coordinates, the grid's breakpoints and the active segments."""
    geometry = build(**given).geometry
    want = SNAPSHOT[name]
    assert [(r.name, r.material) for r in geometry.regions] == [(r["name"], r["material"]) for r in want["regions"]]
    for region, ref in zip(geometry.regions, want["regions"], strict=True):
        assert np.array_equal(shapely.get_coordinates(region.polygon), np.array(ref["coords"])), region.name
        assert not region.arc_vertices
    rs, zs = geometry.breakpoints()
    assert np.array_equal(rs, want["breakpoints_r"]) and np.array_equal(zs, want["breakpoints_z"])
    assert [list(map(list, p.active)) for p in geometry.probes] == want["active"]


def test_load_design_of_the_shipped_config_is_unchanged(dual_design):
    ref = SNAPSHOT["configs/dual_coil_051.yaml"]["regions"]
    for region, want in zip(dual_design.geometry.regions, ref, strict=True):
        assert np.array_equal(shapely.get_coordinates(region.polygon), np.array(want["coords"]))


def polyline_slack(radius: float, corners: int) -> float:
    """Area (m²) the corners' polylines may lose against exact quarter circles."""
    return corners * 2 / 3 * ARC_SAGITTA * math.pi / 2 * radius


def test_pole_fillet_rounds_the_four_gap_corners_and_solves(dual_design):
    """pole_fillet: 0.3 takes (1 − π/4)ρ² from each of the poles' four corners at the gap and gives it to the
    fluid; the active segments stay, the grid gains the tangent points only; the fd solver solves it."""
    rho = 0.3e-3
    design = design_from_dict(dual(pole_fillet=0.3))
    sharp, rounded = dual_design.geometry, design.geometry
    corner = (1 - math.pi / 4) * rho**2
    for name in ("pole_lower", "pole_upper"):
        lost = sharp.region(name).area - rounded.region(name).area
        assert 2 * corner <= lost <= 2 * corner + polyline_slack(rho, 2)
        assert rounded.region(name).arc_vertices
    gained = rounded.region("gap").area - sharp.region("gap").area
    assert gained == pytest.approx(
        sum(sharp.region(n).area - rounded.region(n).area for n in ("pole_lower", "pole_upper")), rel=1e-9)
    assert rounded.probes[0].active == sharp.probes[0].active
    rs0, zs0 = sharp.breakpoints()
    rs, zs = rounded.breakpoints()
    assert len(rs) == len(rs0) + 1 and len(zs) == len(zs0) + 4  # bore + ρ; ±(spacer/2 + ρ), ±(half − ρ)
    solution = solve_design(design, backend="fd")
    reference = solve_design(dual_design, backend="fd")
    h, h0 = solution.probe("gap").mean_h, reference.probe("gap").mean_h
    assert np.isfinite(h) and abs(h / h0 - 1) < 0.05


def test_pole_chamfer_on_the_core_coil_template():
    """annular_core_coil: the core's corners at the grooves and at its ends lose C²/2 each, to the fluid; the
    grooves (coil windows) keep their area."""
    c = 0.5e-3
    sharp = design_from_dict(core_coil()).geometry
    cut = design_from_dict(core_coil(pole_chamfer=0.5)).geometry
    corners = 2 + 2 * 2
    # the sharp core is drawn whole, the grooves over it; the rounded one is cut around them
    grooves = sum(sharp.region(f"groove_{k}").area for k in (1, 2))
    assert cut.region("core").area == pytest.approx(sharp.region("core").area - grooves - corners * c * c / 2,
                                                    rel=1e-12)
    assert cut.region("gap").area == pytest.approx(sharp.region("gap").area + corners * c * c / 2, rel=1e-12)
    assert [cut.region(f"groove_{k}").area for k in (1, 2)] == [sharp.region(f"groove_{k}").area for k in (1, 2)]
    assert cut.probes[0].active == sharp.probes[0].active
    assert cut.coils[0].resistance == sharp.coils[0].resistance


def write(tmp_path: Path, cfg: dict) -> Path:
    path = tmp_path / "valve.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None, width=1000), encoding="utf-8")
    return path


def error_at(tmp_path: Path, cfg: dict, key: str, *phrases: str) -> ConfigError:
    """load_design fails at geometry.`key`, on the line that sets it, with each phrase in the message."""
    path = write(tmp_path, cfg)
    with pytest.raises(ConfigError) as info:
        load_design(path)
    exc = info.value
    lines = [i for i, ln in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
             if re.search(rf"\b{key}: ", ln)]
    assert (exc.key, exc.where) == (f"geometry.{key}", f"{path}:{lines[0]}"), str(exc)
    assert not re.search(r"[.!?]\s+[A-Z]", exc.message), str(exc)
    for phrase in phrases:
        assert phrase in exc.message, str(exc)
    return exc


@pytest.mark.parametrize(
    ("cfg", "key", "phrases"),
    [
        (dual(pole_fillet=9), "pole_fillet",
         ("pole_fillet 9 mm is too large for pole_lower", "edge (27.52, -25)→(27.52, -9) (16 mm)",
          "the largest that fits is 8 mm")),
        (dual(pole_chamfer=8.5), "pole_chamfer", ("pole_chamfer 8.5 mm is too large", "the largest that fits is 8 mm")),
        # a window taller than the spacer leaves the poles a sleeve of spacer_thickness (1.5 mm) at the gap
        (dual(pole_fillet=2, window_height=22), "pole_fillet",
         ("runs past the end of edge (27.52, -9)→(29.02, -9)", "the largest that fits is 1.5 mm")),
        (core_coil(pole_fillet=2.6), "pole_fillet", ("too large for core", "the largest that fits is 2.5 mm")),
        (dual(pole_fillet=0.3, pole_chamfer=0.2), "pole_chamfer", ("conflicts with pole_fillet (0.3 mm)",)),
        (dual(pole_fillet=-0.3), "pole_fillet", ("must be >= 0 (mm), got -0.3",)),
    ],
)
def test_pole_rounding_errors_name_the_parameter(tmp_path, cfg, key, phrases):
    error_at(tmp_path, cfg, key, *phrases)
