"""The config's `ride:` section → the ride cases of a design point (roads × cases), SI inside.

Config units: km/h, s, mm, m, Hz, N·s/m, ms.

```yaml
ride:
  roads:                          # the road's kind is the key that names it
    - {name: D, iso8608: D, speed_kmh: 50, duration_s: 20, seed: 1}   # ISO 8608 class A-H
    - {name: step, step_mm: 50, speed_kmh: 30, at_s: 1, duration_s: 3}
    - {name: wash, corrugation_mm: 10, wavelength_m: 0.7, speed_kmh: 30, duration_s: 5}   # amplitude
    - {name: sweep, sweep_hz: [0.5, 15], sweep_rate_s_per_hz: 10, acceleration_m_s2: 1}
    - {name: belgian, csv: belgian.csv, speed_kmh: 30}   # relative to the config's folder; a speed only over x_m
  settings: [soft_0, lock]        # thesis Table 6.1 names (system/settings.py); default [soft_0]
  skyhook: [2000]                 # optional gains (N·s/m), each a case named sky<gain> ("." → "p")
  skyhook_setting: soft_0         # skyhook's base setting (blocking currents, least damping)
  delay_ms: 0                     # skyhook's first-order control delay
  settle_s: 0                     # the first seconds of every run are left out of the figures
  tolerance: 1.0e-3               # the quarter car's local error bound per step (system/quarter_car.py)
```

Road and case names become figure columns (``ride.<road>.<case>.wb_rms``), so they are words of
letters, digits, ``_`` and ``-``. Mistakes raise ConfigError at the key (file:line when known).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..base.errors import ConfigError
from ..design.model import Design
from ..io.yamlsource import Section, Source
from . import roads
from .settings import SETTING_NAMES
from .spec import located

KINDS = ("iso8608", "step_mm", "corrugation_mm", "sweep_hz", "csv")  # the key that names a road's kind
_OPTIONS: dict[str, tuple[str, ...]] = {  # the other keys each kind takes
    "iso8608": ("speed_kmh", "duration_s", "seed"),
    "step_mm": ("speed_kmh", "at_s", "duration_s", "rise_length_mm"),
    "corrugation_mm": ("wavelength_m", "speed_kmh", "duration_s", "start_s"),
    "sweep_hz": ("sweep_rate_s_per_hz", "acceleration_m_s2"),
    "csv": ("speed_kmh",),
}
RIDE_KEYS = ("roads", "settings", "skyhook", "skyhook_setting", "delay_ms", "settle_s", "tolerance")
_NAME = re.compile(r"[A-Za-z0-9_-]+")
KMH = 1 / 3.6  # m/s per km/h
MAX_RIDE_S = 3600.0  # s: the longest ride; a ride holds about RIDE_MB_PER_S of memory per simulated second
RIDE_MB_PER_S = 0.3


def too_long(duration: float) -> str | None:
    """Why a ride of `duration` (s) is refused (its memory), or None."""
    if duration <= MAX_RIDE_S:
        return None
    return (f"{duration:g} s is over the {MAX_RIDE_S:g} s a ride may last (a ride holds about {RIDE_MB_PER_S:g} MB "
            f"of memory per simulated second, {MAX_RIDE_S * RIDE_MB_PER_S / 1e3:.1f} GB at {MAX_RIDE_S:g} s); "
            "split the road into shorter runs")


@dataclass(frozen=True)
class RoadCase:
    """One road of the ride section: its name, kind (a key of `KINDS`), SI arguments and where it was written."""

    name: str
    kind: str
    args: tuple[tuple[str, Any], ...]  # keyword arguments of its `system.roads` constructor (SI)
    where: str  # file:line
    key: str  # ride.roads[i]
    wheres: tuple[tuple[str, str], ...] = ()  # (key, file:line) of each key the road gives

    def build(self) -> roads.Road:
        """The road profile; a mistake only the constructor finds is a ConfigError at this road's key."""
        args = dict(self.args)
        try:
            if self.kind == "csv":
                return roads.road_from_csv(**args)
            return _CONSTRUCTORS[self.kind](**args)
        except roads.RoadError as exc:
            key = _ROAD_KEYS.get(exc.arg or "")
            if key is None:
                raise ConfigError(self.key, str(exc), self.where) from None
            raise ConfigError(f"{self.key}.{key}", exc.detail, dict(self.wheres).get(key, self.where)) from None


# the road key of each constructor argument (`roads.RoadError.arg`), for its errors
_ROAD_KEYS = {"road_class": "iso8608", "speed": "speed_kmh", "duration": "duration_s", "seed": "seed",
              "height": "step_mm", "at": "at_s", "rise_length": "rise_length_mm", "amplitude": "corrugation_mm",
              "wavelength": "wavelength_m", "start": "start_s", "f_start": "sweep_hz", "f_end": "sweep_hz",
              "sweep_rate": "sweep_rate_s_per_hz", "acceleration": "acceleration_m_s2"}

_CONSTRUCTORS: dict[str, Callable[..., roads.Road]] = {
    "iso8608": roads.iso8608_road, "step_mm": roads.step_road, "corrugation_mm": roads.corrugation_road,
    "sweep_hz": roads.sine_sweep_road,
}


@dataclass(frozen=True)
class RideCase:
    """A case on every road: a passive setting, or skyhook of `gain` (N·s/m) on the base `setting`."""

    name: str  # the setting's name, or sky<gain>
    setting: str
    gain: float | None = None  # N·s/m; None for a passive setting


@dataclass(frozen=True)
class RideSpec:
    """The validated ``ride:`` section."""

    roads: tuple[RoadCase, ...]
    cases: tuple[RideCase, ...]
    delay: float = 0.0  # s, skyhook's control delay
    settle: float = 0.0  # s
    tolerance: float = 1e-3  # the quarter car's (`quarter_car.DEFAULT_TOLERANCE`)

    @property
    def settings(self) -> tuple[str, ...]:
        """The setting names the cases use (the valve map's settings)."""
        return tuple(dict.fromkeys(c.setting for c in self.cases))


def ride_spec(design: Design, root: Section | None = None) -> RideSpec | None:
    """The design's ``ride:`` section validated (None without one).

    `root` is the config's parsed file (its line numbers); by default the design's raw config,
    whose mistakes are then located by re-reading `design.source` when it is a file.
    """
    if root is None:
        root = Section(design.raw, "", Source(design.source))
        try:
            return ride_spec(design, root)
        except ConfigError as exc:
            raise located(exc, design.source) from None
    if not root.has("ride"):
        return None
    return _ride(root.mapping("ride"), Path(design.source).parent)


def _ride(sec: Section, folder: Path) -> RideSpec:
    sec.reject_unknown(RIDE_KEYS)
    items = sec.items("roads")
    if not items:
        raise sec.error("must list at least one road, e.g. {name: D, iso8608: D, speed_kmh: 50}", "roads")
    cases = _cases(sec)
    settle = sec.number("settle_s", 0.0, nonnegative=True, unit="s")
    out = tuple(_road(item, folder) for item in items)
    _unique(sec, "roads", [r.name for r in out])
    tolerance = sec.number("tolerance", 1e-3, positive=True)
    if not tolerance <= 0.1:
        raise sec.error(f"must be at most 0.1 (a local error bound per step, default 1e-3), got {tolerance:g}",
                        "tolerance")
    return RideSpec(out, cases, sec.number("delay_ms", 0.0, nonnegative=True, unit="ms") * 1e-3, settle, tolerance)


def _unique(sec: Section, key: str, names: list[str]) -> None:
    for k, name in enumerate(names):
        if name in names[:k]:
            raise sec.error(f"names {name!r} twice; give each a name of its own", f"{key}[{k}]" if key else None)


def _cases(sec: Section) -> tuple[RideCase, ...]:
    settings = [_setting(sec, f"settings[{k}]", s.data) for k, s in enumerate(sec.items("settings", []))]
    if not sec.has("settings"):
        settings = ["soft_0"]
    _unique(sec, "settings", settings)
    base = _setting(sec, "skyhook_setting", sec.string("skyhook_setting", "soft_0"))
    gains: list[float] = []
    for item in sec.items("skyhook", []):
        value = item.data
        if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value < math.inf:
            raise item.error(f"a skyhook gain must be a number >= 0 (N·s/m), got {value!r}")
        if value in gains:
            raise item.error(f"gives {value:g} N·s/m twice")
        gains.append(float(value))
    cases = [RideCase(s, s) for s in settings] + [RideCase(sky_name(g), base, g) for g in gains]
    if not cases:
        raise sec.error("names no case: give settings (e.g. [soft_0]) or skyhook gains", "settings")
    return tuple(cases)


def sky_name(gain: float) -> str:
    """The case name of a skyhook gain (N·s/m): ``sky2000``, ``sky1500p5``."""
    return f"sky{gain:g}".replace(".", "p").replace("+", "")


def _setting(sec: Section, key: str, name: Any) -> str:
    if name not in SETTING_NAMES:
        raise ConfigError(f"{sec.path}.{key}", f"no setting named {name!r} (settings: {', '.join(SETTING_NAMES)})",
                          sec.source.where(f"{sec.path}.{key}"))
    return name


def _road(sec: Section, folder: Path) -> RoadCase:
    if not isinstance(sec.data, dict):
        raise sec.error("each road must be a mapping, e.g. {name: D, iso8608: D, speed_kmh: 50}")
    kinds = [k for k in KINDS if sec.has(k)]
    if len(kinds) != 1:
        unknown = [k for k in sec.key_names() if k != "name" and all(k not in (o, *_OPTIONS[o]) for o in KINDS)]
        said = f"unknown road kind {unknown[0]!r}" if unknown and not kinds else (
            f"gives two road kinds ({', '.join(kinds)})" if kinds else "names no road kind")
        raise sec.error(f"{said}; give one of {', '.join(KINDS)}", unknown[0] if unknown and not kinds else None)
    kind = kinds[0]
    sec.reject_unknown(("name", kind, *_OPTIONS[kind]))
    name = sec.string("name", _default_name(sec, kind))
    if not _NAME.fullmatch(name):
        raise sec.error(f"{name!r} must be letters, digits, _ or - (it names figure columns)", "name")
    args = _ARGUMENTS[kind](sec, folder)
    wheres = tuple((k, sec.source.where(f"{sec.path}.{k}")) for k in sec.key_names())
    return RoadCase(name, kind, tuple(args.items()), sec.source.where(sec.path), sec.path, wheres)


def _default_name(sec: Section, kind: str) -> str:
    if kind == "iso8608":
        return str(sec.child("iso8608").data)
    if kind == "csv":
        return re.sub(r"[^A-Za-z0-9_-]", "_", Path(str(sec.child("csv").data)).stem)
    return kind.removesuffix("_mm").removesuffix("_hz")


def _speed(sec: Section, default: float) -> float:
    return sec.number("speed_kmh", default, positive=True, unit="km/h") * KMH


def _iso(sec: Section, folder: Path) -> dict[str, Any]:
    road_class = sec.child("iso8608").data
    if str(road_class).upper() not in roads.ISO8608_CLASSES:
        raise sec.error(f"unknown ISO 8608 class {road_class!r}; use one of A to H", "iso8608")
    return {"road_class": str(road_class).upper(), "speed": _speed(sec, 50.0),
            "duration": _duration(sec, 20.0), "seed": _seed(sec)}


def _duration(sec: Section, default: float) -> float:
    duration = sec.number("duration_s", default, positive=True, unit="s")
    why = too_long(duration)
    if why:
        raise sec.error(why, "duration_s")
    return duration


def _seed(sec: Section) -> int:
    seed = sec.integer("seed", 0)
    if seed < 0:
        raise sec.error(f"must be a whole number >= 0 (numpy's random seeds are), got {seed}", "seed")
    return seed


def _step(sec: Section, folder: Path) -> dict[str, Any]:
    return {"height": sec.number("step_mm", unit="mm") * 1e-3, "speed": _speed(sec, 30.0),
            "at": sec.number("at_s", 1.0, nonnegative=True, unit="s"),
            "duration": _duration(sec, 3.0),
            "rise_length": sec.number("rise_length_mm", 100.0, positive=True, unit="mm") * 1e-3}


def _corrugation(sec: Section, folder: Path) -> dict[str, Any]:
    return {"amplitude": sec.number("corrugation_mm", positive=True, unit="mm") * 1e-3,
            "wavelength": sec.number("wavelength_m", 0.7, positive=True, unit="m"), "speed": _speed(sec, 30.0),
            "duration": _duration(sec, 5.0),
            "start": sec.number("start_s", 0.5, nonnegative=True, unit="s")}


def _sweep(sec: Section, folder: Path) -> dict[str, Any]:
    f0, f1 = sec.numbers("sweep_hz", 2, unit="Hz")
    if not 0 < f0 < f1:
        raise sec.error(f"needs 0 < start < end Hz, got {f0:g} and {f1:g}", "sweep_hz")
    return {"f_start": f0, "f_end": f1,
            "sweep_rate": sec.number("sweep_rate_s_per_hz", 10.0, positive=True, unit="s/Hz"),
            "acceleration": sec.number("acceleration_m_s2", 1.0, positive=True, unit="m/s²")}


def _csv(sec: Section, folder: Path) -> dict[str, Any]:
    path = Path(sec.string("csv"))
    return {"path": str(path if path.is_absolute() else folder / path),
            "speed": _speed(sec, 30.0) if sec.has("speed_kmh") else None}


_ARGUMENTS: dict[str, Callable[[Section, Path], dict[str, Any]]] = {
    "iso8608": _iso, "step_mm": _step, "corrugation_mm": _corrugation, "sweep_hz": _sweep, "csv": _csv}


def check_ride(spec: RideSpec) -> None:
    """Build every road once, so a mistake only the road finds (a speed past the band, a bad CSV) fails early;
    and check that `settle_s` leaves part of every road."""
    for case in spec.roads:
        road = case.build()
        why = too_long(road.duration)
        if why:
            raise ConfigError(case.key, f"the road's {why}", case.where)
        if spec.settle >= road.duration:
            raise ConfigError(case.key, f"settle_s ({spec.settle:g} s) leaves nothing of this "
                                        f"{road.duration:g} s road", case.where)
