"""Outlines with exact circular arcs, fillets and chamfers, as shapely polygons (metres).

An outline is a closed list of `Vertex`es in the r–z half-plane. The edge into a vertex is straight, or a
circular arc when the vertex gives `arc_radius`. A vertex's corner may be rounded by a tangent `fillet`
arc or cut by a straight `chamfer` of equal legs, on straight and arc edges alike.

Every arc becomes a polyline whose vertices lie on the arc, with an angular step of at most `ARC_STEP`
and a sagitta (the largest distance between a chord and its arc) of at most `ARC_SAGITTA`, whichever is
finer, so that a solver fitting its mesh to the polygon sees no staircase. The polyline's inner vertices
are returned in `Outline.arc_vertices`: they stand for a smooth curve and turn by at most `ARC_STEP`, so
grids and meshes do not take them for corners (a real corner turns by `CORNER_TURN` or more). An arc's
end points are not among them.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from ..base.units import MM

ARC_STEP = math.radians(5.0)  # largest angle between neighbouring polyline vertices of an arc
ARC_SAGITTA = 0.5e-6  # m, largest distance between an arc and its polyline
CORNER_TURN = math.radians(6.0)  # an outline vertex turning by at least this is a corner
_TOL = 1e-12  # m: points closer than this are one point
_STRAIGHT = 1e-9  # rad: a vertex turning by less is no corner
_FIT = 1e-9  # relative slack of the fit checks (edge parameters)


@dataclass(frozen=True)
class Vertex:
    """A vertex (m) of an outline; the edge from the previous vertex into this one is straight, or an arc.

    `fillet` (radius) or `chamfer` (leg along each edge) > 0 rounds or cuts this vertex's corner; `None`
    leaves it to the outline-wide fillet. `arc_radius` makes the edge into this vertex a circular arc of
    that radius: the shorter one (at most half a circle), or the longer one with `large`; turning
    counter-clockwise in the r–z plane (r to the right, z up), or clockwise with `clockwise`.
    """

    r: float
    z: float
    fillet: float | None = None
    chamfer: float | None = None
    arc_radius: float | None = None
    large: bool = False
    clockwise: bool = False


@dataclass(frozen=True)
class Outline:
    """A built outline: its polygon, the inner vertices of its arc polylines, and the rounded corners.

    `pieces` holds, for each rounded or chamfered corner, the polygon between the sharp corner and its
    rounding (exact for corners between straight edges): what the rounding took away from a convex
    corner, or added to a concave one.
    """

    polygon: Polygon
    arc_vertices: frozenset[tuple[float, float]]
    pieces: tuple[Polygon, ...] = ()


class OutlineError(ValueError):
    """What is wrong with an outline: `vertex` (its index, or None for the whole outline), `field` (the
    vertex's "fillet", "chamfer" or "radius" at fault, or None), `shared` (the outline-wide rounding is).

    A rounding that does not fit also gives `reason` ("the corner at … between …: it runs past …") and
    `largest`, the largest size (m) that fits.
    """

    def __init__(self, message: str, vertex: int | None = None, field: str | None = None, shared: bool = False,
                 reason: str = "", largest: float | None = None):
        super().__init__(message)
        self.message = message
        self.vertex = vertex
        self.field = field
        self.shared = shared
        self.reason = reason
        self.largest = largest


def arc_step(radius: float) -> float:
    """Largest angular step (rad) of an arc polyline of `radius` (m): ARC_STEP, or finer for the sagitta."""
    sag = 2.0 * math.acos(min(1.0, max(-1.0, 1.0 - ARC_SAGITTA / radius)))
    return min(ARC_STEP, sag)


def arc_angles(a0: float, sweep: float, radius: float) -> np.ndarray:
    """Polyline angles (rad) of the arc from a0 through signed `sweep` (ends included, equal steps)."""
    n = max(1, math.ceil(abs(sweep) / arc_step(radius) * (1.0 - 1e-12)))
    return a0 + sweep * np.arange(n + 1) / n


# -- edges -------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Line:
    p0: np.ndarray
    p1: np.ndarray

    @property
    def length(self) -> float:
        return float(np.hypot(*(self.p1 - self.p0)))

    def tangent(self, t: float) -> np.ndarray:
        return (self.p1 - self.p0) / self.length

    def param(self, p: np.ndarray) -> float:
        return float(np.dot(p - self.p0, self.p1 - self.p0)) / self.length**2

    def at_distance(self, end: int, c: float) -> float | None:
        """Parameter of the point at straight distance c from the start (end 0) or the end (end 1)."""
        t = c / self.length
        return t if end == 0 else 1.0 - t

    def inner_points(self, t0: float, t1: float) -> list[tuple[float, float]]:
        return []


@dataclass(frozen=True)
class _Arc:
    p0: np.ndarray
    p1: np.ndarray
    centre: np.ndarray
    radius: float
    a0: float
    sweep: float  # signed: > 0 counter-clockwise

    @property
    def length(self) -> float:
        return self.radius * abs(self.sweep)

    def _angle(self, t: float) -> float:
        return self.a0 + t * self.sweep

    def tangent(self, t: float) -> np.ndarray:
        a = self._angle(t)
        return math.copysign(1.0, self.sweep) * np.array([-math.sin(a), math.cos(a)])

    def param(self, p: np.ndarray) -> float:
        d = p - self.centre
        rel = math.copysign(1.0, self.sweep) * (math.atan2(d[1], d[0]) - self.a0)
        span = abs(self.sweep)
        rel = (rel + (2 * math.pi - span) / 2) % (2 * math.pi) - (2 * math.pi - span) / 2
        return rel / span

    def at_distance(self, end: int, c: float) -> float | None:
        if c > 2 * self.radius:
            return None
        t = 2.0 * math.asin(c / (2 * self.radius)) / abs(self.sweep)
        return t if end == 0 else 1.0 - t

    def inner_points(self, t0: float, t1: float) -> list[tuple[float, float]]:
        angles = arc_angles(self._angle(t0), (t1 - t0) * self.sweep, self.radius)[1:-1]
        return [(float(x), float(y)) for x, y in
                zip(self.centre[0] + self.radius * np.cos(angles), self.centre[1] + self.radius * np.sin(angles),
                    strict=True)]


_Edge = _Line | _Arc


def _arc_edge(p0: np.ndarray, p1: np.ndarray, v: Vertex, k: int, name: Callable[[int], str], prev: int) -> _Arc:
    chord = float(np.hypot(*(p1 - p0)))
    radius = float(v.arc_radius)
    if radius < 0.5 * chord * (1 - 1e-9):
        raise OutlineError(
            f"{radius / MM:g} mm is smaller than half its chord: the arc from {name(prev)} to {name(k)} spans "
            f"{chord / MM:g} mm, so its radius must be at least {_up(0.5 * chord / MM)} mm (a half circle)",
            k, "radius",
        )
    ccw = not v.clockwise
    u = (p1 - p0) / chord
    left = np.array([-u[1], u[0]])
    h = math.sqrt(max(radius**2 - (0.5 * chord) ** 2, 0.0))
    centre = 0.5 * (p0 + p1) + (h if ccw != v.large else -h) * left
    minor = 2.0 * math.asin(min(1.0, 0.5 * chord / radius))
    span = 2 * math.pi - minor if v.large else minor
    a0 = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
    return _Arc(p0, p1, centre, radius, a0, span if ccw else -span)


# -- corners -----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Corner:
    t_in: float  # parameter on the incoming edge where the rounding starts
    t_out: float  # parameter on the outgoing edge where it ends
    start: tuple[float, float]  # the point there (computed from the corner, not from the parameter)
    end: tuple[float, float]
    points: tuple[tuple[float, float], ...]  # the rounding's inner points (a fillet's arc polyline)
    kind: str  # "fillet" | "chamfer"


class _TooLargeError(Exception):
    def __init__(self, vertex: int, edge: int | None):
        self.vertex = vertex  # the corner whose rounding does not fit
        self.edge = edge  # the edge it runs out of (None: no tangent arc exists)


def _turn(d_in: np.ndarray, d_out: np.ndarray) -> float:
    return math.atan2(d_in[0] * d_out[1] - d_in[1] * d_out[0], float(np.dot(d_in, d_out)))


def _offset(edge: _Edge, p: np.ndarray, side: float, rho: float):
    """The edge's curve moved by rho to `side` (+1 left of its direction): ('line', point, dir) or ('circle', O, R)."""
    if isinstance(edge, _Line):
        d = edge.tangent(0.0)
        return "line", p + side * rho * np.array([-d[1], d[0]]), d
    r = edge.radius - side * math.copysign(1.0, edge.sweep) * rho
    return "circle", edge.centre, r


def _meet(a, b, near: np.ndarray) -> np.ndarray | None:
    """The intersection of two offset curves nearest `near`, or None."""
    if a[0] == "circle" and b[0] == "line":
        a, b = b, a
    if a[0] == "line" and b[0] == "line":
        (q1, d1), (q2, d2) = a[1:], b[1:]
        den = d1[0] * d2[1] - d1[1] * d2[0]
        if abs(den) < 1e-15:
            return None
        s = ((q2 - q1)[0] * d2[1] - (q2 - q1)[1] * d2[0]) / den
        return q1 + s * d1
    if a[0] == "line":
        q, d = a[1:]
        o, r = b[1:]
        if r <= _TOL:
            return None
        w = q - o
        bq, cq = float(np.dot(d, w)), float(np.dot(w, w)) - r * r
        disc = bq * bq - cq
        if disc < 0:
            return None
        cands = [q + t * d for t in (-bq - math.sqrt(disc), -bq + math.sqrt(disc))]
    else:
        (o1, r1), (o2, r2) = a[1:], b[1:]
        if r1 <= _TOL or r2 <= _TOL:
            return None
        dv = o2 - o1
        dist = float(np.hypot(*dv))
        if dist < _TOL or dist > r1 + r2 or dist < abs(r1 - r2):
            return None
        x = (dist**2 + r1**2 - r2**2) / (2 * dist)
        y = math.sqrt(max(r1**2 - x**2, 0.0))
        base, perp = o1 + x * dv / dist, np.array([-dv[1], dv[0]]) / dist
        cands = [base + y * perp, base - y * perp]
    return min(cands, key=lambda c: float(np.hypot(*(c - near))))


def _foot(edge: _Edge, c: np.ndarray) -> np.ndarray:
    """The point of the edge's curve nearest `c`."""
    if isinstance(edge, _Line):
        d = edge.tangent(0.0)
        return edge.p0 + float(np.dot(c - edge.p0, d)) * d
    v = c - edge.centre
    return edge.centre + edge.radius * v / float(np.hypot(*v))


def _point(edge: _Edge, t: float) -> np.ndarray:
    if t == 0.0:
        return edge.p0
    if t == 1.0:
        return edge.p1
    if isinstance(edge, _Line):
        return edge.p0 + t * (edge.p1 - edge.p0)
    a = edge._angle(t)
    return edge.centre + edge.radius * np.array([math.cos(a), math.sin(a)])


def _corner(k: int, k_out: int, p: np.ndarray, e_in: _Edge, e_out: _Edge, turn: float, kind: str,
            size: float) -> _Corner:
    """The rounding (fillet radius or chamfer leg `size`) of vertex k between edges k and k_out; _TooLargeError when
    it does not fit them."""
    if kind == "chamfer":
        t_in, t_out = e_in.at_distance(1, size), e_out.at_distance(0, size)
        if t_in is None or t_in < -_FIT:
            raise _TooLargeError(k, k)
        if t_out is None or t_out > 1 + _FIT:
            raise _TooLargeError(k, k_out)
        t_in, t_out = max(t_in, 0.0), min(t_out, 1.0)
        return _Corner(t_in, t_out, _near(e_in, t_in, p, -size), _near(e_out, t_out, p, size), (), kind)
    side = math.copysign(1.0, turn)
    centre = _meet(_offset(e_in, p, side, size), _offset(e_out, p, side, size), p)
    if centre is None:
        raise _TooLargeError(k, None)
    t1, t2 = _foot(e_in, centre), _foot(e_out, centre)
    t_in, t_out = e_in.param(t1), e_out.param(t2)
    if t_in > 1 + _FIT or t_out < -_FIT:
        raise _TooLargeError(k, None)
    if t_in < -_FIT:
        raise _TooLargeError(k, k)
    if t_out > 1 + _FIT:
        raise _TooLargeError(k, k_out)
    a1 = math.atan2(t1[1] - centre[1], t1[0] - centre[0])
    a2 = math.atan2(t2[1] - centre[1], t2[0] - centre[0])
    sweep = side * ((side * (a2 - a1)) % (2 * math.pi))
    angles = arc_angles(a1, sweep, size)[1:-1]
    pts = tuple((float(centre[0] + size * math.cos(a)), float(centre[1] + size * math.sin(a))) for a in angles)
    return _Corner(min(max(t_in, 0.0), 1.0), min(max(t_out, 0.0), 1.0), _pair(t1), _pair(t2), pts, kind)


def _pair(p: np.ndarray) -> tuple[float, float]:
    return float(p[0]), float(p[1])


def _near(edge: _Edge, t: float, p: np.ndarray, dist: float) -> tuple[float, float]:
    """The point at parameter t of an edge near its end p: on a line, p moved by `dist` along it (exactly
    on an axis-parallel edge)."""
    if isinstance(edge, _Line):
        return _pair(p + dist * edge.tangent(0.0))
    return _pair(_point(edge, t))


# -- the outline ---------------------------------------------------------------------------------------
def _default_name(k: int) -> str:
    return f"vertex {k}"


def build_outline(vertices: Sequence[Vertex], fillet: float = 0.0, name: Callable[[int], str] = _default_name,
                  chamfer: float = 0.0) -> Outline:
    """The outline through `vertices` (m), with every corner that gives no fillet or chamfer of its own
    rounded by `fillet` or cut by `chamfer` (m, not both; 0: sharp); `name(k)` names vertex k in messages.
    Raises OutlineError.

    A last vertex equal to the first (a closed ring) is dropped. Without arcs, fillets and chamfers the
    polygon is `Polygon` of the vertices, unchanged.
    """
    if fillet > 0 and chamfer > 0:
        raise ValueError("an outline-wide fillet or chamfer, not both")
    common = ("chamfer", chamfer) if chamfer > 0 else ("fillet", fillet)
    verts = list(vertices)
    if len(verts) > 1 and _plain(verts[-1]) and _same(verts[-1], verts[0]):
        verts = verts[:-1]
    n = len(verts)
    has_arc = any(v.arc_radius is not None for v in verts)
    if n < 3 and not (n == 2 and has_arc):
        raise OutlineError("must be a simple (non-self-intersecting) polygon with at least 3 vertices "
                           "(or 2 joined by an arc)")
    pts = [np.array([v.r, v.z], dtype=float) for v in verts]
    seen: dict[tuple[int, int], int] = {}
    for j, v in enumerate(verts):  # points closer than _TOL are one (up to rounding at the grid's cell edges)
        i = seen.setdefault((round(v.r / _TOL), round(v.z / _TOL)), j)
        if i != j:
            raise OutlineError(f"repeats {name(i)} ({v.r / MM:g}, {v.z / MM:g}) mm: an outline visits each point "
                               "once (and closes by itself)", j)
    if not has_arc and _collinear(pts):
        raise OutlineError("has zero area: all its vertices lie on one straight line")
    edges: list[_Edge] = []  # edges[k] runs from vertex k-1 into vertex k
    for k, v in enumerate(verts):
        p0, p1 = pts[k - 1], pts[k]
        edges.append(_Line(p0, p1) if v.arc_radius is None else _arc_edge(p0, p1, v, k, name, (k - 1) % n))
    plan = _plan(verts, edges, pts, common, name)
    try:
        corners = _fit(edges, pts, plan)
    except _TooLargeError as exc:
        raise _too_large(exc, verts, edges, pts, plan, common, name) from None
    return _assemble(verts, edges, pts, corners, has_arc or bool(corners), name)


def _plain(v: Vertex) -> bool:
    return v.fillet is None and v.chamfer is None and v.arc_radius is None


def _same(a: Vertex, b: Vertex) -> bool:
    return math.hypot(a.r - b.r, a.z - b.z) < _TOL


def _rounding(v: Vertex, common: tuple[str, float]) -> tuple[str, float, bool]:
    """(kind, size, from the outline-wide rounding) of a vertex's corner."""
    if v.chamfer is not None:
        return "chamfer", v.chamfer, False
    if v.fillet is not None:
        return "fillet", v.fillet, False
    return common[0], common[1], True


def _plan(verts: list[Vertex], edges: list[_Edge], pts: list[np.ndarray], common: tuple[str, float],
          name: Callable[[int], str]) -> dict[int, tuple[str, float, bool, float]]:
    """The corners to round: vertex → (kind, size, shared, turn). Checks turns back and non-corners."""
    n = len(verts)
    plan = {}
    for k, v in enumerate(verts):
        e_in, e_out = edges[k], edges[(k + 1) % n]
        turn = _turn(e_in.tangent(1.0), e_out.tangent(0.0))
        if abs(turn) > math.pi - _STRAIGHT:
            raise OutlineError(f"the outline turns back on itself at {name(k)}, leaving a spike of zero width", k)
        kind, size, shared = _rounding(v, common)
        if size <= 0.0:
            continue
        if abs(turn) < _STRAIGHT:
            if shared:
                continue
            raise OutlineError(f"{name(k)} is no corner (the outline runs straight through it), so there is "
                               f"nothing to {'round' if kind == 'fillet' else 'cut'}", k, kind)
        plan[k] = (kind, size, shared, turn)
    return plan


def _fit(edges: list[_Edge], pts: list[np.ndarray], plan) -> dict[int, _Corner]:
    """Each planned corner's rounding, checked to leave every edge a nonnegative length; or _TooLargeError."""
    n = len(edges)
    corners = {k: _corner(k, (k + 1) % n, pts[k], edges[k], edges[(k + 1) % n], turn, kind, size)
               for k, (kind, size, _, turn) in plan.items()}
    for k in range(n):  # edge k: from vertex k-1 to vertex k
        start = corners[(k - 1) % n].t_out if (k - 1) % n in corners else 0.0
        end = corners[k].t_in if k in corners else 1.0
        if start > end + _FIT:
            blame = k if k in corners and start <= 1.0 - _FIT else (k - 1) % n
            raise _TooLargeError(blame, k)
    return corners


def _too_large(exc: _TooLargeError, verts, edges, pts, plan, common: tuple[str, float], name) -> OutlineError:
    """The OutlineError of a rounding that does not fit: which corner, its edges, the largest that fits."""
    n = len(verts)
    k = exc.vertex
    kind, size, shared, turn = plan[k]

    def fits(x: float) -> bool:
        trial = _plan(verts, edges, pts, (kind, x), name) if shared else {**plan, k: (kind, x, shared, turn)}
        try:
            _fit(edges, pts, trial)
        except _TooLargeError:
            return False
        return True

    largest = largest_fitting(fits, size)

    def edge_name(e: int, length: bool = True) -> str:
        what = "arc" if isinstance(edges[e], _Arc) else "edge"
        return f"{what} {name((e - 1) % n)}→{name(e)}" + (f" ({edges[e].length / MM:.4g} mm)" if length else "")

    between = f"between {edge_name(k)} and {edge_name((k + 1) % n)}"
    if exc.edge is None:
        why = f"no {kind} of that size touches both"
    else:
        other = (exc.edge - 1) % n if exc.edge == k else exc.edge  # the vertex at the edge's far end
        with_other = f" with the rounding of {name(other)}" if other != k and other in plan else ""
        why = f"it runs past the end of {edge_name(exc.edge, False)}{with_other}"
    every = " every corner" if shared else ""
    subject = f"{kind} {size / MM:g} mm" if shared else f"{size / MM:g} mm"
    reason = f"the corner at {name(k)} {between}: {why}"
    return OutlineError(
        f"{subject} is too large for {reason}; the largest that fits{every} is {floor_digits(largest / MM)} mm",
        None if shared else k, None if shared else kind, shared, reason, largest,
    )


def largest_fitting(fits: Callable[[float], bool], too_large: float) -> float:
    """The largest x in [0, too_large] with fits(x), by bisection (fits is monotone, fits(0) holds)."""
    lo, hi = 0.0, too_large
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if fits(mid):
            lo = mid
        else:
            hi = mid
    return lo


def floor_digits(x: float, digits: int = 3) -> str:
    """`x` rounded down to `digits` significant digits, so that the value shown fits."""
    return _rounded(x, digits, math.floor, 1 + 1e-12)


def _up(x: float, digits: int = 4) -> str:
    """`x` rounded up to `digits` significant digits, so that the value shown is enough."""
    return _rounded(x, digits, math.ceil, 1 - 1e-12)


def _rounded(x: float, digits: int, how, nudge: float) -> str:
    if x <= 0:
        return "0"
    e = math.floor(math.log10(x)) - digits + 1
    text = f"{how(x / 10.0**e * nudge) * 10.0**e:.{max(0, -e)}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def _assemble(verts, edges, pts, corners: dict[int, _Corner], curved: bool, name) -> Outline:
    n = len(verts)
    coords: list[tuple[float, float]] = []
    inner: set[tuple[float, float]] = set()
    pieces: list[Polygon] = []
    source: list[int] = []  # the edge (into vertex k) each point was made for, −1 for corners

    def add(p, src: int, is_inner: bool = False) -> None:
        p = (float(p[0]), float(p[1]))
        if coords and math.hypot(p[0] - coords[-1][0], p[1] - coords[-1][1]) < _TOL:
            return
        coords.append(p)
        source.append(src)
        if is_inner:
            inner.add(p)

    for k in range(n):
        e_out = edges[(k + 1) % n]
        if k in corners:
            c = corners[k]
            add(c.start, -1)
            for q in c.points:
                add(q, -1, True)
            add(c.end, -1)
            pieces.append(Polygon([_pair(pts[k]), c.start, *c.points, c.end]))
            start = c.t_out
        else:
            add(pts[k], -1)
            start = 0.0
        end = corners[(k + 1) % n].t_in if (k + 1) % n in corners else 1.0
        for q in e_out.inner_points(start, end):
            add(q, (k + 1) % n, True)
    while len(coords) > 1 and math.hypot(coords[0][0] - coords[-1][0], coords[0][1] - coords[-1][1]) < _TOL:
        coords.pop()
        source.pop()
    crossing = [(x, src) for (x, _), src in zip(coords, source, strict=True) if x < -_TOL and src >= 0]
    if crossing:
        src = crossing[0][1]
        x = min(x for x, s in crossing if s == src)
        other = "false" if verts[src].clockwise else "true"
        raise OutlineError(f"the arc from {name((src - 1) % n)} to {name(src)} crosses the axis (it reaches "
                           f"r = {x / MM:.4g} mm): make it turn the other way (clockwise: {other})", src)
    if curved:
        coords = [(max(x, 0.0) if x > -_TOL else x, z) for x, z in coords]
        inner = {(max(x, 0.0) if x > -_TOL else x, z) for x, z in inner}
    poly = Polygon(coords) if len(coords) >= 3 else Polygon()
    if not poly.is_empty and not poly.is_valid:
        raise OutlineError(f"must be a simple (non-self-intersecting) polygon: {_where(poly)}")
    if poly.is_empty or poly.area <= 1e-12 * max(poly.length, _TOL) ** 2:
        raise OutlineError("has zero area")
    return Outline(poly, frozenset(inner), tuple(pieces))


def _collinear(pts: list[np.ndarray]) -> bool:
    xy = np.array(pts) - pts[0]
    return bool(np.linalg.matrix_rank(xy, tol=_TOL) <= 1)


def _where(poly: Polygon) -> str:
    """Where shapely finds the polygon invalid, in mm."""
    reason = shapely.is_valid_reason(poly)
    match = re.search(r"\[([-0-9.eE+]+) ([-0-9.eE+]+)\]", reason)
    if match is None:
        return f"its outline is invalid ({reason})"
    r, z = float(match.group(1)) / MM, float(match.group(2)) / MM
    return f"its outline crosses or touches itself near (r, z) = ({r:.4g}, {z:.4g}) mm"


def round_corners(polygon: Polygon, corners: Sequence[tuple[float, float]], fillet: float = 0.0,
                  chamfer: float = 0.0) -> Outline:
    """`polygon` (straight edges, no holes) with its vertices at `corners` (m) rounded by `fillet` or cut by
    `chamfer` (m). Vertices the outline runs straight through are left out first, so a rounding may reach
    past them; messages name vertices by their (r, z) in mm. Raises OutlineError (`shared`) when one does not fit.
    """
    ring = [np.asarray(p, dtype=float) for p in polygon.exterior.coords[:-1]]
    want = [np.asarray(c, dtype=float) for c in corners]

    def wanted(p: np.ndarray) -> bool:
        return any(math.hypot(*(p - c)) < _TOL for c in want)

    missing = [c for c in want if not any(math.hypot(*(p - c)) < _TOL for p in ring)]
    if missing:
        raise ValueError(f"no vertex at {tuple(missing[0])} to round")
    n = len(ring)
    keep = [p for k, p in enumerate(ring)
            if wanted(p) or abs(_turn(p - ring[k - 1], ring[(k + 1) % n] - p)) >= _STRAIGHT]
    verts = [Vertex(float(p[0]), float(p[1])) if wanted(p) else Vertex(float(p[0]), float(p[1]), fillet=0.0)
             for p in keep]
    return build_outline(verts, fillet, lambda k: f"({verts[k].r / MM:g}, {verts[k].z / MM:g})", chamfer)
