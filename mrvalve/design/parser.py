"""Config files (YAML, lengths in mm, everything else SI) → a validated `Design`.

Every user mistake becomes a `ConfigError` naming the file, line and key
path; millimetres are converted to metres here and nowhere else.
"""

from __future__ import annotations

import copy
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import box

from ..base.errors import ConfigError, MrvalveWarning
from ..base.units import MM
from ..geometry.model import (
    Coil,
    CoilHeating,
    Geometry,
    Probe,
    Region,
    Winding,
    active_segments,
    covering_regions,
    visible_parts,
)
from ..geometry.templates import TEMPLATES, CoilNeed
from ..io import keypath
from ..io.yamlsource import Section, Source, load_yaml
from ..magnetics.grid import GridSettings
from ..magnetics.mesh import MeshSettings
from ..magnetics.newton import NewtonSettings
from ..magnetics.settings import BACKENDS, SolverSettings
from ..materials import wires
from ..materials.library import Material, load_library, material_from_spec
from .model import Design, config_hash, magnetics_hash
from .shapes import region_shape

_TOP_KEYS = ("name", "description", "geometry", "coils", "probes", "materials", "solver", "tables", "fluid",
             "hydraulics", "response", "states", "requirements", "sweep", "optimise", "reconcile", "reconciled",
             "strut", "vehicle", "ride", "notes")


def load_design(path: str | Path) -> Design:
    """Read and validate a config file."""
    root = load_yaml(path)
    return _design(root, str(path))


def design_from_dict(raw: dict, source: str = "<dict>") -> Design:
    """Validate a config given as a dict (as `load_design` does for a file)."""
    return _design(Section(copy.deepcopy(raw), "", Source(source)), source)


def _design(root: Section, source: str) -> Design:
    if not isinstance(root.data, dict):
        raise root.error("the config must be a mapping of sections (geometry, coils, ...)")
    root.reject_unknown(_TOP_KEYS)
    materials = _materials(root)
    geometry = _geometry(root, materials)
    return Design(
        name=root.string("name", Path(source).stem),
        raw=copy.deepcopy(root.data),
        geometry=geometry,
        materials=materials,
        settings=_settings(root.mapping("solver", {})),
        config_hash=config_hash(root.data),
        magnetics_hash=magnetics_hash(root.data),
        source=source,
    )


# -- materials -----------------------------------------------------------------
def _materials(root: Section) -> dict[str, Material]:
    library = load_library()
    section = root.mapping("materials", {})
    for name in section.key_names():
        spec = section.child(name)
        if not isinstance(spec.data, dict):
            raise spec.error("must be a mapping such as {bh: [[H, B], ...]} or {mu_r: 1}")
        try:
            where = spec.source.where(keypath.child(spec.path, "bh"))  # of a repaired curve's warning
            library[name] = material_from_spec(name, spec.data, library, where=where)
        except ValueError as exc:
            raise _spec_error(spec, exc) from None
    return library


_SUB_KEY = re.compile(f"({keypath.PATTERN.pattern}): (.+)", re.DOTALL)  # "<key path>: message"


def _spec_error(section: Section, exc: ValueError) -> ConfigError:
    """A library ValueError ("sub_key: what is wrong") as a ConfigError at that sub-key."""
    match = _SUB_KEY.fullmatch(str(exc))
    if match is None:
        return section.error(str(exc))
    return section.error(match.group(2), match.group(1))


def _material_name(section: Section, key: str, materials: Mapping[str, Material], default=None) -> str:
    import difflib

    name = section.string(key, default) if default is not None else section.string(key)
    if name not in materials:
        close = difflib.get_close_matches(name, list(materials), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise section.error(
            f"unknown material {name!r}{hint} (define it under materials: or use one of the library's)",
            key,
        )
    return name


# -- solver settings -------------------------------------------------------------
def _settings(section: Section) -> SolverSettings:
    grid_keys = ("min_cells", "growth", "max_cells")
    mesh_keys = ("across", "h_corner", "grading", "max_elements")
    section.reject_unknown(("backend", "h_max", "h_far", *grid_keys, *mesh_keys, "tolerance", "newton_tolerance",
                            "max_iterations"))
    backend = section.string("backend", SolverSettings.backend)
    if backend not in BACKENDS:
        raise section.error(f"unknown backend {backend!r}; available: {', '.join(BACKENDS)}", "backend")
    g, m = GridSettings(), MeshSettings()

    def size(key: str, default: float) -> float:
        return section.number(key, default / MM, positive=True, unit="mm") * MM

    grid = GridSettings(
        h_max=size("h_max", g.h_max),
        h_far=size("h_far", g.h_far),
        min_cells=section.integer("min_cells", g.min_cells, positive=True),
        growth=section.number("growth", g.growth, positive=True),
        max_cells=section.integer("max_cells", g.max_cells, positive=True),
    )
    if grid.growth < 1.0:
        raise section.error("must be >= 1 (ratio of neighbouring cell sizes)", "growth")
    mesh = MeshSettings(
        h_max=size("h_max", m.h_max),
        h_far=size("h_far", m.h_far),
        across=section.number("across", m.across, positive=True),
        h_corner=size("h_corner", m.h_corner),
        grading=section.number("grading", m.grading, positive=True),
        max_elements=section.integer("max_elements", m.max_elements, positive=True),
    )
    newton_defaults = NewtonSettings()
    newton = NewtonSettings(
        tolerance=section.number("newton_tolerance", newton_defaults.tolerance, positive=True),
        max_iterations=section.integer("max_iterations", newton_defaults.max_iterations, positive=True),
    )
    return SolverSettings(backend=backend, grid=grid, mesh=mesh, newton=newton, tolerance=_tolerance(section))


def _tolerance(section: Section) -> float | None:
    """solver.tolerance: the largest estimated discretisation error, a percentage like "0.1 %" (a fraction inside)."""
    if not section.has("tolerance"):
        return None
    text = section.child("tolerance").data
    match = re.fullmatch(r"\s*([0-9.eE+-]+)\s*%\s*", text) if isinstance(text, str) else None
    try:
        value = float(match.group(1)) / 100.0 if match else None
    except ValueError:
        value = None
    if value is None or not np.isfinite(value):
        raise section.error(f"must be a percentage such as 0.1 % (the largest estimated discretisation error), "
                            f"got {text!r}; Newton's residual is newton_tolerance", "tolerance")
    if not 1e-4 <= value <= 0.1:
        raise section.error(f"must lie between 0.01 % and 10 %, got {value * 100:g} %", "tolerance")
    return value


# -- coils ---------------------------------------------------------------------------
_COIL_KEYS = ("name", "region", "windings", "turns", "wire", "fill", "current", "supply",
              "temperature_C", "heating", "polarity")
_HEATING_KEYS = ("rise_K", "time_constant_s")
_COVERED_RTOL = 1e-9  # a region with less than this share of its area left is wholly covered


@dataclass(frozen=True)
class _CoilSpec:
    name: str
    section: Section
    turns: int | None
    wire: wires.Wire
    fill: float


def _coil_specs(root: Section) -> list[_CoilSpec]:
    specs, seen = [], set()
    for sec in root.items("coils", []):
        if not isinstance(sec.data, dict):
            raise sec.error("each coil must be a mapping with name, turns and wire")
        sec.reject_unknown(_COIL_KEYS)
        name = sec.string("name")
        if name in seen:
            raise sec.error(f"coil name {name!r} is used twice", "name")
        seen.add(name)
        wire_sec = sec.mapping("wire")
        try:
            wire = wires.wire_from_spec(wire_sec.data)
        except ValueError as exc:
            raise _spec_error(wire_sec, exc) from None
        fill = sec.number("fill", 0.75, positive=True)
        if fill > wires.ORTHOCYCLIC_IDEAL_FILL:
            raise sec.error(
                f"must be <= {wires.ORTHOCYCLIC_IDEAL_FILL:.3f} (ideal orthocyclic packing), got {fill:g}",
                "fill",
            )
        _check_windings_alone(sec)
        turns: int | None
        if sec.has("turns") and sec.child("turns").data == "max":
            turns = None
        elif sec.has("turns"):
            turns = sec.integer("turns", positive=True)
        else:
            turns = None if sec.has("windings") else sec.integer("turns", positive=True)
        specs.append(_CoilSpec(name, sec, turns, wire, fill))
    return specs


def _winding_key(sec: Section, k: int, leaf: str) -> str | None:
    """Key path (below the coil) of winding k's `leaf` (region or turns); None when the template set it."""
    if sec.has("windings"):
        return f"windings[{k}].{leaf}"
    return leaf if sec.has(leaf) else None


def _window(sec: Section, k: int, name: str, regions: list[Region]) -> shapely.Geometry:
    """What is left of winding k's region `name` after the later regions override it (m); none left is an error."""
    index = [r.name for r in regions].index(name)
    window = visible_parts(regions)[index]
    if window.area > _COVERED_RTOL * regions[index].area:
        return window
    raise sec.error(
        f"coil {sec.string('name')!r}: its region {name!r} is covered entirely by {_covering(sec, regions, name)}, "
        "so nothing is left to wind: move or shrink the covering region, or list the coil's region after it",
        _winding_key(sec, k, "region"),
    )


def _covering(sec: Section, regions: list[Region], name: str) -> str:
    """The later regions drawn over region `name`, with their config lines: "region 'insert' (line 14)"."""
    names = [r.name for r in regions]
    cover = covering_regions(regions, name)
    parts = []
    for c in cover:
        line = sec.source.marks.get(f"geometry.regions[{names.index(c.name)}]")
        parts.append(f"{c.name!r}" + (f" (line {line})" if line else ""))
    return f"later region{'s' if len(cover) > 1 else ''} {', '.join(parts)}"


def _check_fits(spec: _CoilSpec, k: int, w: Winding, regions: list[Region], window: shapely.Geometry) -> None:
    """The turns fit the region's remaining window (turns · d_o² / fill <= area) or a ConfigError."""
    needed = wires.winding_area_needed(w.turns, spec.wire, spec.fill)
    if needed <= window.area * (1 + 1e-6):
        return
    region = next(r for r in regions if r.name == w.region)
    has = f"{window.area / MM**2:.1f} mm²"
    if covering_regions(regions, w.region):
        has += f" left of its {region.area / MM**2:.1f} mm², since {_covering(spec.section, regions, w.region)}"
        has += " covers the rest"
    raise spec.section.error(
        f"{w.turns} turns of {spec.wire.label} (outer {spec.wire.outer_diameter / MM:.3f} mm) "
        f"need {needed / MM**2:.1f} mm² at fill {spec.fill:g} but region {w.region!r} has "
        f"{has}: use fewer turns, a thinner wire or a larger region",
        _winding_key(spec.section, k, "turns") or "turns",
    )


def _coil_temperature(sec: Section) -> float:
    """The winding temperature (°C): above absolute zero and where copper's linear law stays positive."""
    t = sec.number("temperature_C", 20.0)
    if t <= wires.ABSOLUTE_ZERO_C:
        raise sec.error(f"must be above absolute zero ({wires.ABSOLUTE_ZERO_C} °C), got {t:g} °C", "temperature_C")
    if t <= wires.COPPER_ZERO_RESISTIVITY_C:
        raise sec.error(
            f"{t:g} °C is beyond copper's linear resistivity law, which reaches zero at "
            f"{wires.COPPER_ZERO_RESISTIVITY_C:.2f} °C (the resistance would be <= 0)", "temperature_C"
        )
    lo, hi = wires.COPPER_USUAL_RANGE_C
    if not lo <= t <= hi:
        where = sec.source.where(keypath.child(sec.path, "temperature_C"))
        warnings.warn(
            f"{where}: {sec.path}.temperature_C: {t:g} °C is outside copper's usual {lo:g}…{hi:g} °C range; "
            "the linear resistivity law and the enamel are doubtful there", MrvalveWarning, stacklevel=2,
        )
    return t


def _coil_heating(sec: Section, temperature: float) -> CoilHeating | None:
    """The self-heating during a supply step, ``heating: {rise_K: 40, time_constant_s: 12}``; None when absent.

    rise_K (K, >= 0) is the final rise above temperature_C, time_constant_s
    (s, > 0) the thermal time constant; both are required. A hot temperature
    outside copper's usual range warns as temperature_C does.
    """
    if not sec.has("heating"):
        return None
    heat = sec.mapping("heating")
    heat.reject_unknown(_HEATING_KEYS)
    rise = heat.number("rise_K", nonnegative=True, unit="K")
    tau = heat.number("time_constant_s", positive=True, unit="s")
    lo, hi = wires.COPPER_USUAL_RANGE_C
    if rise > 0.0 and not lo <= temperature + rise <= hi:
        where = sec.source.where(keypath.child(heat.path, "rise_K"))
        warnings.warn(
            f"{where}: {heat.path}.rise_K: the winding would reach {temperature + rise:g} °C, outside copper's "
            f"usual {lo:g}…{hi:g} °C range; the linear resistivity law and the enamel are doubtful there",
            MrvalveWarning, stacklevel=2,
        )
    return CoilHeating(rise=rise, time_constant=tau)


def _check_windings_alone(sec: Section) -> None:
    """A coil gives region and turns, or a windings list, not both."""
    for key in ("region", "turns"):
        if sec.has("windings") and sec.has(key):
            raise sec.error("conflicts with windings: give region and turns, or a windings list, not both", key)


def _coil(spec: _CoilSpec, windings: tuple[Winding, ...], regions: list[Region]) -> Coil:
    sec = spec.section
    temperature = _coil_temperature(sec)
    resistance = 0.0
    for k, w in enumerate(windings):
        window = _window(sec, k, w.region, regions)
        _check_fits(spec, k, w, regions, window)
        resistance += wires.resistance(w.turns, 2 * np.pi * window.centroid.x, spec.wire, temperature)
    supply = sec.mapping("supply", {})
    supply.reject_unknown(("voltage", "source_resistance"))
    voltage = supply.number("voltage", None) if supply.has("voltage") else None
    current = sec.number("current", None) if sec.has("current") else None
    if current is None and voltage is None:
        raise sec.error(
            "has no current: give current (A) or supply.voltage (V), or pass --current "
            f"{spec.name}=AMPS on the command line"
        )
    return Coil(
        name=spec.name,
        windings=windings,
        wire=spec.wire,
        fill=spec.fill,
        temperature_c=temperature,
        resistance=resistance,
        current=current,
        supply_voltage=voltage,
        source_resistance=supply.number("source_resistance", 0.0, nonnegative=True),
        heating=_coil_heating(sec, temperature),
    )


# -- geometry --------------------------------------------------------------------------
def _geometry(root: Section, materials: Mapping[str, Material]) -> Geometry:
    section = root.mapping("geometry")
    specs = _coil_specs(root)
    if section.has("template"):
        regions, windings, probes, bg, box_ = _from_template(section, specs, materials)
        if root.has("probes"):
            probes = _probes(root, box_)
    elif not section.has("regions"):
        raise _no_geometry_kind(section)
    else:
        regions, bg, box_ = _explicit_regions(section, materials)
        windings = _explicit_windings(specs, regions)
        probes = _probes(root, box_)
    coils = tuple(_coil(s, windings[s.name], list(regions)) for s in specs)
    geometry = Geometry(root.string("name", "valve"), tuple(regions), bg, box_, coils, ())
    kind = {name: m.kind for name, m in materials.items()}
    probes = tuple(
        Probe(p.name, p.r0, p.z0, p.r1, p.z1, active_segments(
            p, geometry, lambda m: kind[m] == "fluid", lambda m: kind[m] == "steel"))
        for p in probes
    )
    return Geometry(geometry.name, geometry.regions, bg, box_, coils, probes)


def _no_geometry_kind(section: Section) -> ConfigError:
    """geometry without template: or regions: (a misspelt key gets its suggestion first)."""
    params = {p.name for tpl in TEMPLATES.values() for p in tpl.parameters}
    section.reject_unknown(params | {"template", "regions", "materials", "coil_stack", "box", "background"})
    return section.error(f"needs template: (one of {', '.join(TEMPLATES)}) or regions: [...]")


def _explicit_only(specs: list[_CoilSpec], template: str) -> None:
    """Coils of a template may not choose their regions or polarity: the template does."""
    for s in specs:
        for key in ("region", "windings", "polarity"):
            if s.section.has(key):
                raise s.section.error(f"is for explicit regions only; template {template} places the coils", key)


def _from_template(section: Section, specs: list[_CoilSpec], materials):
    name = section.string("template", choices=tuple(TEMPLATES))
    _explicit_only(specs, name)
    tpl = TEMPLATES[name]
    known = {p.name for p in tpl.parameters} | {"template", "materials", "coil_stack", "box", "background"}
    section.reject_unknown(known)
    params = {}
    for p in tpl.parameters:
        if p.default is None and not section.has(p.name):
            raise section.error(f"is required by template {name} ({p.doc}, mm)", p.name)
        value = section.number(
            p.name, p.default, positive=p.rule == "positive", nonnegative=p.rule == "nonnegative", unit="mm"
        )
        params[p.name] = value if p.name == "stages" else value * MM
    if "stages" in params and (params["stages"] != int(params["stages"]) or params["stages"] < 1):
        raise section.error("must be a whole number of stages >= 1", "stages")
    mats_sec = section.mapping("materials", {})
    mats_sec.reject_unknown(tuple(tpl.materials))
    part_mats = {part: _material_name(mats_sec, part, materials, default) for part, default in tpl.materials.items()}
    stack = section.string("coil_stack", "radial", choices=("radial", "axial"))
    needs = [
        CoilNeed(s.name, s.turns, wires.winding_area_needed(1, s.wire, s.fill), s.section.path) for s in specs
    ]
    try:
        built = tpl.build(params, part_mats, needs, stack)
    except ConfigError as exc:  # templates know key paths, not file lines
        raise ConfigError(exc.key, exc.message, section.source.where(exc.key)) from None
    _check_no_overlap(section, built.regions)
    r_out, z_lo, z_hi = _extent(built.regions)
    if section.has("box"):
        box_ = _box(section, built.regions)
    else:
        margin = 2.0 * r_out
        box_ = (3.0 * r_out, z_lo - margin, z_hi + margin)
    bg = _material_name(section, "background", materials, "air")
    return built.regions, built.windings, [built.probe], bg, box_


def _extent(regions: list[Region]) -> tuple[float, float, float]:
    minx, miny, maxx, maxy = shapely.total_bounds([r.polygon for r in regions])
    return float(maxx), float(miny), float(maxy)


def _check_no_overlap(section: Section, regions: list[Region]) -> None:
    """Template parts may not collide; a later part wholly inside an earlier one (a groove) is an inset."""
    for i, a in enumerate(regions):
        for b in regions[i + 1:]:
            overlap = a.polygon.intersection(b.polygon).area
            if overlap > 1e-12 and not a.polygon.contains(b.polygon):
                raise section.error(
                    f"template parts {a.name!r} and {b.name!r} collide ({overlap / MM**2:.3g} mm² overlap); "
                    "check the dimensions"
                )


def _box(section: Section, regions: list[Region]) -> tuple[float, float, float]:
    r_max, z_min, z_max = (v * MM for v in section.numbers("box", 3, unit="mm"))
    if r_max <= 0 or z_max <= z_min:
        raise section.error("must be [r_max, z_min, z_max] with r_max > 0 and z_max > z_min (mm)", "box")
    outer = box(0.0, z_min, r_max, z_max)
    for reg in regions:
        if not outer.buffer(1e-12).contains(reg.polygon):
            raise section.error(
                f"region {reg.name!r} lies (partly) outside the box [{r_max / MM:g}, {z_min / MM:g}, "
                f"{z_max / MM:g}] mm", "box"
            )
    return r_max, z_min, z_max


def _explicit_regions(section: Section, materials) -> tuple[list[Region], str, tuple[float, float, float]]:
    section.reject_unknown(("regions", "background", "box"))
    regions: list[Region] = []
    names = set()
    for sec in section.items("regions"):
        if not isinstance(sec.data, dict):
            raise sec.error("each region must be a mapping {name, material, rect | polygon}")
        sec.reject_unknown(("name", "material", "rect", "polygon", "fillet"))
        name = sec.string("name")
        if name in names:
            raise sec.error(f"region name {name!r} is used twice", "name")
        names.add(name)
        material = _material_name(sec, "material", materials)
        regions.append(Region(name, material, *region_shape(sec)))
    if not regions:
        raise section.error("must list at least one region", "regions")
    return regions, _material_name(section, "background", materials, "air"), _box(section, regions)


def _explicit_windings(specs: list[_CoilSpec], regions: list[Region]) -> dict[str, tuple[Winding, ...]]:
    names = {r.name for r in regions}
    out = {}
    for s in specs:
        sec = s.section
        if sec.has("windings"):
            windings = []
            for w in sec.items("windings"):
                if not isinstance(w.data, dict):
                    raise w.error("each winding must be a mapping {region, turns, polarity}")
                w.reject_unknown(("region", "turns", "polarity"))
                windings.append(Winding(_region_ref(w, names), w.integer("turns", positive=True),
                                        _polarity(w)))
        else:
            if s.turns is None:
                windings = [_max_turns_winding(s, regions)]
            else:
                windings = [Winding(_region_ref(sec, names), s.turns, _polarity(sec))]
        out[s.name] = tuple(windings)
    return out


def _max_turns_winding(s: _CoilSpec, regions: list[Region]) -> Winding:
    name = _region_ref(s.section, {r.name for r in regions})
    turns = wires.turns_that_fit(_window(s.section, 0, name, regions).area, s.wire, s.fill)
    if turns < 1:
        raise s.section.error("turns: max leaves room for no turn of this wire", "turns")
    return Winding(name, turns, _polarity(s.section))


def _region_ref(sec: Section, names: set[str]) -> str:
    ref = sec.string("region")
    if ref not in names:
        raise sec.error(f"no region named {ref!r} (regions: {', '.join(sorted(names))})", "region")
    return ref


def _polarity(sec: Section) -> int:
    pol = sec.integer("polarity", 1)
    if pol not in (1, -1):
        raise sec.error("must be 1 or -1", "polarity")
    return pol


def _probes(root: Section, box_: tuple[float, float, float]) -> list[Probe]:
    probes = []
    items = root.items("probes", [])
    if not items:
        raise root.error("must list at least one probe, e.g. {name: gap, r: 14.75, z: [-16, 16]} (mm)", "probes")
    names = set()
    for sec in items:
        if not isinstance(sec.data, dict):
            raise sec.error("each probe must be a mapping {name, r, z} (mm)")
        sec.reject_unknown(("name", "r", "z"))
        name = sec.string("name")
        if name in names:
            raise sec.error(f"probe name {name!r} is used twice", "name")
        names.add(name)
        r_val, z_val = sec.child("r").data, sec.child("z").data
        if isinstance(r_val, list) and isinstance(z_val, list):
            raise sec.error("give r as a number and z as [z0, z1] (or r as [r0, r1] and z as a number)")
        if isinstance(r_val, list):
            r0, r1 = sec.numbers("r", 2, unit="mm")
            z0 = z1 = sec.number("z", unit="mm")
        else:
            r0 = r1 = sec.number("r", unit="mm")
            z0, z1 = sec.numbers("z", 2, unit="mm")
        for value, what in ((r0, "r"), (r1, "r")):
            if value < 0 or value * MM > box_[0]:
                raise sec.error(f"lies outside the box (r_max {box_[0] / MM:g} mm)", what)
        for value in (z0, z1):
            if not box_[1] <= value * MM <= box_[2]:
                raise sec.error(f"lies outside the box (z {box_[1] / MM:g} … {box_[2] / MM:g} mm)", "z")
        probes.append(Probe(name, r0 * MM, z0 * MM, r1 * MM, z1 * MM))
    return probes


def oversize_key(design: Design, key: str, message: str) -> tuple[str, str]:
    """(key, message) of a mesh or grid refused for its size at the size limit `key` (e.g. solver.max_cells):
    the limit itself when the config sets it, else the geometry's largest dimension (a slip such as 2701 mm
    for 2.701 is the usual cause), else `key` still."""
    section, _, limit = key.partition(".")
    if isinstance(design.raw.get(section), dict) and limit in design.raw[section]:
        return key, message
    largest = _largest_dimension(design.raw.get("geometry"))
    if largest is None:
        return key, message
    name, value = largest
    return f"geometry.{name}", f"{value:g} mm, the geometry's largest dimension: {message}"


def _largest_dimension(geometry: object) -> tuple[str, float] | None:
    """(key, mm) of the largest number among the geometry's own keys (a template's dimensions), if any."""
    numbers = {k: float(v) for k, v in geometry.items() if isinstance(v, int | float) and not isinstance(v, bool)} \
        if isinstance(geometry, dict) else {}
    if not numbers:
        return None
    key = max(numbers, key=lambda k: abs(numbers[k]))
    return key, numbers[key]
