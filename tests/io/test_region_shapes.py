"""Explicit regions with arcs, fillets and chamfers: `{at: [r, z], fillet: R}`, `{at: [r, z], chamfer: C}`,
`{arc_to: [r, z], radius: R}` in a polygon and `fillet: R` beside rect: or polygon:, and each mistake's
ConfigError at its file, line and key.

Configs are written to `tmp_path` from a small explicit-region pot core; the expected line is found in the
written text by a pattern of the offending key.
"""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path

import pytest
import yaml
from pot import POT

from mrvalve.base.errors import ConfigError
from mrvalve.design.parser import load_design
from mrvalve.geometry.outline import ARC_SAGITTA

MM2 = 1e-6



def pot(**top) -> dict:
    cfg = copy.deepcopy(POT)
    cfg["geometry"]["regions"][4].update(top)
    return cfg


def write(tmp_path: Path, cfg: dict) -> Path:
    """Leaf lists and mappings in flow style, so each key of a vertex mapping has its own line."""
    path = tmp_path / "valve.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None, width=1000), encoding="utf-8")
    return path


def failing(tmp_path: Path, cfg: dict, key: str, pattern: str | tuple[str, int], *phrases: str) -> ConfigError:
    """The config fails with one sentence at `key`, on the one line matching `pattern` (or its n-th match)."""
    path = write(tmp_path, cfg)
    with pytest.raises(ConfigError) as info:
        load_design(path)
    exc = info.value
    pattern, nth = (pattern, None) if isinstance(pattern, str) else pattern
    lines = [i for i, ln in enumerate(path.read_text(encoding="utf-8").splitlines(), 1) if re.search(pattern, ln)]
    assert nth is not None or len(lines) == 1, f"{pattern!r} matches lines {lines}"
    where = f"{path}:{lines[0 if nth is None else nth]}"
    assert (exc.key, exc.where) == (key, where), str(exc)
    assert str(exc).startswith(f"{where}: {key}: ")
    assert "\n" not in str(exc) and not re.search(r"[.!?]\s+[A-Z]", exc.message), str(exc)
    for phrase in phrases:
        assert phrase in str(exc), str(exc)
    return exc


def top_area(tmp_path: Path, **top) -> float:
    return load_design(write(tmp_path, pot(**top))).geometry.region("top").area / MM2


# -- the syntax ----------------------------------------------------------------------------------------
def test_vertex_fillet_and_chamfer_areas(tmp_path):
    """The 5 × 4 mm plate with one corner rounded (R = 1: −(1 − π/4)) and one chamfered (C = 0.5: −C²/2)."""
    polygon = [[7, 6], {"at": [12, 6], "fillet": 1}, {"at": [12, 10], "chamfer": 0.5}, [7, 10]]
    area = top_area(tmp_path, polygon=polygon)
    exact = 20 - (1 - math.pi / 4) - 0.125
    assert 0 <= exact - area <= 2 / 3 * ARC_SAGITTA / 1e-3 * (math.pi / 2 * 1)


@pytest.mark.parametrize("shape", [{"rect": [7, 12, 6, 10]}, {"polygon": [[7, 6], [12, 6], [12, 10], [7, 10]]}])
def test_region_fillet_rounds_every_corner(tmp_path, shape):
    """`fillet: R` beside rect: or polygon: gives w·h − (4 − π)R²; a vertex's own fillet: 0 keeps its corner."""
    cfg = pot(fillet=1.5)
    del cfg["geometry"]["regions"][4]["polygon"]
    cfg["geometry"]["regions"][4].update(shape)
    design = load_design(write(tmp_path, cfg))
    region = design.geometry.region("top")
    exact = 20 - (4 - math.pi) * 1.5**2
    assert 0 <= exact - region.area / MM2 <= 2 / 3 * ARC_SAGITTA / 1e-3 * (2 * math.pi * 1.5)
    assert region.arc_vertices and region.polygon.bounds == pytest.approx((7e-3, 6e-3, 12e-3, 10e-3), abs=1e-15)
    if "polygon" in shape:
        sharp_one = [[7, 6], {"at": [12, 6], "fillet": 0}, [12, 10], [7, 10]]
        exact = 20 - 3 * (1 - math.pi / 4) * 1.5**2
        assert 0 <= exact - top_area(tmp_path, polygon=sharp_one, fillet=1.5) <= 2 / 3 * ARC_SAGITTA / 1e-3 * (
            1.5 * math.pi * 1.5)


def test_arc_edge_and_its_options(tmp_path):
    """The plate's top edge as an arc of radius 5 mm through its corners: the shorter one bulges 5 − √18.75 mm
    outward (counter-clockwise, walking from (12, 10) to (7, 10)); clockwise: true bends it inward."""
    polygon = [[7, 6], [12, 6], [12, 10], {"arc_to": [7, 10], "radius": 5}]
    segment = 25 * math.asin(0.5) - 2.5 * math.sqrt(18.75)  # the circular segment on the 5 mm chord
    outward = top_area(tmp_path, polygon=polygon)
    polygon[3] = {"arc_to": [7, 10], "radius": 5, "clockwise": True}
    inward = top_area(tmp_path, polygon=polygon)
    tol = 2 / 3 * ARC_SAGITTA / 1e-3 * 5 * math.pi / 3
    assert outward == pytest.approx(20 + segment, abs=tol) and inward == pytest.approx(20 - segment, abs=tol)
    cfg = pot(polygon=[[7, 6], [12, 6], [12, 10], {"arc_to": [7, 10], "radius": 5}])
    cfg["geometry"]["regions"][4]["polygon"][3]["large"] = False
    assert load_design(write(tmp_path, cfg)).geometry.region("top").area / MM2 == pytest.approx(outward)


def test_a_half_disc_against_the_axis_builds_and_solves(tmp_path):
    """Two vertices on the axis joined by an arc: a ball end on the post (π R²/2), meshed by the fd solver."""
    from mrvalve.design.solve import solve_design

    cfg = copy.deepcopy(POT)
    cfg["geometry"]["regions"].insert(0, {"name": "ball", "material": "en3a",
                                          "polygon": [[0, 10], {"arc_to": [0, 14], "radius": 2}]})
    design = load_design(write(tmp_path, cfg))
    ball = design.geometry.region("ball")
    assert 0 <= math.pi * 2 - ball.area / MM2 <= 2 / 3 * ARC_SAGITTA / 1e-3 * 2 * math.pi
    rs, zs = design.geometry.breakpoints()
    assert not any(10 < z / 1e-3 < 12 - 1e-9 or 12 + 1e-9 < z / 1e-3 < 14 for z in zs)  # no arc vertex
    assert solve_design(design, backend="fd").probe("gap").mean_h > 0


# -- the errors --------------------------------------------------------------------------------------------
def test_fillet_too_large_for_its_edges(tmp_path):
    """A vertex's fillet names its corner's two edges and the largest fillet that fits."""
    cfg = pot(polygon=[[7, 6], {"at": [12, 6], "fillet": 4.5}, [12, 10], [7, 10]])
    failing(tmp_path, cfg, "geometry.regions[4].polygon[1].fillet", r"^\s+fillet: 4\.5",
            "4.5 mm is too large for the corner at polygon[1] between edge polygon[0]→polygon[1] (5 mm) and "
            "edge polygon[1]→polygon[2] (4 mm)", "runs past the end of edge polygon[1]→polygon[2]",
            "the largest that fits is 4 mm")


def test_fillets_that_meet_on_an_edge(tmp_path):
    """Two fillets sharing the 4 mm edge: the second one is blamed, and allowed what the first leaves."""
    cfg = pot(polygon=[[7, 6], {"at": [12, 6], "fillet": 3}, {"at": [12, 10], "fillet": 1.5}, [7, 10]])
    failing(tmp_path, cfg, "geometry.regions[4].polygon[2].fillet", r"^\s+fillet: 1\.5",
            "with the rounding of polygon[1]", "the largest that fits is 1 mm")


def test_region_fillet_too_large(tmp_path):
    cfg = pot(fillet=2.5)
    del cfg["geometry"]["regions"][4]["polygon"]
    cfg["geometry"]["regions"][4]["rect"] = [7, 12, 6, 10]
    failing(tmp_path, cfg, "geometry.regions[4].fillet", r"^\s+fillet: 2\.5",
            "fillet 2.5 mm is too large for the corner at (12, ", "edge (12, 6)→(12, 10) (4 mm)",
            "the largest that fits every corner is 2 mm")


def test_chamfer_too_large(tmp_path):
    cfg = pot(polygon=[[7, 6], [12, 6], {"at": [12, 10], "chamfer": 6}, [7, 10]])
    failing(tmp_path, cfg, "geometry.regions[4].polygon[2].chamfer", r"^\s+chamfer: 6",
            "6 mm is too large for the corner at polygon[2]", "the largest that fits is 4 mm")


def test_arc_radius_smaller_than_half_its_chord(tmp_path):
    cfg = pot(polygon=[[7, 6], [12, 6], [12, 10], {"arc_to": [7, 10], "radius": 2}])
    failing(tmp_path, cfg, "geometry.regions[4].polygon[3].radius", r"^\s+radius: 2",
            "2 mm is smaller than half its chord", "from polygon[2] to polygon[3] spans 5 mm",
            "at least 2.5 mm")


@pytest.mark.parametrize(
    ("polygon", "key", "pattern", "phrase"),
    [
        # an arc bulging back across the plate: the outline crosses itself
        ([[7, 6], [12, 6], [12, 10], {"arc_to": [7, 10], "radius": 2.6, "large": True, "clockwise": True}],
         "geometry.regions[4].polygon", r"^\s+polygon:", "must be a simple (non-self-intersecting) polygon: its "
         "outline crosses or touches itself near (r, z) = ("),
        ([[7, 6], [12, 6], [12, 6], [7, 10]], "geometry.regions[4].polygon[2]", (r"^\s+- \[12, 6\]", 1),
         "repeats polygon[1] (12, 6) mm"),
        ([[7, 6], [12, 6], [7, 10], [12, 6]], "geometry.regions[4].polygon[3]", (r"^\s+- \[12, 6\]", 1),
         "repeats polygon[1]"),
        ([[7, 6], [9, 7], [11, 8]], "geometry.regions[4].polygon", r"^\s+polygon:",
         "has zero area: all its vertices lie on one straight line"),
        ([[7, 6], [12, 6], [12, 10], [12, 8]], "geometry.regions[4].polygon[2]", r"^\s+- \[12, 10\]",
         "turns back on itself at polygon[2]"),
        ([[7, 6], {"at": [9, 6], "fillet": 1}, [12, 6], [12, 10]], "geometry.regions[4].polygon[1].fillet",
         r"^\s+fillet: 1", "polygon[1] is no corner"),
        ([[7, 6], {"at": [12, 6], "filet": 1}, [12, 10], [7, 10]], "geometry.regions[4].polygon[1].filet",
         r"^\s+filet: 1", "unknown key; did you mean 'fillet'?"),
        ([[7, 6], {"at": [12, 6], "radius": 1}, [12, 10], [7, 10]], "geometry.regions[4].polygon[1].radius",
         r"^\s+radius: 1", "belongs to an arc"),
        ([[7, 6], {"at": [12, 6], "fillet": 1, "chamfer": 1}, [12, 10], [7, 10]],
         "geometry.regions[4].polygon[1].chamfer", r"^\s+chamfer: 1", "rounded or chamfered, not both"),
        ([[7, 6], {"fillet": 1}, [12, 10], [7, 10]], "geometry.regions[4].polygon[1]", r"^\s+- \{fillet: 1\}",
         "needs exactly one of at: [r, z]"),
        ([[7, 6], {"at": [12], "fillet": 1}, [12, 10], [7, 10]], "geometry.regions[4].polygon[1].at",
         r"^\s+- at: \[12\]", "each vertex must be [r, z] in mm or a mapping"),
        ([[7, 6], {"at": [12, 6], "fillet": -1}, [12, 10], [7, 10]], "geometry.regions[4].polygon[1].fillet",
         r"^\s+fillet: -1", "must be >= 0 (mm)"),
        ([[7, 6], [12, 6], [12, 10], {"arc_to": [7, 10], "radius": 5, "large": "yes"}],
         "geometry.regions[4].polygon[3].large", r"^\s+large: 'yes'", "must be true or false"),
        ([[2, -6], [2, 6], {"arc_to": [2, -6], "radius": 6}], "geometry.regions[4].polygon[2]",
         r"^\s+- arc_to: \[2, -6\]", "repeats polygon[0]"),
        ([[2, 10], {"arc_to": [2, 0], "radius": 5}], "geometry.regions[4].polygon[1]",
         r"^\s+- arc_to: \[2, 0\]", "crosses the axis (it reaches r = -3 mm): make it turn the other way "
         "(clockwise: true)"),
    ],
)
def test_bad_outline(tmp_path, polygon, key, pattern, phrase):
    failing(tmp_path, pot(polygon=polygon), key, pattern, phrase)


def test_unknown_region_key(tmp_path):
    failing(tmp_path, pot(chamfer=1), "geometry.regions[4].chamfer", r"chamfer: 1",
            "unknown key (known: fillet, material, name, polygon, rect)")
