"""Body-fitted triangle meshes of a `Geometry`, graded toward corners and thin regions.

The region outlines are meshed as they are drawn: every polygon edge (arcs
arrive as fine polylines) is a constrained segment of a planar straight-line
graph, meshed by Shewchuk's Triangle (the mesher FEMM uses) with a minimum
angle. Element size follows one size field h(x):

* `h_max` inside the device, `h_far` in the air around it;
* at most a region's width / `across` inside a thin region (the gap), the
  width being 2·area/perimeter, exact for a long strip;
* at most `h_corner` + `grading`·d at distance d from an outline corner,
  where the field is singular (pole edges, gap ends, coil windows).

Boundary segments are divided to that size first, then the interior is
refined until each triangle's area is within that of an equilateral
triangle of the local size.
"""

from __future__ import annotations

import warnings
from collections.abc import Collection
from dataclasses import dataclass, replace

import numpy as np
import shapely
from shapely.geometry import LineString, box

from ..base.errors import ConfigError, MrvalveWarning
from ..geometry.model import Geometry

CORNER_TURN = np.radians(6.0)  # an outline vertex turning more than this is a corner (arc polylines turn ≤ 5°)
_KEY_DIGITS = 12  # vertices closer than 1e-12 m are one


@dataclass(frozen=True)
class MeshSettings:
    """Element sizes of the body-fitted mesh (metres, except the ratios)."""

    h_max: float = 6e-3  # largest element inside the device
    h_far: float = 30e-3  # largest element in the air around it
    across: float = 1.5  # elements across the width of a thin region (e.g. the gap), at least
    h_corner: float = 0.2e-3  # element size at an outline corner
    grading: float = 0.7  # growth of the size with the distance from a corner (m per m)
    min_angle: float = 28.0  # degrees, Triangle's quality bound
    max_elements: int = 400_000  # larger meshes are refused

    def refined(self, factor: float) -> MeshSettings:
        """Settings with every element size divided by `factor` (element counts × factor²)."""
        return replace(self, h_max=self.h_max / factor, h_far=self.h_far / factor, across=self.across * factor,
                       h_corner=self.h_corner / factor)


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh: vertices (m), counter-clockwise triangles and each triangle's region index (−1 = background)."""

    vertices: np.ndarray  # (nv, 2) r, z
    triangles: np.ndarray  # (nt, 3)
    region: np.ndarray  # (nt,) index into Geometry.regions, −1 for the background
    segments: np.ndarray  # (ns, 2) constrained edges (outlines and box), for refinement

    @property
    def areas(self) -> np.ndarray:
        """Triangle areas (m²), positive for counter-clockwise triangles."""
        return signed_areas(self.vertices, self.triangles)


def signed_areas(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Signed areas (m²) of `triangles` (nt, 3) over `vertices` (nv, 2)."""
    p = vertices[triangles]
    d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def mesh_geometry(geometry: Geometry, magnetic: Collection[str] = (), settings: MeshSettings | None = None) -> Mesh:
    """Mesh the geometry's box with every region outline as a constraint (see module doc).

    `magnetic` names the materials whose permeability differs from free space: only
    corners of their outlines make the field singular and attract small elements.
    """
    import triangle  # Triangle (Shewchuk), via the `triangle` package

    settings = settings or MeshSettings()
    vertices, segments = _planar_graph(geometry)
    size = _SizeField(geometry, vertices, segments, settings, magnetic)
    check_size(estimated_triangles(geometry, size), settings)
    vertices, segments = _divide_segments(vertices, segments, size)
    seeds = _region_seeds(geometry, size)
    quality = f"pq{settings.min_angle:g}Aa"
    out = triangle.triangulate({"vertices": vertices, "segments": segments, "regions": seeds}, quality)
    for _ in range(8):
        target = _equilateral_area(size(out["vertices"][out["triangles"]].mean(axis=1)))
        if np.all(np.abs(signed_areas(out["vertices"], out["triangles"])) <= 1.05 * target):
            break
        out = triangle.triangulate({**out, "triangle_max_area": target}, f"rpq{settings.min_angle:g}Aa")
    return _from_triangle(out)


def _from_triangle(out: dict) -> Mesh:
    region = np.rint(out["triangle_attributes"][:, 0]).astype(np.int64) - 1
    return Mesh(np.asarray(out["vertices"], dtype=float), np.asarray(out["triangles"], dtype=np.int64), region,
                np.asarray(out["segments"], dtype=np.int64))


def refine_where(mesh: Mesh, max_area: np.ndarray, min_angle: float) -> Mesh:
    """`mesh` refined by Triangle until each triangle is below its `max_area` (m², one per triangle)."""
    import triangle

    data = {"vertices": mesh.vertices, "triangles": mesh.triangles, "segments": mesh.segments,
            "triangle_attributes": (mesh.region + 1).astype(float)[:, None], "triangle_max_area": max_area}
    return _from_triangle(triangle.triangulate(data, f"rpq{min_angle:g}a"))


def split_uniformly(mesh: Mesh) -> Mesh:
    """Each triangle split into four at its edge midpoints: the nested mesh of half the size.

    New vertices are numbered as `p2.p2_numbering` numbers the midpoints, so the
    refined mesh's vertices are the coarse mesh's P2 nodes; children of triangle
    t are 4t … 4t + 3 (three corners, then the middle one).
    """
    unique, mid = edge_numbering(mesh.triangles)
    nv = len(mesh.vertices)
    e = np.column_stack([mesh.triangles, nv + mid])  # v0 v1 v2 m01 m12 m20
    children = np.stack([e[:, [0, 3, 5]], e[:, [3, 1, 4]], e[:, [5, 4, 2]], e[:, [3, 4, 5]]], axis=1).reshape(-1, 3)
    mid_of = {(int(a), int(b)): nv + k for k, (a, b) in enumerate(unique)}
    segments = []
    for a, b in mesh.segments:
        m = mid_of[(min(a, b), max(a, b))]
        segments.extend([(a, m), (m, b)])
    midpoints = 0.5 * (mesh.vertices[unique[:, 0]] + mesh.vertices[unique[:, 1]])
    return Mesh(np.concatenate([mesh.vertices, midpoints]), children, np.repeat(mesh.region, 4),
                np.asarray(segments, dtype=np.int64))


def edge_numbering(triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the unique edges (ne, 2) as sorted vertex pairs, each triangle's edges 01, 12, 20 as indices (nt, 3))."""
    edges = np.concatenate([triangles[:, [a, b]] for a, b in ((0, 1), (1, 2), (2, 0))])
    edges.sort(axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    return unique, inverse.reshape(3, -1).T


# one nonlinear solve of the dual-coil valve (3 900 P2 triangles, 9 Newton steps) takes about 0.1 s on the
# 2-core reference machine, growing about as the triangle count to the power 1.2 (benchmarks/bench_solve.py)
_REFERENCE_TRIANGLES, _REFERENCE_SECONDS, _SCALING = 3_900, 0.1, 1.2
SLOW_SOLVE = 10.0  # s: an estimate above this is announced before meshing


def solve_seconds(triangles: int) -> float:
    """Rough wall time (s) of one cold nonlinear solve on a mesh of `triangles` P2 triangles."""
    return _REFERENCE_SECONDS * (triangles / _REFERENCE_TRIANGLES) ** _SCALING


def estimated_triangles(geometry: Geometry, size) -> int:
    """Triangles the size field asks for over the box: Σ cell area / equilateral area on a 160 × 160 sampling,
    times the 1.9 more that Triangle's quality mesh of the shipped valves has (an estimate, for the size check)."""
    r_max, z_min, z_max = geometry.box
    r = np.linspace(0.0, r_max, 161)
    z = np.linspace(z_min, z_max, 161)
    rc, zc = np.meshgrid(0.5 * (r[1:] + r[:-1]), 0.5 * (z[1:] + z[:-1]))
    h = size(np.column_stack([rc.ravel(), zc.ravel()]))
    cell = (r[1] - r[0]) * (z[1] - z[0])
    return int(1.9 * np.sum(cell / _equilateral_area(h)))


def check_size(triangles: int, settings: MeshSettings) -> None:
    """Refuse a mesh above `settings.max_elements` before meshing; warn when one solve will be slow."""
    estimate = solve_seconds(triangles)
    size = f"about {triangles} triangles (about {estimate:.0f} s per nonlinear solve)"
    if triangles > settings.max_elements:
        raise ConfigError("solver.max_elements", f"the mesh would have {size}, above the "
                          f"{settings.max_elements} allowed; check the geometry's dimensions (mm), or coarsen "
                          "solver.h_max / h_corner, or raise solver.max_elements")
    if estimate > SLOW_SOLVE:
        warnings.warn(f"large mesh: {size}", MrvalveWarning, stacklevel=4)


def _equilateral_area(h: np.ndarray) -> np.ndarray:
    return np.sqrt(3.0) / 4.0 * h * h


def _planar_graph(geometry: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """Unique vertices (n, 2) and segments (m, 2) of all outlines and the box, noded where they meet."""
    r_max, z_min, z_max = geometry.box
    lines = [box(0.0, z_min, r_max, z_max).exterior]
    for _region, part in geometry.effective_polygons():
        for poly in getattr(part, "geoms", [part]):
            if poly.is_empty or poly.geom_type != "Polygon":
                continue
            lines.append(poly.exterior)
            lines.extend(poly.interiors)
    noded = shapely.union_all([LineString(line.coords) for line in lines])
    keys: dict[tuple[float, float], int] = {}
    points: list[tuple[float, float]] = []
    segments: set[tuple[int, int]] = set()

    def index(xy) -> int:
        key = (round(float(xy[0]), _KEY_DIGITS), round(float(xy[1]), _KEY_DIGITS))
        if key not in keys:
            keys[key] = len(points)
            points.append(key)
        return keys[key]

    for piece in getattr(noded, "geoms", [noded]):
        coords = np.asarray(piece.coords)
        ids = [index(xy) for xy in coords]
        for a, b in zip(ids[:-1], ids[1:], strict=True):
            if a != b:
                segments.add((min(a, b), max(a, b)))
    return np.asarray(points, dtype=float), np.asarray(sorted(segments), dtype=np.int64)


def corners(vertices: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Vertices where the graph branches, ends or turns by more than `CORNER_TURN` (indices)."""
    n = len(vertices)
    degree = np.bincount(segments.ravel(), minlength=n)
    out = set(np.flatnonzero(degree != 2).tolist())
    neighbours: dict[int, list[int]] = {}
    for a, b in segments:
        neighbours.setdefault(int(a), []).append(int(b))
        neighbours.setdefault(int(b), []).append(int(a))
    for v in np.flatnonzero(degree == 2):
        p, q = neighbours[int(v)]
        u, w = vertices[v] - vertices[p], vertices[q] - vertices[v]
        turn = np.arctan2(u[0] * w[1] - u[1] * w[0], np.dot(u, w))
        if abs(turn) > CORNER_TURN:
            out.add(int(v))
    return np.asarray(sorted(out), dtype=np.int64)


class _SizeField:
    """h(x) of the module doc, vectorised over points (m)."""

    def __init__(self, geometry: Geometry, vertices: np.ndarray, segments: np.ndarray, settings: MeshSettings,
                 magnetic: Collection[str]):
        self.settings = settings
        r_max, z_min, z_max = geometry.device_extent()
        self.device = (r_max, z_min, z_max)
        r_box, zb0, zb1 = geometry.box
        on_box = (np.isclose(vertices[:, 0], 0.0) & (np.isclose(vertices[:, 1], zb0) | np.isclose(vertices[:, 1], zb1))
                  ) | np.isclose(vertices[:, 0], r_box)
        idx = corners(vertices, segments)
        idx = idx[~on_box[idx]]
        outlines = [part.boundary for reg, part in geometry.effective_polygons() if reg.material in magnetic
                    and not part.is_empty]
        if outlines:
            near = shapely.union_all(outlines).buffer(1e-9 * max(r_box, 1e-3))
            idx = idx[shapely.contains_xy(near, vertices[idx, 0], vertices[idx, 1])]
        else:
            idx = idx[:0]
        self.corners = vertices[idx]
        self.thin: list[tuple[shapely.Geometry, float]] = []
        for _region, part in geometry.effective_polygons():
            if part.is_empty or part.area <= 0:
                continue
            width = 2.0 * part.area / part.length
            h = width / settings.across
            if h < settings.h_max:
                grown = part.buffer(1e-9 * max(r_box, 1e-3))
                shapely.prepare(grown)  # contains_xy is asked of it at every size-field call
                self.thin.append((grown, h))

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        s = self.settings
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        r_max, z_min, z_max = self.device
        pad = 0.05 * max(r_max, z_max - z_min)
        inside = (xy[:, 0] <= r_max + pad) & (xy[:, 1] >= z_min - pad) & (xy[:, 1] <= z_max + pad)
        h = np.where(inside, s.h_max, s.h_far)
        outside_d = np.hypot(np.maximum(xy[:, 0] - r_max, 0.0),
                             np.maximum(np.maximum(z_min - xy[:, 1], xy[:, 1] - z_max), 0.0))
        h = np.minimum(h, s.h_max + s.grading * 2.0 * outside_d)
        for part, h_thin in self.thin:
            h = np.where(shapely.contains_xy(part, xy[:, 0], xy[:, 1]), np.minimum(h, h_thin), h)
        if len(self.corners):
            for chunk in range(0, len(xy), 4096):
                sel = slice(chunk, chunk + 4096)
                d = np.sqrt(np.min(np.sum((xy[sel, None, :] - self.corners[None, :, :]) ** 2, axis=2), axis=1))
                h[sel] = np.minimum(h[sel], s.h_corner + s.grading * d)
        return h


def _divide_segments(vertices: np.ndarray, segments: np.ndarray, size: _SizeField) -> tuple[np.ndarray, np.ndarray]:
    """Split every segment into pieces no longer than the size field along it."""
    points = [vertices]
    out = []
    n = len(vertices)
    t = np.linspace(0.0, 1.0, 65)
    for a, b in segments:
        pa, pb = vertices[a], vertices[b]
        x = pa[None, :] + t[:, None] * (pb - pa)[None, :]
        length = float(np.hypot(*(pb - pa)))
        density = length / size(x)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(t))])
        pieces = max(1, int(np.ceil(cum[-1] - 1e-9)))
        if pieces == 1:
            out.append((a, b))
            continue
        ts = np.interp(np.linspace(0.0, cum[-1], pieces + 1)[1:-1], cum, t)
        new = pa[None, :] + ts[:, None] * (pb - pa)[None, :]
        ids = [int(a), *range(n, n + len(new)), int(b)]
        points.append(new)
        n += len(new)
        out.extend(zip(ids[:-1], ids[1:], strict=True))
    return np.concatenate(points), np.asarray(out, dtype=np.int64)


def _region_seeds(geometry: Geometry, size: _SizeField) -> np.ndarray:
    """Triangle's region list: a point inside every visible part, its attribute (region index + 1), its max area."""
    r_max, z_min, z_max = geometry.box
    parts: list[tuple[shapely.Geometry, int]] = []
    covered = []
    for k, (_region, part) in enumerate(geometry.effective_polygons()):
        parts.extend((p, k + 1) for p in getattr(part, "geoms", [part]) if p.geom_type == "Polygon" and p.area > 0)
        covered.append(part)
    background = box(0.0, z_min, r_max, z_max).difference(shapely.union_all(covered))
    parts.extend((p, 0) for p in getattr(background, "geoms", [background]) if p.geom_type == "Polygon" and p.area > 0)
    seeds = []
    for poly, attr in parts:
        point = poly.representative_point()
        h = float(size(np.array([[point.x, point.y]]))[0])
        seeds.append([point.x, point.y, attr, float(_equilateral_area(np.array([max(h, 1e-12)]))[0])])
    return np.asarray(seeds, dtype=float)
