"""The built valve: regions, coils and probes in SI units (metres).

A `Geometry` is what every field backend consumes. It is produced from a
config by a template (`templates.py`) or from explicit regions
(`design/parser.py`), never edited afterwards.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from ..materials.wires import Wire, copper_resistivity
from .outline import CORNER_TURN


@dataclass(frozen=True)
class Region:
    """A named area of one material in the r–z half-plane (metres).

    `arc_vertices` are the polygon's vertices that only trace a circular arc (a polyline's inner
    vertices, see `outline.py`): no corners of the outline, so grids put no lines through them.
    """

    name: str
    material: str
    polygon: Polygon
    arc_vertices: frozenset[tuple[float, float]] = frozenset()

    @property
    def area(self) -> float:
        """Cross-section area (m²)."""
        return float(self.polygon.area)

    @property
    def centroid_r(self) -> float:
        """Radius of the area centroid (m); 2π·this is the mean turn length."""
        return float(self.polygon.centroid.x)

    def corners(self) -> np.ndarray:
        """The outline's vertices (n, 2) that are real corners (m): all of them, but for arc polyline vertices
        that turn by less than CORNER_TURN. An arc's end points are corners."""
        xy = shapely.get_coordinates(self.polygon)
        if not self.arc_vertices:
            return xy
        keep = []
        for ring in (self.polygon.exterior, *self.polygon.interiors):
            pts = np.asarray(ring.coords)[:-1]
            d_in = pts - np.roll(pts, 1, axis=0)
            d_out = np.roll(pts, -1, axis=0) - pts
            turn = np.abs(np.arctan2(d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0],
                                     np.einsum("ij,ij->i", d_in, d_out)))
            on_arc = np.array([(float(x), float(z)) in self.arc_vertices for x, z in pts], dtype=bool)
            keep.append(pts[~on_arc | (turn >= CORNER_TURN)])
        return np.concatenate(keep)


@dataclass(frozen=True)
class Winding:
    """Part of a coil: `turns` turns filling region `region`, wound with `polarity` ±1."""

    region: str
    turns: int
    polarity: int = 1


@dataclass(frozen=True)
class CoilHeating:
    """Self-heating of a winding during a supply step that starts at t = 0 (s).

    The winding warms above its configured temperature by
    ΔT(t) = rise·(1 − e^(−t/τ)): the first-order lumped thermal response
    C·dΔT/dt = P − ΔT/R_th to a heating power P held constant from t = 0,
    with rise = P·R_th (K) and τ = R_th·C (s). The rise is prescribed, not
    computed from I²R; it enters only the step response (the resistance
    used everywhere else stays at the configured temperature).
    """

    rise: float  # K, the final temperature rise
    time_constant: float  # s, the thermal time constant τ

    def temperature_rise(self, t: np.ndarray | float) -> np.ndarray:
        """ΔT (K) at times `t` (s) after the step."""
        return self.rise * -np.expm1(-np.asarray(t, dtype=float) / self.time_constant)


@dataclass(frozen=True)
class Coil:
    """An independently driven coil (one circuit), possibly of several windings."""

    name: str
    windings: tuple[Winding, ...]
    wire: Wire
    fill: float
    temperature_c: float
    resistance: float  # Ω at temperature_c
    current: float | None  # A, the configured operating current
    supply_voltage: float | None  # V
    source_resistance: float  # Ω, driver/supply resistance in series
    heating: CoilHeating | None = None  # self-heating during a supply step (step response only)

    @property
    def hot_resistance(self) -> float:
        """Winding resistance (Ω) at temperature_c + the heating's rise (copper's linear law): what a long step
        tends to; `resistance` without heating."""
        if self.heating is None or self.heating.rise == 0.0:
            return self.resistance
        hot = self.temperature_c + self.heating.rise
        return self.resistance * copper_resistivity(hot) / copper_resistivity(self.temperature_c)

    @property
    def turns(self) -> int:
        """Total turns over all windings."""
        return sum(w.turns for w in self.windings)

    @property
    def steady_current(self) -> float | None:
        """Current the supply drives through the coil, V/(R + R_source) (A)."""
        if self.supply_voltage is None:
            return None
        return self.supply_voltage / (self.resistance + self.source_resistance)

    @property
    def operating_current(self) -> float | None:
        """The configured current, else the supply's steady current (A)."""
        return self.current if self.current is not None else self.steady_current


@dataclass(frozen=True)
class Probe:
    """A straight line along which the field is reported (metres).

    Vertical probes (constant r) run along a gap; `active` lists the
    (z0, z1) intervals where steel faces the fluid on both sides.
    """

    name: str
    r0: float
    z0: float
    r1: float
    z1: float
    active: tuple[tuple[float, float], ...] = ()

    @property
    def length(self) -> float:
        """Probe length (m)."""
        return float(np.hypot(self.r1 - self.r0, self.z1 - self.z0))

    def points(self, n: int) -> np.ndarray:
        """`n` evenly spaced points (n, 2) of (r, z) along the probe."""
        t = np.linspace(0.0, 1.0, n)
        return np.column_stack([self.r0 + t * (self.r1 - self.r0), self.z0 + t * (self.z1 - self.z0)])


@dataclass(frozen=True)
class Geometry:
    """Regions (later ones override earlier ones where they overlap), coils, probes.

    `box` is (r_max, z_min, z_max) in metres; the vector potential is zero on
    its edges and on the axis. Cells outside every region are `background`.
    """

    name: str
    regions: tuple[Region, ...]
    background: str
    box: tuple[float, float, float]
    coils: tuple[Coil, ...]
    probes: tuple[Probe, ...]

    def region(self, name: str) -> Region:
        for reg in self.regions:
            if reg.name == name:
                return reg
        raise KeyError(name)

    def effective_polygons(self) -> list[tuple[Region, shapely.Geometry]]:
        """Each region minus the regions drawn after it: the visible, disjoint parts."""
        return list(zip(self.regions, visible_parts(self.regions), strict=True))

    def visible(self, name: str) -> shapely.Geometry:
        """What is left of region `name` after the later regions drawn over it (m)."""
        return dict(zip((r.name for r in self.regions), visible_parts(self.regions), strict=True))[name]

    def material_at(self, r: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Material name at each point (later regions win; background elsewhere)."""
        r = np.asarray(r, dtype=float)
        z = np.asarray(z, dtype=float)
        out = np.full(r.shape, self.background, dtype=object)
        for reg in self.regions:
            inside = shapely.contains_xy(reg.polygon, r, z)
            out[inside] = reg.material
        return out

    def region_index_at(self, r: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Index into `regions` of the region at each point, −1 for background."""
        r = np.asarray(r, dtype=float)
        z = np.asarray(z, dtype=float)
        out = np.full(r.shape, -1, dtype=np.int64)
        for k, reg in enumerate(self.regions):
            out[shapely.contains_xy(reg.polygon, r, z)] = k
        return out

    def breakpoints(self) -> tuple[np.ndarray, np.ndarray]:
        """The r and z coordinates of the regions' corners (`Region.corners`: every vertex but the inner ones
        of arc polylines), the probes' ends and the box (m)."""
        rs = [0.0, self.box[0]]
        zs = [self.box[1], self.box[2]]
        for reg in self.regions:
            xy = reg.corners()
            rs.extend(xy[:, 0])
            zs.extend(xy[:, 1])
        for p in self.probes:
            rs.extend([p.r0, p.r1])
            zs.extend([p.z0, p.z1])
        return _unique_sorted(rs), _unique_sorted(zs)

    def device_extent(self) -> tuple[float, float, float]:
        """(r_max, z_min, z_max) spanned by all regions and probes (m)."""
        shapes = [reg.polygon for reg in self.regions]
        shapes += [LineString([(p.r0, p.z0), (p.r1, p.z1)]) for p in self.probes]
        minx, miny, maxx, maxy = shapely.total_bounds(shapes)
        return float(maxx), float(miny), float(maxy)


def visible_parts(regions: Sequence[Region]) -> list[shapely.Geometry]:
    """Each region minus the regions after it (later regions override), in region order (m)."""
    out = []
    later = shapely.Polygon()
    for reg in reversed(regions):
        out.append(reg.polygon.difference(later))
        later = later.union(reg.polygon)
    return out[::-1]


def covering_regions(regions: Sequence[Region], name: str, tol: float = 1e-12) -> list[Region]:
    """The regions after region `name` that overlap it by more than `tol` m²."""
    names = [r.name for r in regions]
    own = regions[names.index(name)].polygon
    return [r for r in regions[names.index(name) + 1:] if own.intersection(r.polygon).area > tol]


def _unique_sorted(values: list[float], tol: float = 1e-9) -> np.ndarray:
    """Sorted values with near-duplicates (closer than `tol` m) merged."""
    v = np.sort(np.asarray(values, dtype=float))
    keep = np.concatenate([[True], np.diff(v) > tol])
    return v[keep]


def active_segments(
    probe: Probe, geometry: Geometry, is_fluid, is_steel, eps: float = 1e-7
) -> tuple[tuple[float, float], ...]:
    """z-intervals of a vertical probe where the fluid is bounded by steel on both sides.

    At each height the fluid band containing the probe is found by cutting
    the fluid regions with a horizontal line; the interval is active when the
    materials just inside and just outside that band are both steel.
    """
    if abs(probe.r1 - probe.r0) > 1e-12:
        return ()
    r_p = probe.r0
    visible = geometry.effective_polygons()
    fluid = shapely.union_all([poly for reg, poly in visible if is_fluid(reg.material)])
    if fluid.is_empty:
        return ()
    _, zs = geometry.breakpoints()
    lo, hi = sorted((probe.z0, probe.z1))
    cuts = np.concatenate([[lo], zs[(zs > lo) & (zs < hi)], [hi]])
    segments: list[list[float]] = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        zm = 0.5 * (a + b)
        if _bounded_by_steel(fluid, geometry, r_p, zm, is_steel, eps):
            if segments and abs(segments[-1][1] - a) < 1e-12:
                segments[-1][1] = b
            else:
                segments.append([a, b])
    return tuple((float(a), float(b)) for a, b in segments)


def _bounded_by_steel(fluid, geometry: Geometry, r_p: float, z: float, is_steel, eps: float) -> bool:
    band = _band_at(fluid, geometry, r_p, z, eps)
    if band is None:
        return False
    mats = geometry.material_at(np.array([band[0] - eps, band[1] + eps]), np.array([z, z]))
    return bool(is_steel(mats[0]) and is_steel(mats[1]))


def _band_at(fluid, geometry: Geometry, r_p: float, z: float, eps: float = 1e-7) -> tuple[float, float] | None:
    """(r_in, r_out) of the stretch of `fluid` crossed by the horizontal line at z that holds r_p."""
    cut = fluid.intersection(LineString([(0.0, z), (geometry.box[0], z)]))
    for piece in getattr(cut, "geoms", [cut]):
        if piece.is_empty or piece.geom_type != "LineString":
            continue
        xs = shapely.get_coordinates(piece)[:, 0]
        if xs.min() - eps <= r_p <= xs.max() + eps:
            return float(xs.min()), float(xs.max())
    return None


def fluid_band(probe: Probe, geometry: Geometry, is_fluid) -> tuple[float, float]:
    """(r_in, r_out) of the fluid gap around a vertical probe, at the probe's middle height (m)."""
    visible = geometry.effective_polygons()
    fluid = shapely.union_all([poly for reg, poly in visible if is_fluid(reg.material)])
    band = _band_at(fluid, geometry, probe.r0, 0.5 * (probe.z0 + probe.z1))
    if band is None:
        raise ValueError(f"probe {probe.name!r} does not run through a fluid region")
    return band
