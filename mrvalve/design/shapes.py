"""An explicit region's shape, ``rect:`` or ``polygon:`` (mm) with arcs, fillets and chamfers → metres.

A polygon vertex is ``[r, z]``, or a mapping:

- ``{at: [r, z], fillet: R}``: the corner rounded by a tangent arc of radius R;
- ``{at: [r, z], chamfer: C}``: the corner cut straight, C along each of its two edges;
- ``{arc_to: [r, z], radius: R}``: the edge from the previous vertex to this one is a circular arc of
  radius R, the shorter one, turning counter-clockwise in the r–z plane (r to the right, z up);
  ``large: true`` takes the longer one, ``clockwise: true`` turns the other way. Its corner may take a
  fillet or chamfer too.

``fillet: R`` beside ``rect:`` or ``polygon:`` rounds every corner; a vertex's own fillet or chamfer
replaces it there (``fillet: 0`` keeps that corner sharp). Every mistake is a ConfigError at its key.
"""

from __future__ import annotations

from shapely.geometry import Polygon, box

from ..base.units import MM
from ..geometry.outline import OutlineError, Vertex, build_outline
from ..io.yamlsource import Section

_AT_KEYS = ("at", "fillet", "chamfer")
_ARC_KEYS = ("arc_to", "radius", "large", "clockwise", "fillet", "chamfer")
_VERTEX_FORMS = ("[r, z] in mm or a mapping {at: [r, z], fillet: R}, {at: [r, z], chamfer: C} or "
                 "{arc_to: [r, z], radius: R}")


def region_shape(sec: Section) -> tuple[Polygon, frozenset[tuple[float, float]]]:
    """The region's polygon (m) and the inner vertices of its arc polylines."""
    if sec.has("rect") == sec.has("polygon"):
        raise sec.error("needs exactly one of rect: [r0, r1, z0, z1] or polygon: [[r, z], ...] (mm)")
    fillet = sec.number("fillet", 0.0, nonnegative=True, unit="mm") * MM
    if sec.has("rect"):
        r0, r1, z0, z1 = (v * MM for v in sec.numbers("rect", 4, unit="mm"))
        if r0 < 0 or r1 <= r0 or z1 <= z0:
            raise sec.error("must be [r0, r1, z0, z1] with 0 <= r0 < r1 and z0 < z1 (mm)", "rect")
        if fillet == 0.0:
            return box(r0, z0, r1, z1), frozenset()
        corners = [Vertex(r1, z0), Vertex(r1, z1), Vertex(r0, z1), Vertex(r0, z0)]  # box()'s order
        return _built(sec, corners, fillet, lambda k: f"({corners[k].r / MM:g}, {corners[k].z / MM:g})", "rect")
    vertices = [_vertex(sec, k, pt) for k, pt in enumerate(sec.items("polygon"))]
    return _built(sec, vertices, fillet, lambda k: f"polygon[{k}]", "polygon")


def _built(sec: Section, vertices: list[Vertex], fillet: float, name, what: str):
    try:
        outline = build_outline(vertices, fillet, name)
    except OutlineError as exc:
        if exc.shared:
            key = "fillet"
        elif exc.vertex is None or what == "rect":
            key = what
        else:
            key = f"polygon[{exc.vertex}]" + (f".{exc.field}" if exc.field else "")
        raise sec.error(exc.message, key) from None
    return outline.polygon, outline.arc_vertices


def _vertex(sec: Section, k: int, pt: Section) -> Vertex:
    key = f"polygon[{k}]"
    if isinstance(pt.data, dict):
        return _mapping_vertex(sec, key, pt)
    r, z = _point(sec, key, pt.data)
    return Vertex(r, z)


def _point(sec: Section, key: str, data) -> tuple[float, float]:
    ok = isinstance(data, list) and len(data) == 2
    if not ok or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in data):
        raise sec.error(f"each vertex must be {_VERTEX_FORMS}, got {data!r}", key)
    r, z = float(data[0]), float(data[1])
    if r < 0:
        raise sec.error(f"r must be >= 0 (the half-plane r >= 0), got {r:g}", key)
    return r * MM, z * MM


def _mapping_vertex(sec: Section, key: str, pt: Section) -> Vertex:
    if pt.has("at") == pt.has("arc_to"):
        raise pt.error("a vertex mapping needs exactly one of at: [r, z] (a corner) or arc_to: [r, z] "
                       "(the end of an arc from the previous vertex)")
    arc = pt.has("arc_to")
    if not arc:
        for misplaced in ("radius", "large", "clockwise"):
            if pt.has(misplaced):
                raise pt.error("belongs to an arc: write {arc_to: [r, z], radius: R} for an arc from the "
                               "previous vertex to this one", misplaced)
    pt.reject_unknown(_ARC_KEYS if arc else _AT_KEYS)
    if pt.has("fillet") and pt.has("chamfer"):
        raise pt.error("conflicts with fillet: a corner is rounded or chamfered, not both", "chamfer")
    r, z = _point(sec, f"{key}.{'arc_to' if arc else 'at'}", pt.child("arc_to" if arc else "at").data)
    fillet = pt.number("fillet", unit="mm", nonnegative=True) * MM if pt.has("fillet") else None
    chamfer = pt.number("chamfer", unit="mm", nonnegative=True) * MM if pt.has("chamfer") else None
    if not arc:
        return Vertex(r, z, fillet=fillet, chamfer=chamfer)
    return Vertex(r, z, fillet=fillet, chamfer=chamfer, arc_radius=pt.number("radius", positive=True, unit="mm") * MM,
                  large=_flag(pt, "large"), clockwise=_flag(pt, "clockwise"))


def _flag(pt: Section, key: str) -> bool:
    if not pt.has(key):
        return False
    value = pt.child(key).data
    if not isinstance(value, bool):
        raise pt.error(f"must be true or false, got {value!r}", key)
    return value
