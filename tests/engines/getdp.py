"""GetDP + Gmsh: an independent finite-element engine for mrvalve's axisymmetric magnetostatics (tests only).

`solve_getdp(geometry, materials, currents)` solves the problem mrvalve's backends solve, with software
that shares no code with them, and returns each probe's mean |H| and each coil's flux linkage:

* **Geometry.** The visible region polygons (`Geometry.effective_polygons`: later regions over earlier
  ones) and the background (the rest of the box `Geometry.box` = (r_max, z_min, z_max), axis at r = 0)
  are noded into one planar graph (shared vertices, every line split at the vertices on it), so
  neighbouring faces share their lines, and written as a Gmsh .geo file: one physical surface per
  region (tag 1000 + its index; background 999), one physical curve for the box's four edges (tag 1).
* **Mesh.** Gmsh's Frontal-Delaunay triangles, graded by a size field made of Distance/Threshold pairs:
  g/4 within g of every probe (g, the gap a probe crosses, is twice the distance from the probe's middle
  to the nearest region edge), g/8 at every corner (a vertex where three lines meet or the boundary
  turns by more than 15°), a third of the width of every thin strip along its lines (a line's width:
  the distance from its middle across to the nearest line that shares no vertex with it),
  each growing by `GRADING` per unit distance up to a twentieth of the box's larger span. Every size
  is multiplied by `mesh_size_factor` while the distances stay, so a series of factors is a uniform
  refinement of one size field; `refine` also splits the mesh into four that many times (nested).
* **Formulation.** GetDP's axisymmetric magnetostatics in the azimuthal vector potential, its
  `Form1P` space of `BF_PerpendicularEdge` on the nodes, plus the hierarchical
  `BF_PerpendicularEdge_2E` on the edges for `order=2` (complete quadratics), with the `VolAxiSqu`
  Jacobian, and a = 0 on the box's edges, the axis included. Each winding region carries the uniform
  J = N·I·polarity / (visible area of the region), summed over the windings in it.
* **Materials.** A linear material is ν = 1/(μ0 μr) with mrvalve's μ0. A B–H curve enters as mrvalve's
  own ν(|B|²) table (`Material.nu_table`, piecewise linear in |B|²), thinned to the knots that keep it
  within `NU_RTOL` (1e-5) of the full table everywhere (GetDP's `InterpolationLinear` searches its knots
  one by one; 1e-4 moves the results by 1e-6), held constant past the last knot as mrvalve does.
  Newton's method with the tangent dH/dB = ν·I + 2 dν/d|B|²·B⊗B (`dInterpolationLinear`), a MUMPS LU
  solve per step and step halving while the residual grows, until the nonlinear residual is below
  `tolerance` (1e-10) of the source vector's norm (or stalls at round-off below 100 times that).
* **Post-processing.** |H| = |ν(|B|²)·B| at the points of composite 3-point Gauss–Legendre panels along
  each probe (a quarter of the local element size long, broken at the active segments' ends and
  where the probe crosses a region edge): the length-weighted means are quadratures of the FE field.
  Each coil's flux linkage λ = Σ_windings polarity·(N/A)·∫ 2π r Aφ dA (Wb-turn).

`convergence_series` solves one problem on a series of mesh-size factors and `richardson` gives each
quantity's observed order, extrapolated value and error estimate.

Nothing here is part of mrvalve: it reads the geometry, material and μ0 values only.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import tempfile
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon, box

from mrvalve.base.units import MU0
from mrvalve.geometry.model import Geometry, Probe
from mrvalve.materials.library import Material

GRADING = 0.25  # growth of the element size per unit distance from the gap and the corners
NU_RTOL = 1e-5  # the thinned ν(|B|²) table stays this close to mrvalve's full table
VERTEX_TOL = 1e-10  # m: vertices closer than this are one vertex
ROUNDOFF_FLOOR = 100  # Newton stops where the residual stalls below this many times the tolerance
_BOUNDARY_TAG = 1
_REGION_TAG0 = 1000  # physical surface tag of regions[k] is _REGION_TAG0 + k
_BACKGROUND_TAG = 999
_GL3 = (np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)]), np.array([5.0, 8.0, 5.0]) / 9.0)
_QUADRATURE_POINTS = {1: 3, 2: 6}  # Gauss points per triangle for each element order
_ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")  # GetDP runs on one core
# MUMPS LU with the approximate-minimum-fill ordering (about half the factor time of the default here)
_SOLVER_OPTIONS = ["-ksp_type", "preonly", "-pc_type", "lu", "-pc_factor_mat_solver_type", "mumps",
                   "-mat_mumps_icntl_7", "2"]


def missing() -> str | None:
    """Why the engine cannot run here (getdp or gmsh not on PATH), or None."""
    absent = [name for name in ("getdp", "gmsh") if shutil.which(name) is None]
    return f"{' and '.join(absent)} not on PATH" if absent else None


# --------------------------------------------------------------------------------------------- results


@dataclass(frozen=True)
class SegmentMean:
    """Mean |H| over one of a probe's active segments (z in m along the probe's own z, H in A/m)."""

    z0: float
    z1: float
    mean_h: float


@dataclass(frozen=True)
class ProbeMean:
    """|H| sampled along a probe and its length-weighted means (A/m)."""

    name: str
    mean_h: float
    segments: tuple[SegmentMean, ...]
    r: np.ndarray = field(repr=False)  # m, sample points
    z: np.ndarray = field(repr=False)
    weight: np.ndarray = field(repr=False)  # m of probe each sample stands for (quadrature weights)
    h: np.ndarray = field(repr=False)  # |H|, A/m


@dataclass(frozen=True)
class GetdpResult:
    """One GetDP solve: the probes' mean |H|, each coil's flux linkage, and how it was obtained."""

    coil_names: tuple[str, ...]
    currents: np.ndarray  # A, in coil order
    flux_linkage: np.ndarray  # Wb-turn, in coil order
    probes: tuple[ProbeMean, ...]
    order: int
    mesh_size_factor: float  # of the size field, divided by 2 per refinement
    refine: int  # times the mesh was split into four
    nodes: int
    triangles: int
    unknowns: int
    newton_iterations: int
    residual: float  # final nonlinear residual / source norm
    converged: bool  # residual below the tolerance, or stalled at round-off below ROUNDOFF_FLOOR times it
    mesh_time: float  # s
    solve_time: float  # s, GetDP's solve and post-processing
    workdir: Path | None  # where the files are kept, None if they were removed

    def probe(self, name: str) -> ProbeMean:
        for p in self.probes:
            if p.name == name:
                return p
        raise KeyError(name)

    def flux(self, coil: str) -> float:
        """λ of the named coil (Wb-turn)."""
        return float(self.flux_linkage[self.coil_names.index(coil)])

    def quantities(self) -> dict[str, float]:
        """Every reported number by name: `<probe>.mean_H`, `<probe>.active_H[k]` (A/m), `lambda.<coil>` (Wb-turn)."""
        out: dict[str, float] = {}
        for p in self.probes:
            out[f"{p.name}.mean_H"] = p.mean_h
            for k, s in enumerate(p.segments):
                out[f"{p.name}.active_H[{k}]"] = s.mean_h
        for name, lam in zip(self.coil_names, self.flux_linkage, strict=True):
            out[f"lambda.{name}"] = float(lam)
        return out


# --------------------------------------------------------------------------------------------- solve


def solve_getdp(
    geometry: Geometry,
    materials: Mapping[str, Material],
    currents: Sequence[float] | Mapping[str, float],
    mesh_size_factor: float = 1.0,
    order: int = 2,
    workdir: str | Path | None = None,
    tolerance: float = 1e-10,
    max_iterations: int = 60,
    refine: int = 0,
) -> GetdpResult:
    """Solve `geometry` at `currents` (A, in coil order or by coil name) with Gmsh + GetDP.

    The mesh is made with the size field times `mesh_size_factor`, then split `refine` times into four
    (nested meshes: the result's `mesh_size_factor` is the factor / 2^refine). `order` 1 or 2
    (hierarchical quadratic). The .geo, .msh, .pro and result files go to `workdir` (kept) or to a
    temporary folder (removed). RuntimeError if gmsh or getdp fails.
    """
    reason = missing()
    if reason:
        raise RuntimeError(f"GetDP engine unavailable: {reason}")
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order}")
    amps = _currents(geometry, currents)
    if workdir is None:
        with tempfile.TemporaryDirectory(prefix="mrvalve_getdp_") as tmp:
            return _solve_in(Path(tmp), geometry, materials, amps, mesh_size_factor, refine, order, tolerance,
                             max_iterations, keep=False)
    folder = Path(workdir)
    folder.mkdir(parents=True, exist_ok=True)
    return _solve_in(folder, geometry, materials, amps, mesh_size_factor, refine, order, tolerance,
                     max_iterations, keep=True)


def _currents(geometry: Geometry, currents: Sequence[float] | Mapping[str, float]) -> np.ndarray:
    names = [c.name for c in geometry.coils]
    if isinstance(currents, Mapping):
        unknown = set(currents) - set(names)
        if unknown:
            raise KeyError(f"no coil named {', '.join(sorted(unknown))}")
        return np.array([float(currents.get(n, 0.0)) for n in names])
    amps = np.asarray(currents, dtype=float)
    if amps.shape != (len(names),):
        raise ValueError(f"expected {len(names)} currents (coils {names}), got {amps.shape}")
    return amps


def _solve_in(folder, geometry, materials, amps, base_factor, refine, order, tolerance, max_iterations,
              keep) -> GetdpResult:
    factor = base_factor / 2**refine
    faces = _faces(geometry)
    graph = _Graph(faces, geometry)
    gap = _gap_width(geometry)
    refinements = _refinements(graph, geometry, gap)
    (folder / "model.geo").write_text(_geo_text(graph, geometry, refinements, base_factor, refine), encoding="utf-8")
    t0 = time.perf_counter()
    _run(["gmsh", "-nt", "1", "-", "model.geo"], folder)
    mesh_time = time.perf_counter() - t0
    nodes, triangles = _mesh_counts(folder / "mesh.msh")
    samples = [_probe_samples(p, geometry, factor * gap / 4) for p in geometry.probes]
    used_tags = sorted({tag for tag, _ in faces})
    (folder / "model.pro").write_text(
        _pro_text(geometry, materials, amps, used_tags, samples, order, tolerance, max_iterations), encoding="utf-8"
    )
    t0 = time.perf_counter()
    out = _run(["getdp", "model.pro", "-msh", "mesh.msh", "-solve", "MagSta", "-pos", "Post", "-v", "3",
                *_SOLVER_OPTIONS], folder)
    solve_time = time.perf_counter() - t0
    unknowns = _first_int(r"System \d+/\d+: (\d+) Dofs", out)
    status = re.findall(r"NEWTON_DONE (\d+) ([0-9.eE+-]+)", out)
    if not status:
        raise RuntimeError(f"GetDP printed no Newton summary:\n{out[-3000:]}")
    iterations, residual = int(status[-1][0]), float(status[-1][1])
    converged = residual <= ROUNDOFF_FLOOR * tolerance
    probes = tuple(_probe_result(p, s, folder / f"probe_{k}.txt") for k, (p, s) in enumerate(
        zip(geometry.probes, samples, strict=True)))
    lam = np.array([_read_global(folder / f"lambda_{k}.txt") for k in range(len(geometry.coils))])
    return GetdpResult(
        coil_names=tuple(c.name for c in geometry.coils), currents=amps, flux_linkage=lam, probes=probes,
        order=order, mesh_size_factor=factor, refine=refine, nodes=nodes, triangles=triangles, unknowns=unknowns,
        newton_iterations=iterations, residual=residual, converged=converged,
        mesh_time=mesh_time, solve_time=solve_time, workdir=folder if keep else None,
    )


def _run(cmd: list[str], folder: Path) -> str:
    env = {**os.environ, **{k: "1" for k in _ONE_THREAD}}
    proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, check=False, env=env)
    out = proc.stdout + proc.stderr
    if proc.returncode != 0 or re.search(r"^Error\s*:", out, re.MULTILINE):
        raise RuntimeError(f"{cmd[0]} failed (exit {proc.returncode}) in {folder}:\n{out[-4000:]}")
    return out


def _first_int(pattern: str, text: str) -> int:
    m = re.search(pattern, text)
    return int(m.group(1)) if m else -1


def _mesh_counts(path: Path) -> tuple[int, int]:
    """(nodes, triangles) of an MSH 2.2 file."""
    lines = path.read_text(encoding="utf-8").splitlines()
    nodes = int(lines[lines.index("$Nodes") + 1])
    start = lines.index("$Elements") + 1
    count = int(lines[start])
    triangles = sum(1 for line in lines[start + 1:start + 1 + count] if line.split()[1] in ("2", "9"))
    return nodes, triangles


# --------------------------------------------------------------------------------------------- geometry


def _faces(geometry: Geometry) -> list[tuple[int, Polygon]]:
    """(physical tag, polygon) of every visible face: the regions' visible parts, then the background's."""
    r_max, z_min, z_max = geometry.box
    frame = box(0.0, z_min, r_max, z_max)
    out: list[tuple[int, Polygon]] = []
    drawn = []
    for k, (_, part) in enumerate(geometry.effective_polygons()):
        part = part.intersection(frame)
        for poly in _polygons(part):
            out.append((_REGION_TAG0 + k, poly))
            drawn.append(poly)
    rest = frame.difference(shapely.union_all(drawn)) if drawn else frame
    out.extend((_BACKGROUND_TAG, poly) for poly in _polygons(rest))
    return out


def _polygons(shape) -> list[Polygon]:
    """The polygons of area in a shapely geometry (slivers below 1e-16 m² dropped)."""
    if shape.is_empty:
        return []
    if isinstance(shape, Polygon):
        return [shape] if shape.area > 1e-16 else []
    return [p for g in getattr(shape, "geoms", []) for p in _polygons(g)]


class _Graph:
    """The faces' rings as one planar graph: shared vertices, lines split at every vertex on them."""

    def __init__(self, faces: list[tuple[int, Polygon]], geometry: Geometry):
        self.points: list[tuple[float, float]] = []
        self.lines: list[tuple[int, int]] = []
        self._line_of: dict[tuple[int, int], int] = {}
        rings = [[ring for ring in (poly.exterior, *poly.interiors)] for _, poly in faces]
        for face in rings:
            for ring in face:
                for x, y in np.asarray(ring.coords)[:-1]:
                    self._vertex(float(x), float(y))
        self.pts = np.array(self.points)
        self.faces: list[tuple[int, list[list[int]]]] = []  # (tag, [signed line ids of each ring])
        for (tag, _), face in zip(faces, rings, strict=True):
            self.faces.append((tag, [self._ring_lines(ring) for ring in face]))
        r_max, z_min, z_max = geometry.box
        self.boundary = [
            j for j, (a, b) in enumerate(self.lines)
            if _on_frame(0.5 * (self.pts[a] + self.pts[b]), r_max, z_min, z_max)
        ]

    def _vertex(self, x: float, y: float) -> int:
        for k, (px, py) in enumerate(self.points):
            if abs(px - x) < VERTEX_TOL and abs(py - y) < VERTEX_TOL:
                return k
        self.points.append((x, y))
        return len(self.points) - 1

    def _ring_lines(self, ring) -> list[int]:
        coords = np.asarray(ring.coords)
        ids = [self._vertex(float(x), float(y)) for x, y in coords[:-1]]
        out: list[int] = []
        for a, b in zip(ids, ids[1:] + ids[:1], strict=True):
            if a == b:
                continue
            chain = self._split(a, b)
            for p, q in zip(chain[:-1], chain[1:], strict=True):
                out.append(self._line(p, q))
        return out

    def _split(self, a: int, b: int) -> list[int]:
        """Vertex ids from a to b through every graph vertex lying on the segment a–b."""
        pa, pb = self.pts[a], self.pts[b]
        d = pb - pa
        length2 = float(d @ d)
        t = (self.pts - pa) @ d / length2
        off = np.abs((self.pts[:, 0] - pa[0]) * d[1] - (self.pts[:, 1] - pa[1]) * d[0]) / math.sqrt(length2)
        inner = np.flatnonzero((t > 1e-12) & (t < 1 - 1e-12) & (off < VERTEX_TOL))
        inner = inner[np.argsort(t[inner])]
        return [a, *inner.tolist(), b]

    def _line(self, p: int, q: int) -> int:
        """Signed 1-based Gmsh line id from vertex p to q."""
        key = (min(p, q), max(p, q))
        if key not in self._line_of:
            self.lines.append(key)
            self._line_of[key] = len(self.lines)
        j = self._line_of[key]
        return j if key == (p, q) else -j


def _on_frame(xy: np.ndarray, r_max: float, z_min: float, z_max: float) -> bool:
    x, y = float(xy[0]), float(xy[1])
    return min(abs(x), abs(x - r_max), abs(y - z_min), abs(y - z_max)) < VERTEX_TOL


def _gap_width(geometry: Geometry) -> float:
    """The narrowest gap a probe crosses: twice the distance from a probe's middle to the nearest region edge (m)."""
    edges = shapely.union_all([reg.polygon.boundary for reg in geometry.regions])
    widths = []
    for p in geometry.probes:
        mid = Point(0.5 * (p.r0 + p.r1), 0.5 * (p.z0 + p.z1))
        d = float(mid.distance(edges))
        if d > 0:
            widths.append(2.0 * d)
    if widths:
        return min(widths)
    r_max, z_min, z_max = geometry.box
    return 0.01 * max(r_max, z_max - z_min)


@dataclass(frozen=True)
class _Refinement:
    """Elements of `size` (m, at mesh-size factor 1) within `reach` of `points`, growing by GRADING beyond."""

    points: np.ndarray  # (n, 2) r, z in m
    size: float
    reach: float


def _refinements(graph: _Graph, geometry: Geometry, gap: float) -> list[_Refinement]:
    """The size field at factor 1: the probes' gap, every vertex, and every thin strip between two lines."""
    out = []
    for p in geometry.probes:
        n = max(2, int(math.ceil(p.length / (gap / 4))) + 1)
        out.append(_Refinement(p.points(n), gap / 4, gap))
    out.append(_Refinement(graph.pts[_corners(graph)], gap / 8, 0.0))
    by_size: dict[float, list[np.ndarray]] = {}
    for j, thickness in enumerate(_line_thickness(graph)):
        size = thickness / 3
        if size >= _far_size(geometry):
            continue
        a, b = graph.pts[graph.lines[j][0]], graph.pts[graph.lines[j][1]]
        n = max(2, int(math.ceil(np.hypot(*(b - a)) / size)) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        by_size.setdefault(round(float(size), 12), []).append(a + t * (b - a))
    out += [_Refinement(np.vstack(pts), float(size), 0.0) for size, pts in sorted(by_size.items())]
    return out


def _corners(graph: _Graph, min_turn_deg: float = 15.0) -> np.ndarray:
    """Indices of the vertices where three or more lines meet or the boundary turns by more than
    `min_turn_deg` (not the vertices of an arc's polyline nor those splitting a straight line)."""
    incident: dict[int, list[int]] = {}
    for j, (a, b) in enumerate(graph.lines):
        incident.setdefault(a, []).append(j)
        incident.setdefault(b, []).append(j)
    out = []
    for v, lines in incident.items():
        if len(lines) != 2:
            out.append(v)
            continue
        (a1, b1), (a2, b2) = (graph.lines[j] for j in lines)
        d1 = graph.pts[b1 if a1 == v else a1] - graph.pts[v]
        d2 = graph.pts[b2 if a2 == v else a2] - graph.pts[v]
        cos = float(d1 @ d2) / (np.hypot(*d1) * np.hypot(*d2))
        if cos > -math.cos(math.radians(min_turn_deg)):  # the two lines are not nearly opposite
            out.append(v)
    return np.array(sorted(out), dtype=int)


def _line_thickness(graph: _Graph) -> np.ndarray:
    """For each line, the width of the strip it bounds (m): the distance from its middle to the nearest line
    that shares no vertex with it and lies across it (the joining vector within 60° of the line's normal),
    so the next segments of a polyline arc do not count; inf if there is none."""
    p = graph.pts[[a for a, _ in graph.lines]]
    q = graph.pts[[b for _, b in graph.lines]]
    d = q - p
    length2 = np.einsum("ij,ij->i", d, d)
    mid = 0.5 * (p + q)
    unit = d / np.sqrt(length2)[:, None]
    ends = np.array(graph.lines)
    out = np.full(len(p), np.inf)
    for j in range(len(p)):
        t = np.clip(np.einsum("ij,ij->i", mid[j] - p, d) / length2, 0.0, 1.0)
        join = p + t[:, None] * d - mid[j]
        dist = np.hypot(join[:, 0], join[:, 1])
        across = np.abs(join @ unit[j]) <= 0.5 * dist
        apart = ~np.isin(ends, ends[j]).any(axis=1)
        ok = across & apart & (dist > 0)
        if ok.any():
            out[j] = float(dist[ok].min())
    return out


def _far_size(geometry: Geometry) -> float:
    """The largest element (m, at factor 1): a twentieth of the box's larger span."""
    r_max, z_min, z_max = geometry.box
    return max(r_max, z_max - z_min) / 20


def _geo_text(graph: _Graph, geometry: Geometry, refinements: list[_Refinement], factor: float, refine: int) -> str:
    lines = ["// written by tests/engines/getdp.py: mrvalve geometry (m), r = x, z = y", "SetFactory(\"Built-in\");"]
    for k, (x, y) in enumerate(graph.points, start=1):
        lines.append(f"Point({k}) = {{{x!r}, {y!r}, 0}};")
    for j, (a, b) in enumerate(graph.lines, start=1):
        lines.append(f"Line({j}) = {{{a + 1}, {b + 1}}};")
    loop = 0
    surfaces: dict[int, list[int]] = {}
    for s, (tag, rings) in enumerate(graph.faces, start=1):
        loops = []
        for ring in rings:
            loop += 1
            lines.append(f"Curve Loop({loop}) = {{{', '.join(map(str, ring))}}};")
            loops.append(loop)
        lines.append(f"Plane Surface({s}) = {{{', '.join(map(str, loops))}}};")
        surfaces.setdefault(tag, []).append(s)
    for tag, ids in sorted(surfaces.items()):
        lines.append(f"Physical Surface({tag}) = {{{', '.join(map(str, ids))}}};")
    lines.append(f"Physical Curve({_BOUNDARY_TAG}) = {{{', '.join(str(j + 1) for j in graph.boundary)}}};")
    # size field: a Distance field from free points (not part of the model) and a Threshold per refinement
    h_far = _far_size(geometry)
    n_pts = len(graph.points)
    thresholds = []
    for k, ref in enumerate(refinements):
        ids = []
        for r, z in ref.points:
            n_pts += 1
            ids.append(n_pts)
            lines.append(f"Point({n_pts}) = {{{float(r)!r}, {float(z)!r}, 0}};")
        d, t = 2 * k + 1, 2 * k + 2
        lines += [
            f"Field[{d}] = Distance;", f"Field[{d}].PointsList = {{{', '.join(map(str, ids))}}};",
            f"Field[{t}] = Threshold;", f"Field[{t}].InField = {d};",
            f"Field[{t}].SizeMin = {factor * ref.size!r};", f"Field[{t}].SizeMax = {factor * h_far!r};",
            f"Field[{t}].DistMin = {ref.reach!r};",
            f"Field[{t}].DistMax = {ref.reach + (h_far - ref.size) / GRADING!r};",
        ]
        thresholds.append(t)
    top = 2 * len(refinements) + 1
    lines += [
        f"Field[{top}] = Min;", f"Field[{top}].FieldsList = {{{', '.join(map(str, thresholds))}}};",
        f"Background Field = {top};",
        "Mesh.MeshSizeFromPoints = 0;", "Mesh.MeshSizeExtendFromBoundary = 0;", "Mesh.MeshSizeFromCurvature = 0;",
        f"Mesh.MeshSizeMax = {factor * h_far!r};", "Mesh.Algorithm = 6;", "Mesh.ElementOrder = 1;",
        "Mesh.Format = 1;", "Mesh.MshFileVersion = 2.2;",
        "Mesh 2;", *(["RefineMesh;"] * refine), "Save \"mesh.msh\";",
    ]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------- materials


def thinned_nu_table(material: Material, rtol: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A subset of `material.nu_table`'s knots whose piecewise-linear ν(|B|²) is within `rtol` of the full
    table's at every knot (so everywhere: both are linear between knots), then a far knot holding ν
    constant past the last one, as mrvalve does. (b2 in T², ν in m/H.)"""
    rtol = NU_RTOL if rtol is None else rtol
    b2, nu = material.nu_table
    keep = np.zeros(len(b2), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(b2) - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        chord = nu[i] + (nu[j] - nu[i]) * (b2[i + 1:j] - b2[i]) / (b2[j] - b2[i])
        err = np.abs(chord - nu[i + 1:j]) / nu[i + 1:j]
        k = int(np.argmax(err))
        if err[k] > rtol:
            m = i + 1 + k
            keep[m] = True
            stack += [(i, m), (m, j)]
    b2, nu = b2[keep], nu[keep]
    return np.append(b2, 1e3 * b2[-1]), np.append(nu, nu[-1])


def _nu_functions(materials: Mapping[str, Material], tags_by_material: dict[str, list[int]]
                  ) -> tuple[list[str], list[int]]:
    """GetDP function definitions of ν (and dν/d|B|², dH/dB for B–H curves) per region group; the nonlinear tags."""
    lines: list[str] = []
    nonlinear: list[int] = []
    for name, tags in sorted(tags_by_material.items()):
        mat = materials[name]
        group = f"Region[{{{', '.join(map(str, tags))}}}]"
        if mat.is_linear:
            lines.append(f"  nu[{group}] = {1.0 / (MU0 * mat.mu_r)!r}; // {name}, mu_r = {mat.mu_r!r}")
            continue
        nonlinear += tags
        b2, nu = thinned_nu_table(mat)
        pairs = ", ".join(f"{float(x)!r}, {float(y)!r}" for x, y in zip(b2, nu, strict=True))
        lines += [
            f"  // {name}: mrvalve's nu(|B|^2) table thinned to {len(b2)} knots",
            f"  nu[{group}] = InterpolationLinear[SquNorm[$1]]{{{pairs}}};",
            f"  dnudb2[{group}] = dInterpolationLinear[SquNorm[$1]]{{{pairs}}};",
            f"  dhdb[{group}] = TensorDiag[1, 1, 1] * nu[$1] + 2 * dnudb2[$1] * SquDyadicProduct[$1];",
        ]
    return lines, sorted(nonlinear)


# --------------------------------------------------------------------------------------------- GetDP problem


def _pro_text(geometry, materials, amps, tags, samples, order, tolerance, max_iterations) -> str:
    regions = geometry.regions
    tag_of = {reg.name: _REGION_TAG0 + k for k, reg in enumerate(regions)}
    material_of_tag = {t: (regions[t - _REGION_TAG0].material if t != _BACKGROUND_TAG else geometry.background)
                       for t in tags}
    by_material: dict[str, list[int]] = {}
    for t in tags:
        by_material.setdefault(material_of_tag[t], []).append(t)
    nu_lines, nonlinear = _nu_functions(materials, by_material)
    linear = [t for t in tags if t not in nonlinear]
    # source current density per region: sum over every winding in it
    density: dict[int, float] = {}
    for coil, amp in zip(geometry.coils, amps, strict=True):
        for w in coil.windings:
            t = tag_of[w.region]
            density[t] = float(density.get(t, 0.0) + w.turns * amp * w.polarity / geometry.visible(w.region).area)
    sources = [t for t, j in density.items() if j != 0.0 and t in tags]

    def grp(ids) -> str:
        return f"Region[{{{', '.join(map(str, ids))}}}]"

    out = ["// written by tests/engines/getdp.py: axisymmetric magnetostatics in a_phi (SI units)", "Group {"]
    out.append(f"  Vol_Mag = {grp(tags)};")
    out.append(f"  Bnd = Region[{_BOUNDARY_TAG}];")
    if linear:
        out.append(f"  Vol_L = {grp(linear)};")
    if nonlinear:
        out.append(f"  Vol_NL = {grp(nonlinear)};")
    if sources:
        out.append(f"  Vol_S = {grp(sources)};")
    for k, coil in enumerate(geometry.coils):
        out.append(f"  Coil_{k} = {grp(sorted({tag_of[w.region] for w in coil.windings}))}; // {coil.name}")
    out.append("}")
    out.append("Function {")
    out += nu_lines
    for t in sources:
        out.append(f"  js[Region[{t}]] = Vector[0, 0, {density[t]!r}];")
    out.append("}")
    n_gauss = _QUADRATURE_POINTS[order]
    out += [
        "Jacobian { { Name Vol; Case { { Region All; Jacobian VolAxiSqu; } } } }",
        "Integration { { Name Int; Case { { Type Gauss; Case {",
        f"  {{ GeoElement Triangle; NumberOfPoints {n_gauss}; }} {{ GeoElement Line; NumberOfPoints 3; }}",
        "} } } } }",
        "Constraint { { Name Dirichlet_a; Case { { Region Bnd; Value 0; } } } }",
        "FunctionSpace { { Name Hcurl_a; Type Form1P;",
        "  BasisFunction {",
        "    { Name se; NameOfCoef ae; Function BF_PerpendicularEdge; Support Vol_Mag; Entity NodesOf[All]; }",
    ]
    if order == 2:
        out.append("    { Name se2; NameOfCoef ae2; Function BF_PerpendicularEdge_2E; Support Vol_Mag;"
                   " Entity EdgesOf[All]; }")
    out += ["  }", "  Constraint {",
            "    { NameOfCoef ae; EntityType NodesOf; NameOfConstraint Dirichlet_a; }"]
    if order == 2:
        out.append("    { NameOfCoef ae2; EntityType EdgesOf; NameOfConstraint Dirichlet_a; }")
    out += ["  }", "} }"]
    # Newton with backtracking: with $relax = α every Solve gives x + α·dx, where J dx = -R(x) (J the
    # tangent dH/dB, R the nonlinear residual); at α = 1 the residual b - A x of a Generate is -R(x)
    floor = ROUNDOFF_FLOOR * tolerance
    terms = []
    if linear:
        terms += ["Integral { [ nu[] * Dof{d a}, {d a} ]; In Vol_L; Jacobian Vol; Integration Int; }",
                  "Integral { [ -(1 - $relax) * nu[] * {d a}, {d a} ]; In Vol_L; Jacobian Vol; Integration Int; }"]
    if nonlinear:
        terms += [
            "Integral { [ $relax * nu[{d a}] * {d a}, {d a} ]; In Vol_NL; Jacobian Vol; Integration Int; }",
            "Integral { [ dhdb[{d a}] * Dof{d a}, {d a} ]; In Vol_NL; Jacobian Vol; Integration Int; }",
            "Integral { [ -dhdb[{d a}] * {d a}, {d a} ]; In Vol_NL; Jacobian Vol; Integration Int; }",
        ]
    if sources:
        terms.append("Integral { [ -$relax * js[], {a} ]; In Vol_S; Jacobian Vol; Integration Int; }")
    out += ["Formulation { { Name MagSta_a; Type FemEquation;",
            "  Quantity { { Name a; Type Local; NameOfSpace Hcurl_a; } }",
            "  Equation {", *("    " + t for t in terms), "  }", "} }"]
    out += [
        "Resolution { { Name MagSta; System { { Name A; NameOfFormulation MagSta_a; } }",
        "  Operation {",
        "    InitSolution[A]; Evaluate[$relax = 1];",
        "    Generate[A]; GetNormRightHandSide[A, $rhs0]; Evaluate[$rhs0 = $rhs0 + 1e-300];",
        "    Evaluate[$res = $rhs0, $it = 0, $back = 0, $stall = 0];",
        f"    While[$res > {tolerance!r} * $rhs0 && $it < {max_iterations} && $stall == 0] {{",
        "      CopySolution[A, \"x_prev\"]; Evaluate[$res_prev = $res, $alpha = 1];",
        "      Solve[A]; Generate[A]; GetResidual[A, $res]; Evaluate[$it = $it + 1];",
        # halve the step while the residual grows (not on the first, linear, step from zero; not at round-off)
        f"      While[$res > $res_prev && $it > 1 && $alpha > 0.03 && $res > {floor!r} * $rhs0] {{",
        "        Evaluate[$alpha = $alpha / 2, $back = $back + 1]; Evaluate[$relax = $alpha];",
        "        CopySolution[\"x_prev\", A]; Generate[A]; Solve[A];",
        "        Evaluate[$relax = 1]; Generate[A]; GetResidual[A, $res];",
        "      }",
        # below the floor a step that no longer halves the residual has reached round-off: stop there
        f"      Test[$res > 0.5 * $res_prev && $res < {floor!r} * $rhs0] {{ Evaluate[$stall = 1]; }}",
        "      Print[{$it, $res / $rhs0, $alpha}, Format \"NEWTON %g %.6e %g\"];",
        "    }",
        "    Print[{$it, $res / $rhs0, $back}, Format \"NEWTON_DONE %g %.6e %g\"];",
        "    SaveSolution[A];",
        "  }",
        "} }",
    ]
    quantities = ["    { Name hn; Value { Term { [ Norm[nu[{d a}] * {d a}] ]; In Vol_Mag; Jacobian Vol; } } }"]
    for k, coil in enumerate(geometry.coils):
        parts = []
        for w in coil.windings:
            c = w.polarity * w.turns / geometry.visible(w.region).area
            parts.append(f"Integral {{ [ {2 * math.pi * c!r} * CompZ[{{a}}] ]; In Region[{tag_of[w.region]}];"
                         " Jacobian Vol; Integration Int; }")
        quantities.append(f"    {{ Name lambda_{k}; Value {{ {' '.join(parts)} }} }}")
    out += ["PostProcessing { { Name Mag; NameOfFormulation MagSta_a;", "  Quantity {", *quantities, "  }", "} }"]
    ops = []
    for k, (probe, (t, _, _)) in enumerate(zip(geometry.probes, samples, strict=True)):
        s = t / probe.length
        dr, dz = probe.r1 - probe.r0, probe.z1 - probe.z0
        ops.append(f"    Print[ hn, OnGrid {{{probe.r0!r} + $A * {dr!r}, {probe.z0!r} + $A * {dz!r}, 0}}"
                   f" {{ {{{', '.join(repr(float(x)) for x in s)}}}, {{0}}, {{0}} }},"
                   f" Format SimpleTable, File \"probe_{k}.txt\" ];")
    for k in range(len(geometry.coils)):
        ops.append(f"    Print[ lambda_{k}[Coil_{k}], OnGlobal, Format Table, File \"lambda_{k}.txt\" ];")
    out += ["PostOperation { { Name Post; NameOfPostProcessing Mag;", "  Operation {", *ops, "  }", "} }"]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------------------------- probes


def _probe_samples(probe: Probe, geometry: Geometry, h_local: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distance along the probe, quadrature weight, panel index) of composite 3-point Gauss–Legendre
    samples: panels at most a quarter of `h_local` (and L/100) long, broken at the active segments' ends
    and where the probe crosses a region edge."""
    length = probe.length
    breaks = [0.0, length]
    if length > 0:
        line = LineString([(probe.r0, probe.z0), (probe.r1, probe.z1)])
        ux, uy = (probe.r1 - probe.r0) / length, (probe.z1 - probe.z0) / length
        for reg in geometry.regions:
            cut = line.intersection(reg.polygon.boundary)
            for x, y in shapely.get_coordinates(cut):
                breaks.append((x - probe.r0) * ux + (y - probe.z0) * uy)
        if abs(uy) > 0:
            for a, b in probe.active:
                breaks += [(a - probe.z0) / uy, (b - probe.z0) / uy]
    breaks = np.unique(np.clip(np.round(np.asarray(breaks) / 1e-12) * 1e-12, 0.0, length))
    target = min(h_local / 4, length / 100)
    ts, ws, panel = [], [], []
    n_panel = 0
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        n = max(1, int(math.ceil((b - a) / target)))
        edges = np.linspace(a, b, n + 1)
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            ts += list(mid + half * _GL3[0])
            ws += list(half * _GL3[1])
            panel += [n_panel] * 3
            n_panel += 1
    return np.array(ts), np.array(ws), np.array(panel)


def _probe_result(probe: Probe, samples, path: Path) -> ProbeMean:
    t, w, _ = samples
    data = np.loadtxt(path, ndmin=2)
    if data.shape[0] != len(t):
        raise RuntimeError(f"{path}: {data.shape[0]} samples, expected {len(t)}")
    r, z, h = data[:, 0], data[:, 1], np.abs(data[:, -1])
    s = t / probe.length
    if not (np.allclose(r, probe.r0 + s * (probe.r1 - probe.r0), atol=1e-12)
            and np.allclose(z, probe.z0 + s * (probe.z1 - probe.z0), atol=1e-12)):
        raise RuntimeError(f"{path}: sample points out of order")
    segments = []
    for a, b in probe.active:
        lo, hi = min(a, b), max(a, b)
        sel = (z >= lo - 1e-12) & (z <= hi + 1e-12)
        segments.append(SegmentMean(float(a), float(b), float(np.sum(w[sel] * h[sel]) / np.sum(w[sel]))))
    return ProbeMean(name=probe.name, mean_h=float(np.sum(w * h) / np.sum(w)), segments=tuple(segments),
                     r=r, z=z, weight=w, h=h)


def _read_global(path: Path) -> float:
    values = path.read_text(encoding="utf-8").split()
    return float(values[-1])


# --------------------------------------------------------------------------------------------- convergence


@dataclass(frozen=True)
class Extrapolation:
    """One quantity over a mesh series: its values at each mesh-size factor, the observed order, the limit.

    `order` is p of the least-squares fit v(f) ≈ v∞ + C·f^p over all levels, and `value` that fit's v∞.
    Unstructured meshes made afresh at each factor add a mesh-to-mesh scatter to the smooth error; where
    the fit does not rise above that scatter (its residual more than a quarter of the change it fits,
    or p at the ends of [0.5, 5]) there is no asymptotic range to extrapolate from: `order` is nan and
    `value` the finest level's. `error` estimates |value − exact|: the larger of the extrapolation's
    correction to the finest level, twice the fit's RMS residual, and (no order) 1.25 times the largest
    change among the three finest levels.
    """

    name: str
    factors: tuple[float, ...]
    values: tuple[float, ...]
    order: float
    value: float
    error: float

    @property
    def relative_error(self) -> float:
        return self.error / abs(self.value) if self.value else math.inf


def richardson(name: str, factors: Sequence[float], values: Sequence[float]) -> Extrapolation:
    """Observed order, extrapolated value and error estimate of `values` on mesh-size `factors` (coarse to
    fine, at least three levels)."""
    f = np.asarray(factors, dtype=float)
    v = np.asarray(values, dtype=float)
    if len(f) < 3 or np.any(np.diff(f) >= 0):
        raise ValueError("richardson needs at least three strictly decreasing mesh-size factors")
    orders = np.linspace(0.5, 5.0, 451)  # quadratic elements show at most p = 4 (functionals, superconvergent)
    fits = [_fit(f, v, p) for p in orders]
    k = int(np.argmin([rms for _, _, rms in fits]))
    limit, coefficient, rms = fits[k]
    change = abs(coefficient) * abs(f[0] ** orders[k] - f[-1] ** orders[k])
    scatter = float(np.max(np.abs(np.diff(v[-3:]))))
    if k in (0, len(orders) - 1) or rms > 0.25 * change:
        return Extrapolation(name, tuple(f), tuple(v), math.nan, float(v[-1]), max(1.25 * scatter, 2 * rms))
    return Extrapolation(name, tuple(f), tuple(v), float(orders[k]), limit, max(abs(limit - v[-1]), 2 * rms))


def _fit(f: np.ndarray, v: np.ndarray, p: float) -> tuple[float, float, float]:
    """(v∞, C, RMS residual) of the least-squares fit v = v∞ + C·f^p."""
    design = np.column_stack([np.ones_like(f), f**p])
    (limit, coefficient), *_ = np.linalg.lstsq(design, v, rcond=None)
    rms = float(np.sqrt(np.mean((design @ [limit, coefficient] - v) ** 2)))
    return float(limit), float(coefficient), rms


@dataclass(frozen=True)
class ConvergenceSeries:
    """GetDP solves of one problem on a series of mesh-size factors and the extrapolated quantities."""

    results: tuple[GetdpResult, ...]
    quantities: dict[str, Extrapolation]

    def reference(self, name: str) -> float:
        """The Richardson limit of quantity `name` (see `GetdpResult.quantities` for the names)."""
        return self.quantities[name].value

    def table(self) -> str:
        """The series as text: one line per quantity with its values, order, limit and error."""
        factors = self.results[0].mesh_size_factor, *(r.mesh_size_factor for r in self.results[1:])
        head = "quantity".ljust(18) + "".join(f"f={f:<12.4g}" for f in factors) + "order   limit          ±error (rel)"
        rows = [head]
        for q in self.quantities.values():
            rows.append(q.name.ljust(18) + "".join(f"{x:<14.8g}" for x in q.values)
                        + f"{q.order:<8.3g}{q.value:<15.9g}{q.error:.2g} ({q.relative_error:.1e})")
        dofs = ", ".join(f"{r.unknowns}" for r in self.results)
        times = ", ".join(f"{r.mesh_time + r.solve_time:.1f}" for r in self.results)
        rows.append(f"unknowns: {dofs}; wall time (s): {times}")
        return "\n".join(rows)


def convergence_series(
    geometry: Geometry,
    materials: Mapping[str, Material],
    currents: Sequence[float] | Mapping[str, float],
    factors: Sequence[float] = (2.0 * math.sqrt(2.0), 2.0, math.sqrt(2.0), 1.0),
    order: int = 2,
    workdir: str | Path | None = None,
    nested: bool = False,
    jobs: int = 2,
) -> ConvergenceSeries:
    """`solve_getdp` on each mesh-size factor (coarse to fine) and `richardson` on every quantity.

    Each level is meshed afresh from the scaled size field; with `nested` the coarsest mesh is split into
    four once per halving of the factor instead (the factors must then halve from level to level), so
    that every finer mesh contains the coarser ones. `jobs` levels run at once (GetDP uses one core).
    """
    def level(k: int) -> GetdpResult:
        where = None if workdir is None else Path(workdir) / f"level_{k}"
        if not nested:
            return solve_getdp(geometry, materials, currents, mesh_size_factor=factors[k], order=order, workdir=where)
        refine = round(math.log2(factors[0] / factors[k]))
        if not math.isclose(factors[0] / 2**refine, factors[k], rel_tol=1e-9):
            raise ValueError(f"nested levels halve the factor: {factors[k]} is not {factors[0]} / 2^n")
        return solve_getdp(geometry, materials, currents, mesh_size_factor=factors[0], refine=refine, order=order,
                           workdir=where)

    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:  # the finest (slowest) level starts first
        results = list(reversed(list(pool.map(level, reversed(range(len(factors)))))))
    names = list(results[0].quantities())
    quantities = {n: richardson(n, factors, [r.quantities()[n] for r in results]) for n in names}
    return ConvergenceSeries(tuple(results), quantities)
