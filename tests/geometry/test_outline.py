"""Outlines with arcs, fillets and chamfers (mrvalve.geometry.outline): the polyline's accuracy, areas against
their closed forms, and the grid's breakpoints, which take real corners only."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

from mrvalve.geometry.model import Geometry, Region
from mrvalve.geometry.outline import (
    ARC_SAGITTA,
    ARC_STEP,
    CORNER_TURN,
    OutlineError,
    Vertex,
    arc_angles,
    build_outline,
)

MM = 1e-3
W, H = 10 * MM, 20 * MM


def rectangle(**corner) -> list[Vertex]:
    return [Vertex(0, 0), Vertex(W, 0, **corner), Vertex(W, H), Vertex(0, H)]


def turns(ring: np.ndarray) -> np.ndarray:
    """|turn| (rad) at each vertex of a closed ring (last point = first)."""
    pts = ring[:-1]
    d_in, d_out = pts - np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0) - pts
    return np.abs(np.arctan2(d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0], np.sum(d_in * d_out, axis=1)))


@pytest.mark.parametrize("radius", [0.01 * MM, 0.3 * MM, 2 * MM, 25 * MM, 400 * MM])
def test_arc_polyline_keeps_its_sagitta_and_step(radius):
    """Polyline vertices lie on the arc, no chord strays more than 0.5 µm from it nor spans more than 5°, and
    one step fewer would break a bound (the polyline is no finer than it must be)."""
    sweep = math.radians(137.0)
    angles = arc_angles(0.3, sweep, radius)
    steps = np.diff(angles)
    sagitta = radius * (1 - np.cos(steps / 2))
    assert angles[0] == 0.3 and angles[-1] == pytest.approx(0.3 + sweep, abs=1e-15)
    assert np.all(steps <= ARC_STEP * (1 + 1e-12)) and np.all(sagitta <= ARC_SAGITTA * (1 + 1e-9))
    coarser = sweep / (len(steps) - 1) if len(steps) > 1 else math.inf
    assert coarser > ARC_STEP or radius * (1 - math.cos(coarser / 2)) > ARC_SAGITTA
    # measured on a built outline: a disc's half against the axis, its chords' midpoints inside the circle
    half = build_outline([Vertex(0, -radius), Vertex(0, radius, arc_radius=radius)])
    ring = np.asarray(half.polygon.exterior.coords)
    on_arc = ring[1:-1] if ring[0, 0] == 0 else ring
    assert np.allclose(np.hypot(*on_arc.T), radius, rtol=1e-12, atol=1e-15)
    mids = 0.5 * (on_arc[1:] + on_arc[:-1])
    assert np.max(radius - np.hypot(*mids.T)) <= ARC_SAGITTA * (1 + 1e-9)
    assert math.pi * radius**2 / 2 - half.polygon.area <= 2 / 3 * ARC_SAGITTA * math.pi * radius * (1 + 1e-9)


@pytest.mark.parametrize("radius", [0.3 * MM, 2 * MM, 5 * MM])
@pytest.mark.parametrize("clockwise", [False, True])
def test_filleted_rectangle_area_is_the_closed_form(radius, clockwise):
    """A = w·h − (4 − π)R², less the polyline's circular segments (at most ⅔·sagitta·arc length)."""
    verts = rectangle()
    outline = build_outline(verts[::-1] if clockwise else verts, fillet=radius)
    exact = W * H - (4 - math.pi) * radius**2
    lost = exact - outline.polygon.area
    assert 0 <= lost <= 2 / 3 * ARC_SAGITTA * 2 * math.pi * radius * (1 + 1e-9)
    assert lost / exact < 1e-4
    assert outline.polygon.bounds == (0.0, 0.0, W, H)


def test_concave_corner_fillet_adds_the_closed_form():
    """An L of three squares, five convex corners and one concave: A = 3w² − 5(1 − π/4)R² + (1 − π/4)R²."""
    w, r = 10 * MM, 1 * MM
    ell = [Vertex(0, 0), Vertex(2 * w, 0), Vertex(2 * w, w), Vertex(w, w), Vertex(w, 2 * w), Vertex(0, 2 * w)]
    outline = build_outline(ell, fillet=r)
    segments = 2 / 3 * ARC_SAGITTA * 6 * (math.pi / 2 * r)  # the polylines' segments, gained or lost
    assert outline.polygon.area == pytest.approx(3 * w * w - 4 * (1 - math.pi / 4) * r * r, abs=segments)


def test_chamfer_cuts_its_triangle():
    """A chamfer of leg C takes C²/2 (exactly, straight edges), and its corner points lie on the edges."""
    c = 1.5 * MM
    outline = build_outline(rectangle(chamfer=c))
    assert outline.polygon.area == pytest.approx(W * H - c * c / 2, rel=1e-14)
    assert {(W - c, 0.0), (W, c)} <= set(map(tuple, np.round(shapely.get_coordinates(outline.polygon), 15)))
    assert not outline.arc_vertices
    assert [p.area for p in outline.pieces] == pytest.approx([c * c / 2])


def test_arc_edges_with_large_and_clockwise():
    """{arc_to, radius}: the shorter arc counter-clockwise; `large` the longer one; `clockwise` the mirror."""
    r, half_chord = 5 * MM, 3 * MM
    minor_segment = r * r * math.acos(0.8) - half_chord * 4 * MM  # the segment cut off by the 6 mm chord
    big = build_outline([Vertex(1 * MM, -half_chord), Vertex(1 * MM, half_chord, arc_radius=r, large=True)])
    small = build_outline([Vertex(1 * MM, -half_chord), Vertex(1 * MM, half_chord, arc_radius=r)])
    mirrored = build_outline([Vertex(1 * MM, half_chord), Vertex(1 * MM, -half_chord, arc_radius=r,
                                                                    clockwise=True)])
    polyline = 2 / 3 * ARC_SAGITTA * 2 * math.pi * r  # at most this is lost to the chords
    assert 0 <= math.pi * r * r - minor_segment - big.polygon.area <= polyline
    assert 0 <= minor_segment - small.polygon.area <= polyline
    assert small.polygon.bounds[2] == pytest.approx(1 * MM + r - 4 * MM)  # bulges to +r by the sagitta 1 mm
    assert mirrored.polygon.equals_exact(small.polygon, 1e-15) or mirrored.polygon.symmetric_difference(
        small.polygon).area < 1e-18


def test_fillet_between_a_line_and_an_arc_is_tangent_to_both():
    """A half disc against the axis with its two corners filleted: the fillet circle touches the axis and
    the big circle from inside (centre at r = ρ, |centre| = R − ρ)."""
    big, rho = 5 * MM, 1 * MM
    outline = build_outline([Vertex(0, -big), Vertex(0, big, arc_radius=big)], fillet=rho)
    ring = np.asarray(outline.polygon.exterior.coords)
    centre = np.array([rho, math.sqrt((big - rho) ** 2 - rho**2)])
    near = ring[np.hypot(*(ring - centre).T) < rho * (1 + 1e-9)]
    assert len(near) > 10 and np.allclose(np.hypot(*(near - centre).T), rho, rtol=1e-9)
    assert near[:, 0].min() == 0.0 and np.hypot(*near.T).max() == pytest.approx(big, rel=1e-12)
    assert np.all(turns(ring) < CORNER_TURN)  # no corner is left: every turn is an arc step


def test_plain_polygon_is_unchanged():
    """Without arcs, fillets and chamfers, the polygon is Polygon(vertices) itself."""
    pts = [(0.0, 0.0), (0.012, 0.0), (0.012, 0.004), (0.007, 0.01), (0.0, 0.01)]
    outline = build_outline([Vertex(*p) for p in pts])
    assert outline.polygon.equals_exact(Polygon(pts), 0.0)
    assert np.array_equal(shapely.get_coordinates(outline.polygon), shapely.get_coordinates(Polygon(pts)))
    assert not outline.arc_vertices and not outline.pieces


def test_too_large_names_the_corner_edges_and_largest():
    with pytest.raises(OutlineError) as info:
        build_outline(rectangle(), fillet=6 * MM)
    exc = info.value
    assert exc.shared and exc.largest == pytest.approx(5 * MM, rel=1e-9)
    assert "the largest that fits every corner is 5 mm" in exc.message
    assert "edge vertex 0→vertex 1 (10 mm)" in exc.message


def geometry_of(*regions: Region) -> Geometry:
    return Geometry("g", regions, "air", (0.05, -0.05, 0.05), (), ())


def test_breakpoints_take_real_corners_and_arc_ends_only():
    """A filleted rectangle adds its 8 tangent points, not its ~100 polyline vertices; a sharp polygon adds
    every vertex, as before (also the straight-through one)."""
    r = 2 * MM
    rounded = build_outline(rectangle(), fillet=r)
    region = Region("round", "en3a", rounded.polygon, rounded.arc_vertices)
    assert len(rounded.arc_vertices) > 100
    rs, zs = geometry_of(region).breakpoints()
    assert np.allclose(rs, [0.0, r, W - r, W, 0.05]) and np.allclose(zs, [-0.05, 0.0, r, H - r, H, 0.05])
    corners = region.corners()
    assert len(corners) == 8
    ring = np.asarray(rounded.polygon.exterior.coords)
    on_arc = np.array([tuple(p) in rounded.arc_vertices for p in ring[:-1]])
    assert np.all(turns(ring)[on_arc] <= ARC_STEP * (1 + 1e-9))

    sharp = Polygon([(0.0, 0.0), (0.01, 0.0), (0.01, 0.003), (0.01, 0.02), (0.004, 0.02)])
    plain = Region("plain", "en3a", sharp)
    assert np.array_equal(plain.corners(), shapely.get_coordinates(sharp))
    rs, zs = geometry_of(plain).breakpoints()
    assert list(zs) == [-0.05, 0.0, 0.003, 0.02, 0.05] and list(rs) == [0.0, 0.004, 0.01, 0.05]
