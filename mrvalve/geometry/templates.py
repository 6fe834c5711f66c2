"""Parametric valve templates: named parameters (mm in the config) → regions.

Each template takes its validated parameters in metres and the coils'
winding needs, and returns regions, the windings of every coil and the gap
probe. Sweeps and the optimiser vary the parameters by name.

Templates
---------
``annular_housing_coil``
    The thesis topology: a steel inner core, the annular fluid gap, two steel
    poles separated by a non-magnetic spacer, a coil window behind the spacer
    closed by a steel housing. Flux runs up the core, across the gap at the
    upper pole, out through the housing and back across the gap at the lower
    pole. Coils are stacked radially (first coil innermost) or axially. A
    window taller than the spacer reaches behind the poles, which then keep a
    sleeve of `spacer_thickness` on the gap side and an end wall outside.
``annular_core_coil``
    The usual MR-damper piston: coils wound in grooves of the core, steel
    poles between and beside the grooves, a steel housing outside the gap;
    neighbouring stages have opposite polarity.

Both take ``pole_fillet`` (a radius) or ``pole_chamfer`` (a leg along each edge), 0 by default: they
round or cut the pole pieces' steel corners at the gap, where each active segment ends (the housing
template's two poles, at both ends of each; the core template's poles, at the grooves and at the
core's ends). The fluid fills what the rounding takes away. At 0 the geometry is the sharp one, exactly.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import shapely
from shapely.geometry import box

from ..base.errors import ConfigError
from .model import Probe, Region, Winding
from .outline import OutlineError, floor_digits, round_corners


@dataclass(frozen=True)
class CoilNeed:
    """What a template must know of a coil to place it: turns or 'fill the space'."""

    name: str
    turns: int | None  # None: as many turns as fit
    area_per_turn: float  # m², insulated wire cross-section / fill factor
    key: str  # config key path, for errors


@dataclass(frozen=True)
class Parameter:
    """A template parameter: config name, default (mm, None = required), bounds rule."""

    name: str
    default: float | None
    rule: str = "positive"  # positive | nonnegative
    doc: str = ""


@dataclass(frozen=True)
class Template:
    name: str
    parameters: tuple[Parameter, ...]
    materials: dict[str, str]  # part → default material
    build: Callable[..., Built]


@dataclass(frozen=True)
class Built:
    regions: list[Region]
    windings: dict[str, tuple[Winding, ...]]
    probe: Probe


def _rect(name: str, material: str, r0: float, r1: float, z0: float, z1: float) -> Region:
    return Region(name, material, box(r0, z0, r1, z1))


def _pole_rounding(p: dict[str, float]) -> tuple[float, float]:
    """(fillet, chamfer) of the pole corners at the gap (m); not both."""
    fillet, chamfer = p.get("pole_fillet", 0.0), p.get("pole_chamfer", 0.0)
    if fillet > 0 and chamfer > 0:
        raise ConfigError("geometry.pole_chamfer", f"conflicts with pole_fillet ({fillet * 1e3:g} mm): the pole "
                          "corners are rounded or chamfered, not both; set one of them to 0")
    return fillet, chamfer


def _rounded_poles(
    parts: list[tuple[Region, list[tuple[float, float]]]], fillet: float, chamfer: float, fluid: Region
) -> tuple[list[Region], Region]:
    """Each (pole region, its corners at the gap) with those corners rounded or chamfered, and the fluid
    region grown by what the rounding took away. A rounding too large for a pole is a ConfigError at its
    parameter, naming the corner and edges and the largest that fits every pole."""
    key, size = ("pole_fillet", fillet) if fillet > 0 else ("pole_chamfer", chamfer)
    outlines, failed = [], []
    for reg, corners in parts:
        try:
            outlines.append(round_corners(reg.polygon, corners, fillet, chamfer))
        except OutlineError as exc:
            failed.append((reg.name, exc))
    if failed:
        name, exc = failed[0]
        if any(e.largest is None for _, e in failed):  # not a size that is too large: the template is at fault
            raise AssertionError(f"rounding the {name} corners at the gap failed: {exc}")
        largest = min(e.largest for _, e in failed)
        raise ConfigError(
            f"geometry.{key}",
            f"{key} {size * 1e3:g} mm is too large for {name} (points (r, z) in mm): {exc.reason}; the largest "
            f"that fits is {floor_digits(largest * 1e3)} mm",
        )
    pieces = [piece for o in outlines for piece in o.pieces]
    grown = shapely.union_all([fluid.polygon, *pieces])
    if grown.geom_type != "Polygon":  # the pieces touch the gap along the pole faces
        raise AssertionError(f"the rounded pole corners are not next to the gap: {grown.geom_type}")
    curved = frozenset().union(*(o.arc_vertices for o in outlines))
    poles = [Region(reg.name, reg.material, o.polygon, o.arc_vertices)
             for (reg, _), o in zip(parts, outlines, strict=True)]
    return poles, Region(fluid.name, fluid.material, grown, curved)


def _split(needs: Sequence[CoilNeed], span: float, across: float, where: str) -> list[tuple[float, float]]:
    """Divide a window into one band per coil: (start, size) along `span` (m).

    Each coil with a turn count gets the band its turns need; a coil with
    ``turns: max`` takes what is left. Raises when the turns do not fit.
    """
    sizes: list[float | None] = []
    for need in needs:
        sizes.append(None if need.turns is None else need.turns * need.area_per_turn / across)
    fixed = sum(s for s in sizes if s is not None)
    n_max = sizes.count(None)
    if fixed > span * (1 + 1e-9):
        detail = ", ".join(
            f"{n.name}: {n.turns} turns need {n.turns * n.area_per_turn * 1e6:.1f} mm²"
            for n in needs
            if n.turns is not None
        )
        raise ConfigError(
            needs[0].key.rsplit("[", 1)[0],
            f"the coils do not fit their window ({detail}; the {where} gives "
            f"{span * across * 1e6:.1f} mm² at the configured fill)",
        )
    share = (span - fixed) / n_max if n_max else 0.0
    if n_max and share <= 0:
        raise ConfigError(needs[0].key.rsplit("[", 1)[0], f"no room left in the {where} for 'turns: max'")
    bands, start = [], 0.0
    for size in sizes:
        size = share if size is None else size
        bands.append((start, size))
        start += size
    return bands


def _turns(need: CoilNeed, area: float) -> int:
    if need.turns is not None:
        return need.turns
    turns = int(area / need.area_per_turn * (1 + 1e-9))
    if turns < 1:
        raise ConfigError(need.key, "turns: max leaves room for no turn of this wire")
    return turns


def _housing_coil(p: dict[str, float], mat: dict[str, str], needs: Sequence[CoilNeed], stack: str) -> Built:
    rc, g = p["core_radius"], p["gap"]
    lp, ls = p["pole_length"], p["spacer_length"]
    ts, dw, th = p["spacer_thickness"], p["window_depth"], p["housing_thickness"]
    hw = p["window_height"] or ls
    over = p["core_overhang"]
    bore = rc + g
    r_win = bore + ts
    r_out = r_win + dw + th
    half = ls / 2 + lp
    if hw < ls - 1e-12 or hw / 2 >= half - 1e-12:
        raise ConfigError(
            "geometry.window_height",
            f"the coil window ({hw * 1e3:g} mm high) must be at least spacer_length ({ls * 1e3:g} mm) and "
            f"leave a steel end wall inside the poles (less than {2 * half * 1e3:g} mm)",
        )
    fillet, chamfer = _pole_rounding(p)
    behind = box(r_win, -hw / 2, r_out, hw / 2)  # window and housing wall
    gap = _rect("gap", mat["fluid"], rc, bore, -half - over, half + over)
    lower = Region("pole_lower", mat["poles"], box(bore, -half, r_out, -ls / 2).difference(behind))
    upper = Region("pole_upper", mat["poles"], box(bore, ls / 2, r_out, half).difference(behind))
    if fillet > 0 or chamfer > 0:
        (lower, upper), gap = _rounded_poles(
            [(lower, [(bore, -half), (bore, -ls / 2)]), (upper, [(bore, ls / 2), (bore, half)])], fillet, chamfer, gap
        )
    regions = [
        _rect("core", mat["core"], 0.0, rc, -half - over, half + over),
        gap,
        lower,
        upper,
        _rect("spacer", mat["spacer"], bore, r_win, -ls / 2, ls / 2),
        _rect("housing", mat["housing"], r_win + dw, r_out, -hw / 2, hw / 2),
    ]
    windings: dict[str, tuple[Winding, ...]] = {}
    if needs:
        if stack == "radial":
            for need, (start, depth) in zip(needs, _split(needs, dw, hw, "coil window"), strict=True):
                a, b = r_win + start, r_win + start + depth
                regions.append(_rect(f"coil_{need.name}", mat["coil"], a, b, -hw / 2, hw / 2))
                windings[need.name] = (Winding(f"coil_{need.name}", _turns(need, (b - a) * hw)),)
        else:
            for need, (start, height) in zip(needs, _split(needs, hw, dw, "coil window"), strict=True):
                z0 = -hw / 2 + start
                regions.append(_rect(f"coil_{need.name}", mat["coil"], r_win, r_win + dw, z0, z0 + height))
                windings[need.name] = (Winding(f"coil_{need.name}", _turns(need, dw * height)),)
    probe = Probe("gap", rc + g / 2, -half - over, rc + g / 2, half + over)
    return Built(regions, windings, probe)


def _core_coil(p: dict[str, float], mat: dict[str, str], needs: Sequence[CoilNeed], stack: str) -> Built:
    rc, g = p["core_radius"], p["gap"]
    lp, wg, dg, th = p["pole_length"], p["groove_width"], p["groove_depth"], p["housing_thickness"]
    n = int(p["stages"])
    if dg >= rc:
        raise ConfigError(
            "geometry.groove_depth",
            f"the groove ({dg * 1e3:g} mm deep) cuts through the core axis (core_radius {rc * 1e3:g} mm): "
            "groove and axis collide",
        )
    fillet, chamfer = _pole_rounding(p)
    length = n * wg + (n + 1) * lp
    z0 = -length / 2
    bore = rc + g
    core = _rect("core", mat["core"], 0.0, rc, z0, -z0)
    gap = _rect("gap", mat["fluid"], rc, bore, z0, -z0)
    if fillet > 0 or chamfer > 0:
        starts = [z0 + lp + k * (wg + lp) for k in range(n)]
        comb = core.polygon.difference(shapely.union_all([box(rc - dg, zs, rc, zs + wg) for zs in starts]))
        corners = [(rc, z0), (rc, -z0), *((rc, z) for zs in starts for z in (zs, zs + wg))]
        (core,), gap = _rounded_poles([(Region(core.name, core.material, comb), corners)], fillet, chamfer, gap)
    regions = [
        core,
        gap,
        _rect("housing", mat["housing"], bore, bore + th, z0, -z0),
    ]
    if needs and len(needs) not in (1, n):
        raise ConfigError(
            "coils", f"annular_core_coil with {n} stages takes 1 coil (wound in every groove) or {n}"
        )
    windings: dict[str, list[Winding]] = {need.name: [] for need in needs}
    for k in range(n):
        zs = z0 + lp + k * (wg + lp)
        name = f"groove_{k + 1}"
        regions.append(_rect(name, mat["coil"], rc - dg, rc, zs, zs + wg))
        if needs:
            need = needs[0] if len(needs) == 1 else needs[k]
            windings[need.name].append(Winding(name, _turns(need, _fit_check(need, dg * wg)), (-1) ** k))
    probe = Probe("gap", rc + g / 2, z0, rc + g / 2, -z0)
    return Built(regions, {k: tuple(v) for k, v in windings.items()}, probe)


def _fit_check(need: CoilNeed, area: float) -> float:
    if need.turns is not None and need.turns * need.area_per_turn > area * (1 + 1e-9):
        raise ConfigError(
            f"{need.key}.turns",
            f"{need.turns} turns need {need.turns * need.area_per_turn * 1e6:.1f} mm² at the configured "
            f"fill, the groove gives {area * 1e6:.1f} mm²: the coil does not fit its window",
        )
    return area


_POLE_EDGES = (
    Parameter("pole_fillet", 0.0, "nonnegative", "radius rounding the poles' steel corners at the gap (0: sharp)"),
    Parameter("pole_chamfer", 0.0, "nonnegative",
              "chamfer of the poles' steel corners at the gap, along each edge (0: sharp; not with pole_fillet)"),
)

TEMPLATES: dict[str, Template] = {
    "annular_housing_coil": Template(
        "annular_housing_coil",
        (
            Parameter("core_radius", None, doc="radius of the steel inner core"),
            Parameter("gap", None, doc="radial width of the fluid gap"),
            Parameter("pole_length", None, doc="axial length of each steel pole (active length)"),
            Parameter("spacer_length", None, doc="axial length of the non-magnetic spacer = window height"),
            Parameter("spacer_thickness", 1.5, doc="radial wall of the spacer between gap and coils"),
            Parameter("window_depth", None, doc="radial depth of the coil window"),
            Parameter("window_height", 0.0, "nonnegative",
                      "axial height of the coil window (0: = spacer_length; taller windows reach behind the poles)"),
            Parameter("housing_thickness", None, doc="radial wall of the steel housing"),
            Parameter("core_overhang", 0.0, "nonnegative", "core and gap beyond each pole"),
            *_POLE_EDGES,
        ),
        {"core": "en3a", "poles": "en3a", "housing": "en3a", "spacer": "aluminium",
         "fluid": "mrf_132dg", "coil": "copper"},
        _housing_coil,
    ),
    "annular_core_coil": Template(
        "annular_core_coil",
        (
            Parameter("core_radius", None, doc="outer radius of the core (piston)"),
            Parameter("gap", None, doc="radial width of the fluid gap"),
            Parameter("pole_length", None, doc="axial length of each pole"),
            Parameter("groove_width", None, doc="axial width of each coil groove"),
            Parameter("groove_depth", None, doc="radial depth of each groove"),
            Parameter("housing_thickness", None, doc="radial wall of the steel housing (cylinder)"),
            Parameter("stages", 1, doc="number of coil grooves (integer)"),
            *_POLE_EDGES,
        ),
        {"core": "en3a", "housing": "en3a", "fluid": "mrf_132dg", "coil": "copper"},
        _core_coil,
    ),
}
