"""The FEMM problem: a `Geometry` and its materials as flat data in FEMM's units (mm, A, MS/m).

What FEMM is given:

- the planar arrangement of every visible region outline (regions drawn later
  cover earlier ones, as in `Geometry.effective_polygons`), with each node and
  segment once;
- one block label per visible piece, with its material (B–H points for
  nonlinear ones), a mesh size (a fraction of the piece's width: ``gap_cells``
  elements across a fluid piece, ``min_cells`` across others, at most
  ``h_max``; ``h_far`` in the air) and, for windings, the coil's series circuit
  and the signed turns;
- the open boundary: a semicircle of radius R about the valve's middle on the
  axis with the mixed condition (1/μ0)∂A/∂n + c0·A = 0, c0 = 2/(μ0 R), which is
  exact for the dipole term that dominates far from a valve. R is 1.2 × the
  circumradius of the config's box, so FEMM's air contains the built-in
  solver's and no region touches the arc. ``FemmOptions(boundary="box")``
  instead sets A = 0 on that box, the built-in solver's own problem;
- the probe and steel-part sample points, and the stepped currents of the
  incremental inductance.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, box
from shapely.ops import polylabel

from ...base.errors import MrvalveError
from ...base.units import MU0
from ...geometry.model import Geometry, Probe
from ...materials.library import Material
from ...materials.wires import copper_resistivity
from ..grid import GridSettings

MM = 1e-3
_GRID = 1e-6  # mm: coordinates are snapped to this grid before noding
_NODE_TOL = 1e-6  # FEMM merges nodes closer than this × the bounding-box diagonal
_OPEN_MARGIN = 1.2  # open boundary radius / the config box's circumradius


@dataclass(frozen=True)
class FemmOptions:
    """How the FEMM problem is set up and sampled (lengths in m)."""

    boundary: str = "open"  # "open": semicircle with the dipole condition; "box": A = 0 on the config's box
    gap_cells: int = 6  # mesh elements across each fluid piece
    probe_step: float = 1e-4  # m between probe samples
    part_samples: int = 600  # about this many |B| samples per steel part
    inductance_step: float = 0.01  # relative current step of the central difference ∂λ/∂I

    def __post_init__(self) -> None:
        if self.boundary not in ("open", "box"):
            raise MrvalveError(f"FEMM boundary must be 'open' or 'box', not {self.boundary!r}")
        if self.gap_cells < 1 or self.part_samples < 1:
            raise MrvalveError("FEMM gap_cells and part_samples must be at least 1")
        if not (self.probe_step > 0 and 0 < self.inductance_step < 0.5):
            raise MrvalveError("FEMM probe_step must be positive and inductance_step in (0, 0.5)")


# -- the problem as flat data (mm) ---------------------------------------------------
@dataclass(frozen=True)
class FemmLabel:
    """One block label: a point inside one visible piece and its block properties (mm)."""

    r: float
    z: float
    material: str
    meshsize: float  # mm; 0 with automesh
    circuit: str  # "<None>" or a coil name
    turns: int  # signed: negative reverses the current
    group: int  # region index + 1; 0 for the background


@dataclass(frozen=True)
class FemmMaterial:
    """A FEMM material: linear `mu`, or B–H points (B in T, H in A/m) with mu = 1."""

    name: str
    mu: float
    sigma: float  # MS/m
    lamtype: int  # 0 plain, 3 magnet wire
    strands: int
    wire_d: float  # mm
    bh: tuple[tuple[float, float], ...]  # (B, H) pairs, (0, 0) left out


@dataclass(frozen=True)
class FemmSamples:
    """Points where FEMM is asked for the field: (n, 3) of r, z (mm) and a weight."""

    tag: str
    name: str
    points: np.ndarray  # probes: weight = length (mm); parts: weight = volume (mm³)


@dataclass(frozen=True)
class FemmProblem:
    """Everything the Lua prelude holds, in FEMM's units (mm, A, MS/m)."""

    nodes: np.ndarray  # (n, 2) r, z
    segments: np.ndarray  # (m, 3) node i, node j (0-based), on the outer boundary (0/1)
    boundary: str
    radius: float  # mm, the open boundary's radius (0 for "box")
    z_centre: float  # mm
    arc_nodes: tuple[int, int]  # 0-based nodes where the open boundary's arc meets the axis (-1 for "box")
    c0: float  # mixed-condition coefficient (FEMM's SI units, 1/(H/m·m))
    materials: tuple[FemmMaterial, ...]
    circuits: tuple[tuple[str, float], ...]  # (coil name, current A)
    labels: tuple[FemmLabel, ...]
    probes: tuple[FemmSamples, ...]
    parts: tuple[FemmSamples, ...]
    steps: tuple[tuple[str, int, float], ...]  # (tag, coil index, current A)


def build_problem(
    geometry: Geometry,
    materials: Mapping[str, Material],
    currents: Sequence[float],
    grid: GridSettings | None = None,
    options: FemmOptions | None = None,
) -> FemmProblem:
    """The FEMM model of `geometry` at coil `currents` (A, in coil order)."""
    options = options or FemmOptions()
    grid = grid or GridSettings()
    currents = _checked_currents(geometry, currents)
    for name in {geometry.background, *(reg.material for reg in geometry.regions)}:
        if name not in materials:
            raise MrvalveError(f"material {name!r} of the geometry is not among the materials given")
    domain, lines, radius, zc = _domain(geometry, options.boundary)
    pieces = _pieces(geometry, domain)
    for k, piece in pieces:
        if k >= 0:  # the air's outline is made of region outlines and the domain's own
            lines.extend(_rings(piece))
    nodes, segments = _arrangement(lines)
    on_box = _on_box(nodes, segments, geometry) if options.boundary == "box" else np.zeros(len(segments), int)
    _check_resolvable(nodes, segments)
    labels = _labels(geometry, materials, pieces, grid, options)
    return FemmProblem(
        nodes=nodes,
        segments=np.column_stack([segments, on_box]),
        boundary=options.boundary,
        radius=radius,
        z_centre=zc,
        arc_nodes=_arc_nodes(nodes, radius, zc) if options.boundary == "open" else (-1, -1),
        c0=2.0 / (MU0 * radius * MM) if options.boundary == "open" else 0.0,
        materials=_femm_materials(geometry, materials),
        circuits=tuple((c.name, float(i)) for c, i in zip(geometry.coils, currents, strict=True)),
        labels=labels,
        probes=tuple(_probe_samples(p, k, options) for k, p in enumerate(geometry.probes)),
        parts=_part_samples(geometry, materials, options),
        steps=_steps(currents, options.inductance_step),
    )


def _checked_currents(geometry: Geometry, currents: Sequence[float]) -> np.ndarray:
    amps = np.asarray(currents, dtype=float).ravel()
    if len(amps) != len(geometry.coils):
        raise MrvalveError(f"{len(amps)} currents given for {len(geometry.coils)} coils")
    if not np.all(np.isfinite(amps)):
        raise MrvalveError("the coil currents must be finite numbers of amps")
    return amps


def _scaled(geom: shapely.Geometry) -> shapely.Geometry:
    """Metres → mm."""
    return shapely.transform(geom, lambda xy: xy / MM)


def _domain(geometry: Geometry, boundary: str) -> tuple[Polygon, list[LineString], float, float]:
    """The FEMM domain (mm) as a polygon, the lines of its outline, its radius and centre."""
    r_max, z_min, z_max = (v / MM for v in geometry.box)
    if boundary == "box":
        outline = box(0.0, z_min, r_max, z_max)
        return outline, [LineString(outline.exterior.coords)], 0.0, 0.0
    zc = 0.5 * (z_min + z_max)
    radius = float(np.round(_OPEN_MARGIN * math.hypot(r_max, 0.5 * (z_max - z_min)), 3))
    theta = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 721)
    arc = np.column_stack([radius * np.cos(theta), zc + radius * np.sin(theta)])
    arc[[0, -1], 0] = 0.0
    axis = LineString([(0.0, zc - radius), (0.0, zc + radius)])
    return Polygon(arc), [axis], radius, zc


def _pieces(geometry: Geometry, domain: Polygon) -> list[tuple[int, Polygon]]:
    """Visible pieces (mm) with their region index; −1 for background air."""
    out: list[tuple[int, Polygon]] = []
    for k, (_, visible) in enumerate(geometry.effective_polygons()):
        out.extend((k, p) for p in _polygons(_scaled(visible)))
    covered = shapely.union_all([_scaled(reg.polygon) for reg in geometry.regions])
    out.extend((-1, p) for p in _polygons(domain.difference(covered)))
    return out


def _polygons(geom: shapely.Geometry) -> list[Polygon]:
    return [p for p in shapely.get_parts(geom) if p.geom_type == "Polygon" and p.area > 1e-9]


def _rings(poly: Polygon) -> list[LineString]:
    return [LineString(poly.exterior.coords), *(LineString(r.coords) for r in poly.interiors)]


def _arrangement(lines: list[LineString]) -> tuple[np.ndarray, np.ndarray]:
    """Unique nodes (n, 2) and segments (m, 2) of the noded union of `lines` (mm)."""
    noded = shapely.union_all(shapely.set_precision(lines, _GRID), grid_size=_GRID)
    pairs = []
    for part in shapely.get_parts(noded):
        xy = np.round(shapely.get_coordinates(part), 6)
        pairs.extend(zip(map(tuple, xy[:-1]), map(tuple, xy[1:]), strict=True))
    points = sorted({p for pair in pairs for p in pair})
    index = {p: k for k, p in enumerate(points)}
    segs = sorted({tuple(sorted((index[a], index[b]))) for a, b in pairs if index[a] != index[b]})
    nodes = np.array(points, dtype=float)
    nodes[:, 0] = np.maximum(nodes[:, 0], 0.0)
    return nodes, np.array(segs, dtype=np.int64).reshape(-1, 2)


def _on_box(nodes: np.ndarray, segments: np.ndarray, geometry: Geometry) -> np.ndarray:
    """1 for segments on the box's outer sides (r = r_max, z = z_min, z = z_max)."""
    r_max, z_min, z_max = (v / MM for v in geometry.box)
    a, b = nodes[segments[:, 0]], nodes[segments[:, 1]]
    tol = 10 * _GRID
    side = (
        (np.abs(a[:, 0] - r_max) < tol) & (np.abs(b[:, 0] - r_max) < tol)
        | (np.abs(a[:, 1] - z_min) < tol) & (np.abs(b[:, 1] - z_min) < tol)
        | (np.abs(a[:, 1] - z_max) < tol) & (np.abs(b[:, 1] - z_max) < tol)
    )
    return side.astype(int)


def _arc_nodes(nodes: np.ndarray, radius: float, zc: float) -> tuple[int, int]:
    ends = np.array([[0.0, zc - radius], [0.0, zc + radius]])
    d = np.hypot(*(nodes[None, :, :] - ends[:, None, :]).transpose(2, 0, 1))
    return int(np.argmin(d[0])), int(np.argmin(d[1]))


def _check_resolvable(nodes: np.ndarray, segments: np.ndarray) -> None:
    """Refuse features FEMM would merge: nodes, or a node and a segment, closer than its tolerance."""
    span = nodes.max(axis=0) - nodes.min(axis=0)
    tol = 2 * _NODE_TOL * float(np.hypot(*span))
    points = shapely.points(nodes)
    near = shapely.STRtree(points).query(points, predicate="dwithin", distance=tol)
    pairs = near[:, near[0] < near[1]]
    if pairs.size:
        a, b = nodes[pairs[0, 0]], nodes[pairs[1, 0]]
        raise MrvalveError(
            f"geometry points ({a[0]:g}, {a[1]:g}) and ({b[0]:g}, {b[1]:g}) mm are closer than FEMM's "
            f"node tolerance ({tol:.2g} mm); align or separate them"
        )
    lines = shapely.linestrings(nodes[segments].reshape(-1, 2), indices=np.repeat(np.arange(len(segments)), 2))
    node, seg = shapely.STRtree(lines).query(points, predicate="dwithin", distance=tol)
    stray = (segments[seg, 0] != node) & (segments[seg, 1] != node)
    if np.any(stray):
        r, z = nodes[node[np.argmax(stray)]]
        raise MrvalveError(
            f"geometry point ({r:g}, {z:g}) mm lies within FEMM's node tolerance ({tol:.2g} mm) of an edge "
            "it is not on; align or separate them"
        )


def _winding_of(geometry: Geometry) -> dict[str, tuple[str, int, int]]:
    """Region name → (coil name, turns, polarity) of the winding that fills it."""
    out: dict[str, tuple[str, int, int]] = {}
    for coil in geometry.coils:
        for w in coil.windings:
            if w.region in out:
                raise MrvalveError(
                    f"region {w.region!r} is wound by two coils; FEMM gives a region one circuit only"
                )
            out[w.region] = (coil.name, w.turns, w.polarity)
    return out


def _labels(
    geometry: Geometry,
    materials: Mapping[str, Material],
    pieces: list[tuple[int, Polygon]],
    grid: GridSettings,
    options: FemmOptions,
) -> tuple[FemmLabel, ...]:
    """One label per visible piece: material (the coil's wire for windings), mesh size, circuit, turns."""
    windings = _winding_of(geometry)
    visible = {geometry.regions[k].name for k, _ in pieces if k >= 0}
    for coil in geometry.coils:
        for w in coil.windings:
            if w.region not in visible:
                raise MrvalveError(f"coil {coil.name!r}: region {w.region!r} is covered by later regions")
    shares = _turn_shares(pieces)
    labels = []
    for n, (k, piece) in enumerate(pieces):
        reg = geometry.regions[k] if k >= 0 else None
        material = reg.material if reg else geometry.background
        size = _mesh_size(piece, materials[material].kind == "fluid", reg is not None, grid, options)
        circuit, turns = "<None>", 1
        if reg is not None and reg.name in windings:
            coil, total, polarity = windings[reg.name]
            circuit, material = coil, _wire_name(coil)
            turns = polarity * _share(total, shares[n])
        point = _label_point(piece, reg.name if reg else "background")
        labels.append(FemmLabel(
            r=round(point.x, 6), z=round(point.y, 6), material=material, meshsize=float(f"{size:.4g}"),
            circuit=circuit, turns=int(turns), group=k + 1,
        ))
    return tuple(labels)


def _turn_shares(pieces: list[tuple[int, Polygon]]) -> list[tuple[float, float]]:
    """For each piece, (share of its region's visible area before it, share up to and including it)."""
    total: dict[int, float] = {}
    for k, p in pieces:
        total[k] = total.get(k, 0.0) + p.area
    done: dict[int, float] = {}
    out = []
    for k, p in pieces:
        before = done.get(k, 0.0)
        done[k] = before + p.area
        out.append((before / total[k], done[k] / total[k]))
    return out


def _share(turns: int, bounds: tuple[float, float]) -> int:
    """Whole turns of a winding split over its pieces by area; the shares add up to `turns`."""
    lo, hi = bounds
    return round(turns * hi) - round(turns * lo)


def _mesh_size(piece: Polygon, fluid: bool, in_region: bool, grid: GridSettings, options: FemmOptions) -> float:
    """Element size (mm): a fraction of the piece's width 2A/P, at most h_max (h_far in the air)."""
    width = 2.0 * piece.area / piece.length
    if fluid:
        return min(grid.h_max / MM, width / options.gap_cells)
    cap = (grid.h_max if in_region else grid.h_far) / MM
    return min(cap, width / grid.min_cells)


def _label_point(piece: Polygon, name: str) -> shapely.Point:
    """The point of `piece` farthest from its outline (mm)."""
    width = 2.0 * piece.area / piece.length
    point = polylabel(piece, tolerance=width / 100)
    if not piece.contains(point) or piece.boundary.distance(point) < 10 * _GRID:
        raise MrvalveError(f"a piece of region {name!r} is too thin to place a FEMM block label in")
    return point


def _wire_name(coil: str) -> str:
    return f"mrvalve_wire_{coil}"


def _femm_materials(geometry: Geometry, materials: Mapping[str, Material]) -> tuple[FemmMaterial, ...]:
    used = dict.fromkeys([geometry.background, *(reg.material for reg in geometry.regions)])
    out = []
    for name in used:
        mat = materials[name]
        bh = tuple((b, h) for h, b in (mat.bh_points or ()) if h > 0)
        out.append(FemmMaterial(name, mat.mu_r if mat.is_linear else 1.0, mat.conductivity / 1e6, 0, 0, 0.0, bh))
    for coil in geometry.coils:
        if _wire_name(coil.name) in used:
            raise MrvalveError(f"material name {_wire_name(coil.name)!r} is reserved for coil {coil.name!r}")
        sigma = 1.0 / copper_resistivity(coil.temperature_c) / 1e6
        out.append(FemmMaterial(_wire_name(coil.name), 1.0, sigma, 3, 1, coil.wire.bare_diameter / MM, ()))
    return tuple(out)


def _probe_samples(probe: Probe, k: int, options: FemmOptions) -> FemmSamples:
    """Midpoints of equal steps along the probe, split at the active-segment ends."""
    n = max(20, math.ceil(probe.length / options.probe_step))
    t = np.linspace(0.0, 1.0, n + 1)
    dz = probe.z1 - probe.z0
    if abs(probe.r1 - probe.r0) < 1e-12 and abs(dz) > 0:
        ends = [(z - probe.z0) / dz for seg in probe.active for z in seg]
        t = np.unique(np.clip(np.concatenate([t, ends]), 0.0, 1.0))
    mid = 0.5 * (t[1:] + t[:-1])
    r = probe.r0 + mid * (probe.r1 - probe.r0)
    z = probe.z0 + mid * dz
    pts = np.column_stack([r / MM, z / MM, np.diff(t) * probe.length / MM])
    return FemmSamples(f"p{k + 1}", probe.name, pts)


def _part_samples(
    geometry: Geometry, materials: Mapping[str, Material], options: FemmOptions
) -> tuple[FemmSamples, ...]:
    """Cell centres of a regular grid over each steel part's visible area, volume 2πr·s² (mm³)."""
    out = []
    for k, (reg, visible) in enumerate(geometry.effective_polygons()):
        if not materials[reg.material].is_magnetic or visible.area <= 0:
            continue
        part = _scaled(visible)
        minx, miny, maxx, maxy = part.bounds
        step = math.sqrt(part.area / options.part_samples)
        for _ in range(8):
            rs = np.arange(minx + step / 2, maxx, step)
            zs = np.arange(miny + step / 2, maxy, step)
            rr, zz = (a.ravel() for a in np.meshgrid(rs, zs))
            inside = shapely.contains_xy(part, rr, zz)
            if inside.sum() >= min(20, options.part_samples):
                break
            step /= 2
        if np.any(inside):
            rr, zz = rr[inside], zz[inside]
            pts = np.column_stack([rr, zz, 2 * np.pi * rr * step * step])
        else:  # a sliver: one point standing for all of it
            p = part.representative_point()
            pts = np.array([[p.x, p.y, 2 * np.pi * part.centroid.x * part.area]])
        out.append(FemmSamples(f"s{k + 1}", reg.name, pts))
    return tuple(out)


def _steps(currents: np.ndarray, rel: float) -> tuple[tuple[str, int, float], ...]:
    """Each coil's current stepped up and down by `rel` of its own (or the largest) current."""
    scale = float(np.max(np.abs(currents))) if len(currents) and np.any(currents) else 1.0
    out = []
    for k, i in enumerate(currents):
        delta = rel * (abs(i) if i != 0 else scale)
        out.append((f"c{k + 1}+", k, float(i + delta)))
        out.append((f"c{k + 1}-", k, float(i - delta)))
    return tuple(out)

