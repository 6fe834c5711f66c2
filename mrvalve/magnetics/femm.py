"""The FEMM 4.2 backend (``femm``): render the Lua script, run FEMM, read its results.

The Lua in ``femm_lua/valve.lua`` (at the repository root, next to the
``mrvalve`` package) is the one description of how the problem is built,
solved and post-processed. Python only turns a `Geometry` into flat data, a
prelude of Lua table constructors in FEMM's units (mm), runs the script and
parses the results file it writes into the same `FieldSolution` the built-in
solver returns.

The problem given to FEMM:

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
  instead sets A = 0 on that box, the built-in solver's own problem.

Lengths are in mm inside the Lua and the results file and in metres
everywhere else.
"""

from __future__ import annotations

import contextlib
import importlib.util
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, box
from shapely.ops import polylabel

from ..coil import copper_resistivity
from ..design import Design, with_currents
from ..errors import MrvalveError
from ..geometry.model import Geometry, Probe
from ..materials import Material
from ..units import MU0
from ..version import __version__
from .fields import part_saturation
from .grid import GridSettings
from .solution import FieldSolution, PartSaturation, ProbeResult, SegmentResult, SolverInfo

MM = 1e-3
LUA_DIR = Path(__file__).resolve().parents[2] / "femm_lua"
"""The Lua templates: ``femm_lua/`` at the repository root (found relative to the package)."""

SENTINEL = "END mrvalve"
RESULTS_HEADER = "mrvalve-femm-results 1"
ENV_VAR = "MRVALVE_FEMM"
FEMM_PRECISION = 1e-8  # mi_probdef's solver precision (the smallest FEMM accepts)
_GRID = 1e-6  # mm: coordinates are snapped to this grid before noding
_NODE_TOL = 1e-6  # FEMM merges nodes closer than this × the bounding-box diagonal
_ARC_MAXSEG = 2.0  # degrees per element along the open boundary's arc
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


# -- rendering -------------------------------------------------------------------------
def render_lua(
    model: Design | Geometry,
    currents: Sequence[float],
    results_path: str,
    *,
    materials: Mapping[str, Material] | None = None,
    fem_path: str | None = None,
    options: FemmOptions | None = None,
    quit_at_end: bool = True,
) -> str:
    """The complete FEMM script for `model` (a `Design`, or a `Geometry` with `materials`).

    `currents` are in A in coil order. `results_path` and `fem_path` (default:
    ``valve.fem`` beside the results) are written into the script as FEMM
    will see them, so give absolute paths: FEMM's working folder is its own.
    The script runs by hand as ``femm.exe -lua-script=valve.lua`` and closes
    FEMM at its end unless `quit_at_end` is False.
    """
    geometry, materials, grid = _model_parts(model, materials)
    problem = build_problem(geometry, materials, currents, grid, options)
    fem_path = fem_path or _sibling(results_path, "valve.fem")
    header = (
        f"-- mrvalve {__version__}: FEMM 4.2 magnetostatic model of {_comment(geometry.name)}\n"
        "-- Run: femm.exe -lua-script=valve.lua (or xfemm's femmcli --lua-script=valve.lua).\n"
        "-- Lua 4.0 (FEMM's dialect); lengths in mm. Generated: edit the config, not this file.\n\n"
    )
    return header + render_prelude(problem, results_path, fem_path, quit_at_end) + "\n" + driver_text()


def _model_parts(
    model: Design | Geometry, materials: Mapping[str, Material] | None
) -> tuple[Geometry, Mapping[str, Material], GridSettings]:
    if isinstance(model, Geometry):
        if materials is None:
            raise MrvalveError("render_lua needs the materials when it is given a Geometry")
        return model, materials, GridSettings()
    return model.geometry, model.materials, model.settings.grid


def driver_text() -> str:
    """The Lua driver ``femm_lua/valve.lua``."""
    path = LUA_DIR / "valve.lua"
    if not path.is_file():
        raise MrvalveError(f"the FEMM Lua templates are missing ({path}); install mrvalve from its source tree")
    return path.read_text("utf-8")


def _sibling(path: str, name: str) -> str:
    cut = max(path.rfind("/"), path.rfind("\\"))
    return path[: cut + 1] + name


def _comment(text: str) -> str:
    return " ".join(str(text).split())


def _lua_str(text: str) -> str:
    """A double-quoted Lua string; bytes outside printable ASCII as decimal escapes."""
    out = []
    for byte in str(text).encode("utf-8"):
        ch = chr(byte)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= byte < 127:
            out.append(ch)
        else:
            out.append(f"\\{byte:03d}")
    return '"' + "".join(out) + '"'


def _lua_num(x: float) -> str:
    x = float(x)
    if not math.isfinite(x):
        raise MrvalveError(f"a non-finite number ({x}) cannot be written into the FEMM script")
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


def _lua_rows(rows) -> str:
    """{{a, b}, {c, d}} with one row per line."""
    body = ",\n".join("  {" + ", ".join(_lua_num(v) for v in row) + "}" for row in rows)
    return "{\n" + body + "\n}" if body else "{}"


def _lua_record(fields: dict) -> str:
    parts = []
    for key, value in fields.items():
        if isinstance(value, str):
            parts.append(f"{key} = {_lua_str(value)}")
        elif isinstance(value, list | tuple | np.ndarray):
            parts.append(f"{key} = {_lua_rows(value)}")
        else:
            parts.append(f"{key} = {_lua_num(value)}")
    return "{" + ", ".join(parts) + "}"


def _lua_list(name: str, records: list[dict]) -> str:
    body = ",\n".join("  " + _lua_record(r) for r in records)
    return f"{name} = {{\n{body}\n}}\n" if body else f"{name} = {{}}\n"


def render_prelude(problem: FemmProblem, results_path: str, fem_path: str, quit_at_end: bool = True) -> str:
    """The data prelude: MRV_* globals of plain table constructors (mm, A, MS/m)."""
    seg_rows = [(int(i) + 1, int(j) + 1, int(b)) for i, j, b in problem.segments]
    out = [
        f"MRV_RESULTS = {_lua_str(results_path)}\n",
        f"MRV_FEM = {_lua_str(fem_path)}\n",
        f"MRV_QUIT = {1 if quit_at_end else 0}\n",
        f"MRV_NODES = {_lua_rows(problem.nodes)}\n",
        f"MRV_SEGMENTS = {_lua_rows(seg_rows)}\n",
        "MRV_BOUNDARY = " + _lua_record({
            "kind": problem.boundary, "name": "mrvalve_outer", "bdry_format": 2 if problem.boundary == "open" else 0,
            "c0": problem.c0, "radius": problem.radius, "zc": problem.z_centre, "maxseg": _ARC_MAXSEG,
            "lo": problem.arc_nodes[0] + 1, "hi": problem.arc_nodes[1] + 1,
        }) + "\n",
        _lua_list("MRV_MATERIALS", [
            {"name": m.name, "mu": m.mu, "sigma": m.sigma, "lamtype": m.lamtype, "strands": m.strands,
             "wire_d": m.wire_d, "bh": m.bh}
            for m in problem.materials
        ]),
        _lua_list("MRV_CIRCUITS", [
            {"tag": f"c{k + 1}", "name": name, "current": i} for k, (name, i) in enumerate(problem.circuits)
        ]),
        _lua_list("MRV_LABELS", [
            {"r": b.r, "z": b.z, "material": b.material, "automesh": 0, "meshsize": b.meshsize,
             "circuit": b.circuit, "turns": b.turns, "group": b.group}
            for b in problem.labels
        ]),
        _lua_list("MRV_PROBES", [{"tag": s.tag, "name": s.name, "points": _rounded(s.points)} for s in problem.probes]),
        _lua_list("MRV_PARTS", [{"tag": s.tag, "name": s.name, "points": _rounded(s.points)} for s in problem.parts]),
        _lua_list("MRV_STEPS", [{"tag": t, "coil": k + 1, "current": i} for t, k, i in problem.steps]),
    ]
    return "".join(out)


def _rounded(points: np.ndarray) -> np.ndarray:
    """Sample coordinates to 1 nm and weights to 12 significant digits, for a compact script."""
    out = points.copy()
    out[:, :2] = np.round(out[:, :2], 6)
    out[:, 2] = [float(f"{w:.12g}") for w in out[:, 2]]
    return out


# -- results ----------------------------------------------------------------------------
@dataclass(frozen=True)
class FemmResults:
    """The results file as read, before it is matched to a geometry (FEMM's units)."""

    names: dict[str, str]  # tag → coil / probe / part name
    solves: dict[str, dict[str, tuple[float, float, float]]]  # solve tag → circuit tag → (I A, V V, λ Wb)
    energy: float  # J
    coenergy: float  # J
    mesh_nodes: int  # 0 where FEMM did not tell
    samples: dict[str, np.ndarray]  # probe/part tag → (n, 7): r, z (mm), weight, B_r, B_z (T), H_r, H_z (A/m)


def read_results(text: str) -> FemmResults:
    """Read a results file written by ``valve.lua``; it must end with the sentinel line."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if not lines or not lines[0].startswith(RESULTS_HEADER):
        raise MrvalveError("the FEMM results file does not start with the mrvalve header; it is not valve.lua's")
    if lines[-1] != SENTINEL:
        raise MrvalveError(
            f"the FEMM results file stops after {len(lines)} lines without its {SENTINEL!r} line: "
            "FEMM stopped part-way (a script or solver error)"
        )
    names: dict[str, str] = {}
    solves: dict[str, dict[str, tuple[float, float, float]]] = {}
    samples: dict[str, list[list[float]]] = {}
    energy = coenergy = math.nan
    mesh = 0
    current = None
    for n, line in enumerate(lines[1:-1], start=2):
        key, _, rest = line.partition(" ")
        try:
            if key == "NAME":
                tag, _, name = rest.partition(" ")
                names[tag] = name
            elif key == "SOLVE":
                current = solves.setdefault(rest, {})
            elif key == "CIRCUIT" and current is not None:
                tag, *vals = rest.split()
                current[tag] = tuple(_floats(vals, 3))
            elif key == "ENERGY":
                energy, coenergy = _floats(rest.split(), 2)
            elif key == "MESH":
                mesh = int(_floats(rest.split()[:1], 1)[0])
            elif key in ("PROBE", "PART"):
                tag, *vals = rest.split()
                samples.setdefault(tag, []).append(_floats(vals, 7))
            else:
                raise ValueError(key)
        except ValueError:
            raise MrvalveError(f"line {n} of the FEMM results file is malformed: {line[:80]!r}") from None
    if "base" not in solves:
        raise MrvalveError("the FEMM results file has no base solution")
    return FemmResults(names, solves, energy, coenergy, mesh,
                       {tag: np.array(rows, dtype=float) for tag, rows in samples.items()})


def _floats(tokens: list[str], n: int) -> list[float]:
    if len(tokens) != n:
        raise ValueError("field count")
    return [float(t) for t in tokens]


def parse_results(
    text: str, geometry: Geometry, materials: Mapping[str, Material], wall_time: float = 0.0
) -> FieldSolution:
    """The `FieldSolution` of a results file written by the script for `geometry`.

    Probes and saturation come from FEMM's field at the sample points (H from
    FEMM's own B–H curves); the incremental inductance from central
    differences of the stepped solves. `SolverInfo.iterations` counts FEMM
    solves, `unknowns` FEMM's mesh nodes (0 where the build does not tell),
    and `residual` is FEMM's solver precision; `wall_time` (s) is the run's.
    """
    res = read_results(text)
    coils = [c.name for c in geometry.coils]
    for k, name in enumerate(coils):
        if res.names.get(f"c{k + 1}") != name:
            raise MrvalveError(f"the FEMM results do not belong to this valve (no coil {name!r} in them)")
    base = res.solves["base"]
    tags = [f"c{k + 1}" for k in range(len(coils))]
    currents = np.array([_circuit(base, t)[0] for t in tags])
    flux = np.array([_circuit(base, t)[2] for t in tags])
    return FieldSolution(
        coil_names=tuple(coils),
        currents=currents,
        flux_linkage=flux,
        inductance_incremental=_inductance(res, tags),
        energy=res.energy,
        coenergy=res.coenergy,
        probes=tuple(_probe(res, f"p{k + 1}", p) for k, p in enumerate(geometry.probes)),
        saturation=_saturation(res, geometry, materials),
        solver=SolverInfo(
            backend="femm",
            grid_shape=(0, 0),
            unknowns=res.mesh_nodes,
            iterations=len(res.solves),
            residual=FEMM_PRECISION,
            wall_time=wall_time,
            converged=True,
        ),
        field=None,
    )


def _circuit(solve: dict, tag: str) -> tuple[float, float, float]:
    if tag not in solve or not all(math.isfinite(v) for v in solve[tag]):
        raise MrvalveError(f"the FEMM results lack the current or flux linkage of circuit {tag}")
    return solve[tag]


def _inductance(res: FemmResults, tags: list[str]) -> np.ndarray:
    """∂λ_j/∂I_k by central differences of the stepped solves."""
    n = len(tags)
    out = np.empty((n, n))
    for k, tag in enumerate(tags):
        up, down = res.solves.get(f"{tag}+"), res.solves.get(f"{tag}-")
        if up is None or down is None:
            raise MrvalveError(f"the FEMM results lack the stepped solves of circuit {tag}")
        d_i = _circuit(up, tag)[0] - _circuit(down, tag)[0]
        for j, other in enumerate(tags):
            out[j, k] = (_circuit(up, other)[2] - _circuit(down, other)[2]) / d_i
    return out


def _samples(res: FemmResults, tag: str, what: str) -> np.ndarray:
    rows = res.samples.get(tag)
    if rows is None or not len(rows):
        raise MrvalveError(f"the FEMM results have no samples of {what}")
    bad = ~np.all(np.isfinite(rows), axis=1)
    if np.any(bad):
        r, z = rows[np.argmax(bad), :2]
        raise MrvalveError(f"{what}: FEMM has no field at ({r:g}, {z:g}) mm, outside its mesh")
    return rows


def _probe(res: FemmResults, tag: str, probe: Probe) -> ProbeResult:
    rows = _samples(res, tag, f"probe {probe.name!r}")
    r, z, weight = rows[:, 0] * MM, rows[:, 1] * MM, rows[:, 2] * MM
    br, bz = rows[:, 3], rows[:, 4]
    h = np.hypot(rows[:, 5], rows[:, 6])
    segments = []
    for z0, z1 in probe.active:
        sel = (z >= z0) & (z <= z1)
        if np.any(sel):
            segments.append(SegmentResult(z0, z1, float(np.sum(weight[sel] * h[sel]) / np.sum(weight[sel]))))
    return ProbeResult(
        name=probe.name, r=r, z=z, weight=weight, h=h, b=np.hypot(br, bz), br=br, bz=bz,
        mean_h=float(np.sum(weight * h) / np.sum(weight)), segments=tuple(segments),
    )


def _saturation(
    res: FemmResults, geometry: Geometry, materials: Mapping[str, Material]
) -> tuple[PartSaturation, ...]:
    out = []
    for k, reg in enumerate(geometry.regions):
        tag = f"s{k + 1}"
        if tag not in res.names:
            continue
        rows = _samples(res, tag, f"steel part {reg.name!r}")
        b2 = rows[:, 3] ** 2 + rows[:, 4] ** 2
        out.append(part_saturation(reg.name, materials[reg.material], b2, rows[:, 2] * MM**3))
    return tuple(out)


# -- finding and running FEMM ---------------------------------------------------------
@dataclass(frozen=True)
class FemmInstall:
    """A way to run FEMM: ``pyfemm``, ``femm`` (femm.exe or a wrapper), ``femm-wine`` or ``femmcli``."""

    kind: str
    executable: str  # femm.exe / femmcli; the Python interpreter for pyfemm
    how: str  # how it was found, for messages

    def femm_path(self, path: Path) -> str:
        """`path` as FEMM sees it (Wine maps the Unix root to drive Z:)."""
        path = Path(path).resolve()
        if self.kind == "femm-wine" or (self.kind == "pyfemm" and os.name != "nt"):
            return "Z:" + path.as_posix()
        return path.as_posix()

    def command(self, script: Path) -> list[str]:
        """The command line that runs `script`."""
        where = self.femm_path(script)
        if self.kind == "femmcli":
            return [self.executable, f"--lua-script={where}"]
        if self.kind == "femm-wine":
            return ["wine", self.executable, f"-lua-script={where}", "-windowhide"]
        if self.kind == "pyfemm":
            return [self.executable, "-c", _PYFEMM_DRIVER, where]
        return [self.executable, f"-lua-script={where}", "-windowhide"]


_PYFEMM_DRIVER = (
    "import sys, femm\n"
    "femm.openfemm(1)\n"
    "try:\n"
    "    femm.callfemm('dofile(\"' + sys.argv[1] + '\")')\n"
    "finally:\n"
    "    femm.closefemm()\n"
)


def find_femm(environ: Mapping[str, str] | None = None) -> FemmInstall:
    """Where FEMM is: ``$MRVALVE_FEMM`` if set, else pyfemm if importable, else femmcli on PATH."""
    env = os.environ if environ is None else environ
    value = env.get(ENV_VAR, "").strip()
    if value:
        return _from_env(value, env)
    if _pyfemm_importable():
        return FemmInstall("pyfemm", sys.executable, "the pyfemm package")
    cli = shutil.which("femmcli", path=env.get("PATH"))
    if cli:
        return FemmInstall("femmcli", cli, f"xfemm's femmcli on PATH ({cli})")
    raise MrvalveError(
        f"no FEMM found: {ENV_VAR} is not set, the pyfemm package is not importable and xfemm's femmcli "
        f"is not on PATH; set {ENV_VAR} to femm.exe (run through wine off Windows) or to femmcli, "
        "install pyfemm, or put femmcli on PATH"
    )


def _pyfemm_importable() -> bool:
    return importlib.util.find_spec("femm") is not None


def _from_env(value: str, env: Mapping[str, str]) -> FemmInstall:
    path = Path(value).expanduser()
    if not path.is_file():
        raise MrvalveError(
            f"{ENV_VAR}={value!r} is not a file; point it at femm.exe (FEMM 4.2) or at xfemm's femmcli"
        )
    how = f"{ENV_VAR}={value}"
    if path.name.lower().startswith("femmcli"):
        return FemmInstall("femmcli", str(path), how)
    if path.suffix.lower() == ".exe" and os.name != "nt":
        wine = shutil.which("wine", path=env.get("PATH"))
        if wine is None:
            raise MrvalveError(
                f"{ENV_VAR} points at the Windows program {value!r} but wine is not on PATH; "
                "install wine or use xfemm's femmcli"
            )
        return FemmInstall("femm-wine", str(path), how + " through wine")
    return FemmInstall("femm", str(path), how)


RESULTS_NAME = "results.txt"
SCRIPT_NAME = "valve.lua"


def run_script(install: FemmInstall, script: str, workdir: Path, timeout_s: float) -> tuple[str, float]:
    """Run `script` (already rendered for `workdir`) and return the results text and the wall time (s).

    FEMM waits behind a modal dialog after a script error, so a run that
    outlives `timeout_s` is killed with its process group.
    """
    workdir = Path(workdir)
    script_path = workdir / SCRIPT_NAME
    script_path.write_text(script, "utf-8")
    env = dict(os.environ)
    env.setdefault("WINEDEBUG", "-all")
    t0 = time.perf_counter()
    popen_kw = {"start_new_session": True} if os.name != "nt" else {
        "creationflags": subprocess.CREATE_NEW_PROCESS_GROUP}
    proc = subprocess.Popen(
        install.command(script_path), cwd=workdir, env=env, stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, errors="replace", **popen_kw,
    )
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        _kill(proc)
        raise MrvalveError(
            f"FEMM ({install.how}) did not finish within {timeout_s:g} s and was killed (after a script error "
            f"FEMM waits behind a dialog); the script and any partial results are in {workdir}"
        ) from None
    wall = time.perf_counter() - t0
    results = workdir / RESULTS_NAME
    if not results.is_file():
        tail = " ".join((err or out or "").split())[-300:]
        raise MrvalveError(
            f"FEMM ({install.how}) exited with code {proc.returncode} without writing its results"
            f"{': ' + tail if tail else ''}; the script is in {workdir}"
        )
    return results.read_text("utf-8", errors="replace"), wall


def _kill(proc: subprocess.Popen) -> None:
    """Kill the FEMM process and everything it started (its own process group)."""
    if os.name == "nt":
        subprocess.run(["taskkill", "/F", "/T", "/PID", str(proc.pid)], capture_output=True, check=False)
        proc.kill()
    else:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(subprocess.TimeoutExpired):
        proc.communicate(timeout=10)


def solve_femm(
    design: Design,
    currents: Sequence[float] | Mapping[str, float] | None = None,
    *,
    timeout_s: float = 600.0,
    options: FemmOptions | None = None,
    install: FemmInstall | None = None,
    keep_workdir: bool = False,
) -> FieldSolution:
    """Solve `design` in FEMM at `currents` (A in coil order, or per-coil overrides by name).

    Each run gets a fresh working folder, removed afterwards unless
    `keep_workdir`; a failed run keeps it and names it in the error.
    """
    install = install or find_femm()
    if currents is None or isinstance(currents, Mapping):
        amps = with_currents(design, currents or {})
    else:
        amps = tuple(float(i) for i in currents)
    workdir = Path(tempfile.mkdtemp(prefix="mrvalve-femm-"))
    script = render_lua(
        design, amps, install.femm_path(workdir / RESULTS_NAME), fem_path=install.femm_path(workdir / "valve.fem"),
        options=options, quit_at_end=install.kind != "pyfemm",
    )
    text, wall = run_script(install, script, workdir, timeout_s)
    try:
        solution = parse_results(text, design.geometry, design.materials, wall_time=wall)
    except MrvalveError as exc:
        raise MrvalveError(f"{exc}; the script and results are in {workdir}") from None
    if not keep_workdir:
        shutil.rmtree(workdir, ignore_errors=True)
    return solution

