"""The config's `strut:` and `vehicle:` sections → validated specs (SI inside).

Config units: mm, mm², L, bar, N, kg, kN/m, N·s/m, mm/s.

```yaml
strut:
  piston_diameter_mm: 45          # or piston_area_mm2
  static_load_N: null             # default: vehicle.sprung_mass_kg × g
  damping_coil: small             # default: the config's first coil
  blocking_coil: large            # default: the config's second coil
  friction_N: 0                   # Coulomb seal friction (exact stick–slip, no regularisation)
  valve_dp_scale: 1               # scales every valve ΔP (the thesis' 10 % valve: 0.1)
  max_velocity_mm_s: 2000         # the flow grid reaches 3 × A_p × this
  bump_stop: {free_mm: 60, length_mm: 60, stiffness_kN_m: 30}     # compression stop (null: none)
  rebound_stop: {free_mm: 80, length_mm: 20, stiffness_kN_m: 100} # extension stop (null: none)
  large: {gas_volume_L: 1.0, precharge_bar: 15, polytropic_index: 1.0}
  small: {gas_volume_L: 0.2, precharge_bar: 15, polytropic_index: 1.0}
vehicle:
  sprung_mass_kg: 497
  unsprung_mass_kg: 115
  tyre_stiffness_kN_m: 220
  tyre_damping_Ns_m: 100
```

Statics. Each accumulator is charged to `precharge_bar` at `gas_volume_L` (no oil in it) at
ambient temperature. At the static position x = 0 the strut carries the static load, so the gas of
both accumulators is at P_s = static_load / A_p; the oil fill (ride height) is levelled to that
position. The charge and the static state are both at ambient temperature, so they are related
isothermally: V_s = V_pre·p_pre/P_s (a precharge at or above P_s would leave the accumulator
without oil, which is refused). About the static state the gas follows p·V^n = P_s·V_s^n.

Stops (`stops.py`): contact after `free_mm` of travel from the static position, `stiffness_kN_m` at
contact, stiffening without bound as the elastomer's `length_mm` is crushed (null: a linear stop), so
the stroke is free + length each way. The defaults are reconstructed (no published 4S4 stroke was
found): a Land Rover Defender corner's wheel travel of about 220 mm, split 120 mm bump / 100 mm rebound,
with a 60 mm microcellular polyurethane jounce bumper (30 kN/m at touch: 7 kN at 80 % crush, 34 kN at
95 %) and a short, stiffer rebound stop.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..base.errors import ConfigError
from ..base.units import BAR, MM, MM2
from ..design.model import Design
from ..io.yamlsource import Section, Source, load_yaml
from .stops import Stops, StopSpec

GRAVITY = 9.80665  # m/s²
LITRE = 1e-3  # m³ per L
PATHS = ("large", "small")

# Defaults. The thesis gives the vehicle (§7.1) and, through Grobler's MR4S4 (ch. 2, text at Fig. 2.9), the
# static gas volumes: 0.5 L behind the large and 0.1 L behind the small accumulator (soft 0.6 L, hard 0.1 L).
# The rest is reconstructed: no public 4S4 strut dimension was found (Els 2006, Theron & Els 2007 were searched for).
DEFAULT_PISTON_DIAMETER_MM = 45.0  # reconstructed: the hard setting then leaks near the thesis' 25 mm (Fig. 6.10)
DEFAULT_PRECHARGE_BAR = 15.0  # reconstructed: with the charge volumes below gives the thesis' static volumes
DEFAULT_GAS_VOLUME_L = {"large": 1.0, "small": 0.2}  # reconstructed: V_s ≈ 0.49 / 0.098 L at P_s = 30.7 bar
DEFAULT_SPRUNG_KG = 497.0  # thesis §7.1 (Land Rover Defender quarter)
DEFAULT_UNSPRUNG_KG = 115.0  # thesis §7.1
DEFAULT_TYRE_KN_M = 220.0  # thesis §7.1
DEFAULT_TYRE_NS_M = 100.0  # thesis §7.1
DEFAULT_MAX_VELOCITY_MM_S = 2000.0  # strut velocities the flow grid must cover (×3 margin)
DEFAULT_STOPS = {  # reconstructed (module docstring): free travel mm, elastomer length mm, contact stiffness kN/m
    "bump_stop": (60.0, 60.0, 30.0),
    "rebound_stop": (80.0, 20.0, 100.0),
}


@dataclass(frozen=True)
class PathSpec:
    """One flow path: its accumulator's charge (m³ at precharge Pa) and polytropic index."""

    name: str
    gas_volume: float  # m³ at precharge
    precharge: float  # Pa
    polytropic_index: float  # 1.0 (isothermal, the thesis) … 1.4 (adiabatic)

    def static_volume(self, static_pressure: float) -> float:
        """m³ of gas at the static pressure (Pa): isothermal from the charge."""
        return self.gas_volume * self.precharge / static_pressure


@dataclass(frozen=True)
class VehicleSpec:
    sprung_mass: float = DEFAULT_SPRUNG_KG  # kg
    unsprung_mass: float = DEFAULT_UNSPRUNG_KG  # kg
    tyre_stiffness: float = DEFAULT_TYRE_KN_M * 1e3  # N/m
    tyre_damping: float = DEFAULT_TYRE_NS_M  # N·s/m

    @property
    def locked_frequency(self) -> float:
        """Hz: both masses bouncing on the tyre, √(k_t/(m_s + m_us))/2π."""
        return math.sqrt(self.tyre_stiffness / (self.sprung_mass + self.unsprung_mass)) / (2 * math.pi)


@dataclass(frozen=True)
class StrutSpec:
    piston_area: float  # m²
    large: PathSpec
    small: PathSpec
    damping_coil: str
    blocking_coil: str
    static_load: float  # N
    friction: float = 0.0  # N, Coulomb
    valve_dp_scale: float = 1.0
    max_velocity: float = DEFAULT_MAX_VELOCITY_MM_S * MM  # m/s
    stops: Stops = Stops()

    @property
    def paths(self) -> tuple[PathSpec, PathSpec]:
        return (self.large, self.small)

    @property
    def static_pressure(self) -> float:
        """Pa at the static position: the static load over the piston area."""
        return self.static_load / self.piston_area

    def static_volumes(self) -> tuple[float, float]:
        """m³ of gas in (large, small) at the static position."""
        return tuple(p.static_volume(self.static_pressure) for p in self.paths)

    @property
    def max_flow(self) -> float:
        """m³/s the valve tables must reach: 3 × A_p × max velocity."""
        return 3.0 * self.piston_area * self.max_velocity


@dataclass(frozen=True)
class SystemSpec:
    strut: StrutSpec
    vehicle: VehicleSpec
    defaults: tuple[str, ...] = ()  # the sections the config leaves out (defaults stand in): of strut, vehicle


SYSTEM_SECTIONS = ("strut", "ride")  # a config with either has system figures


def has_system(raw: Mapping) -> bool:
    """Whether a config (as written) has system figures: a ``strut:`` or ``ride:`` section."""
    return any(k in raw for k in SYSTEM_SECTIONS)


def system_spec(design: Design) -> SystemSpec:
    """Validate the `strut:` and `vehicle:` sections of a design's config (both optional).

    A mistake is a ConfigError at its key, with the file:line of the key when `design.source` is a
    readable config file (the design's raw config keeps no lines; the file is re-read only then).
    """
    root = Section(design.raw, "", Source(design.source))
    try:
        vehicle = _vehicle(root.mapping("vehicle", {}))
        return SystemSpec(_strut(root.mapping("strut", {}), design, vehicle), vehicle,
                          tuple(name for name in ("strut", "vehicle") if not root.has(name)))
    except ConfigError as exc:
        raise located(exc, design.source) from None


def located(exc: ConfigError, source: str) -> ConfigError:
    """`exc` with the file:line of its key, when `source` is a readable config file (the file alone when the
    key's section is not written in it: a default's mistake)."""
    try:
        if not Path(source).is_file():
            return exc
        marks = load_yaml(source).source
    except ConfigError:
        return exc
    section = exc.key.split(".")[0].split("[")[0]
    return ConfigError(exc.key, exc.message, marks.where(exc.key) if section in marks.marks else source)


MAX_TYRE_DEFLECTION = 0.1  # m: a tyre's sidewall (a 235/85 R16 has about 0.2 m) cannot deflect much more
MAX_STATIC_PRESSURE = 350 * BAR  # Pa: the usual rating of hydraulic accumulators and seals


def implausible(system: SystemSpec, source: str = "") -> list[str]:
    """One line per implausible static figure of the strut and the vehicle: the figure and its bound.

    The static tyre deflection (sprung + unsprung weight over the tyre stiffness) and the strut's static
    pressure (static load over the piston area). `source` (the config) starts each line, with the
    section's line when it is a readable file.
    """
    vehicle, strut = system.vehicle, system.strut
    out = []
    deflection = (strut.static_load + vehicle.unsprung_mass * GRAVITY) / vehicle.tyre_stiffness
    if deflection > MAX_TYRE_DEFLECTION:
        at = _where(source, "vehicle")
        out.append(f"{at}vehicle: the static tyre deflection is {deflection / MM:.4g} mm ((static load + unsprung "
                   f"weight) / tyre stiffness), above the {MAX_TYRE_DEFLECTION / MM:g} mm a tyre can give; check "
                   "sprung_mass_kg, unsprung_mass_kg and tyre_stiffness_kN_m (kg, kN/m)")
    if strut.static_pressure > MAX_STATIC_PRESSURE:
        at = _where(source, "strut")
        out.append(f"{at}strut: the static pressure is {strut.static_pressure / BAR:.4g} bar (static load "
                   f"{strut.static_load / 1e3:.4g} kN over the piston), above the {MAX_STATIC_PRESSURE / BAR:g} bar "
                   "of usual accumulators and seals; check vehicle.sprung_mass_kg, strut.static_load_N and the "
                   "piston size")
    return out


def _where(source: str, key: str) -> str:
    """``file:line: `` of a section, ``file: `` when its line is unknown, nothing without a source."""
    if not source:
        return ""
    try:
        return f"{load_yaml(source).source.where(key) if Path(source).is_file() else source}: "
    except ConfigError:
        return f"{source}: "


def _vehicle(sec: Section) -> VehicleSpec:
    sec.reject_unknown(("sprung_mass_kg", "unsprung_mass_kg", "tyre_stiffness_kN_m", "tyre_damping_Ns_m"))
    return VehicleSpec(
        sprung_mass=sec.number("sprung_mass_kg", DEFAULT_SPRUNG_KG, positive=True, unit="kg"),
        unsprung_mass=sec.number("unsprung_mass_kg", DEFAULT_UNSPRUNG_KG, positive=True, unit="kg"),
        tyre_stiffness=sec.number("tyre_stiffness_kN_m", DEFAULT_TYRE_KN_M, positive=True, unit="kN/m") * 1e3,
        tyre_damping=sec.number("tyre_damping_Ns_m", DEFAULT_TYRE_NS_M, nonnegative=True, unit="N·s/m"),
    )


STRUT_KEYS = ("piston_diameter_mm", "piston_area_mm2", "static_load_N", "damping_coil", "blocking_coil",
              "friction_N", "valve_dp_scale", "max_velocity_mm_s", *PATHS, *DEFAULT_STOPS)


def _strut(sec: Section, design: Design, vehicle: VehicleSpec) -> StrutSpec:
    sec.reject_unknown(STRUT_KEYS)
    area = _piston_area(sec)
    load = sec.number("static_load_N", vehicle.sprung_mass * GRAVITY, positive=True, unit="N")
    damping, blocking = _coils(sec, design)
    paths = {name: _path(sec.mapping(name, {}), name) for name in PATHS}
    for name, path in paths.items():
        if path.precharge >= load / area:
            raise sec.mapping(name, {}).error(
                f"precharge {path.precharge / BAR:.4g} bar must be below the static pressure "
                f"{load / area / BAR:.4g} bar (static load / piston area), else the accumulator holds no oil",
                "precharge_bar")
    return StrutSpec(
        piston_area=area,
        large=paths["large"],
        small=paths["small"],
        damping_coil=damping,
        blocking_coil=blocking,
        static_load=load,
        friction=sec.number("friction_N", 0.0, nonnegative=True, unit="N"),
        valve_dp_scale=sec.number("valve_dp_scale", 1.0, positive=True),
        max_velocity=sec.number("max_velocity_mm_s", DEFAULT_MAX_VELOCITY_MM_S, positive=True, unit="mm/s") * MM,
        stops=Stops(*(_stop(sec, key) for key in DEFAULT_STOPS)),
    )


def _stop(sec: Section, key: str) -> StopSpec | None:
    """A stop from its mapping (defaults `DEFAULT_STOPS`); `key: null` removes it."""
    if sec.has(key) and sec.data.get(key) is None:
        return None
    sub = sec.mapping(key, {})
    sub.reject_unknown(("free_mm", "length_mm", "stiffness_kN_m"))
    free, length, stiffness = DEFAULT_STOPS[key]
    linear = sub.has("length_mm") and sub.data.get("length_mm") is None
    return StopSpec(free=sub.number("free_mm", free, nonnegative=True, unit="mm") * MM,
                    stiffness=sub.number("stiffness_kN_m", stiffness, positive=True, unit="kN/m") * 1e3,
                    length=math.inf if linear else sub.number("length_mm", length, positive=True, unit="mm") * MM)


def _piston_area(sec: Section) -> float:
    if sec.has("piston_diameter_mm") and sec.has("piston_area_mm2"):
        raise sec.error("give piston_diameter_mm or piston_area_mm2, not both", "piston_area_mm2")
    if sec.has("piston_area_mm2"):
        return sec.number("piston_area_mm2", positive=True, unit="mm²") * MM2
    d = sec.number("piston_diameter_mm", DEFAULT_PISTON_DIAMETER_MM, positive=True, unit="mm") * MM
    return math.pi * d**2 / 4.0


def _coils(sec: Section, design: Design) -> tuple[str, str]:
    names = [c.name for c in design.geometry.coils]
    if len(names) < 2 and not (sec.has("damping_coil") and sec.has("blocking_coil")):
        raise sec.error(f"the strut needs a damping and a blocking coil; the valve has only {', '.join(names)}",
                        "blocking_coil")
    damping = sec.string("damping_coil", names[0], choices=tuple(names))
    blocking = sec.string("blocking_coil", names[1] if len(names) > 1 else names[0], choices=tuple(names))
    if damping == blocking:
        raise sec.error(f"must differ from damping_coil ({damping!r})", "blocking_coil")
    return damping, blocking


def _path(sec: Section, name: str) -> PathSpec:
    sec.reject_unknown(("gas_volume_L", "precharge_bar", "polytropic_index"))
    n = sec.number("polytropic_index", 1.0, positive=True)
    if not 1.0 <= n <= 1.4:
        raise sec.error(f"must lie between 1.0 (isothermal) and 1.4 (adiabatic), got {n:g}", "polytropic_index")
    return PathSpec(
        name=name,
        gas_volume=sec.number("gas_volume_L", DEFAULT_GAS_VOLUME_L[name], positive=True, unit="L") * LITRE,
        precharge=sec.number("precharge_bar", DEFAULT_PRECHARGE_BAR, positive=True, unit="bar") * BAR,
        polytropic_index=n,
    )
