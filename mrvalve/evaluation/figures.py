"""The scalar figures of an evaluation as named columns: the one table of names, units and labels.

Sweeps, the optimiser's objectives and constraints, and the trade-off plots
all address a design's figures by column name. The names are made and read
here, and nowhere else:

- ``<state>.<quantity>_<unit>`` for each coil state (``all.blocking_dp_bar``);
- ``step_<coil>.<quantity>_ms`` for each supply step (``step_small.current_t95_ms``);
- ``req<k>.<kind>.value`` / ``req<k>.<kind>.margin`` for requirement k;
- ``gap_mm`` for the design itself;
- ``ride.<road>.<case>.<quantity>`` for the quarter car's figures on each road of the config's ``ride:``
  section, per setting or skyhook case (``ride.D.soft_0.wb_rms``, m/s²), and ``strut.<quantity>`` /
  ``strut.<setting>.<quantity>`` for the strut's (``strut.lock.blocking_force``, N). These are made by
  `mrvalve.system.figures`; their quantities carry no unit suffix, their units are in `SYSTEM_QUANTITIES`.

Values are in the display units the names end with (bar, kA/m, W, L/s, ms, mm), or those of
`SYSTEM_QUANTITIES`; None where a figure is not defined (a step that never reaches 95 %, a ride
that bottoms the strut out).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass

from ..base.units import BAR
from .evaluate import Evaluation, StateResult
from .stepmodel import CoilStep

UNITS = {"ms": "ms", "bar": "bar", "kApm": "kA/m", "W": "W", "lps": "L/s", "mm": "mm"}  # name suffix → unit
SIGNALS = ("current", "field", "pressure")  # step signals with 63 % / 95 % times
LEVEL_NAMES = ("63", "95")  # the 63.2 % and 95 % levels of risetime.LEVELS, as they appear in names
_WORDS = {
    "gap_H": "gap |H| over the poles",
    "blocking_dp": "blocking ΔP",
    "dp_max_flow": "ΔP at the largest flow",
    "power": "power",
    "field_saturation_flow": "flow where the field ΔP saturates",
    "L_over_R": "L/R",
}
# system figures: quantity → (unit, better: min | max, words of the label)
SYSTEM_QUANTITIES: dict[str, tuple[str, str, str]] = {
    "wb_rms": ("m/s²", "min", "BS 6841 Wb-weighted RMS acceleration"),
    "wk_rms": ("m/s²", "min", "ISO 2631-1 Wk-weighted RMS acceleration"),
    "acc_rms": ("m/s²", "min", "RMS acceleration"),
    "travel_rms": ("mm", "min", "RMS suspension travel"),
    "travel_max": ("mm", "min", "largest suspension travel"),
    "tyre_load_rms": ("N", "min", "RMS dynamic tyre load"),
    "stop_contacts": ("count", "min", "bump- and rebound-stop contacts"),
    "stop_time": ("s", "min", "time on the bump or rebound stop"),
    "stop_force_max": ("N", "min", "largest stop force"),
    "lift_off_time": ("s", "min", "time the tyre is off the road"),
    "static_pressure": ("bar", "", "static pressure"),
    "blocking_dp": ("bar", "max", "valve yield ΔP"),
    "blocking_force": ("N", "max", "compression force at which the strut starts to leak"),
}
RIDE_QUANTITIES = ("wb_rms", "wk_rms", "acc_rms", "travel_rms", "travel_max", "tyre_load_rms", "stop_contacts",
                   "stop_time", "stop_force_max", "lift_off_time")
_SYSTEM = re.compile(rf"(?:ride\.(?P<road>[^.]+)\.(?P<case>[^.]+)\.(?P<ride>{'|'.join(RIDE_QUANTITIES)})"
                     rf"|strut\.(?:(?P<setting>[^.]+)\.)?(?P<strut>static_pressure|blocking_dp|blocking_force))")
_COLUMN = re.compile(r"(?:(?P<scope>[^.]+)\.)?(?P<body>[^.]+)")
_REQUIREMENT = re.compile(r"req(?P<index>\d+)\.(?P<kind>[^.]+)\.(?P<part>value|margin)")
_QUANTITY = re.compile(rf"(?P<name>.+)_(?P<unit>{'|'.join(UNITS)})")


@dataclass(frozen=True)
class Column:
    """What a figure column holds: where (a state, a step, a requirement or the design), what, in which unit."""

    name: str
    scope: str  # "state", "step", "requirement" or "design"
    where: str  # the state's name, the step's coil ("all" for all coils), the requirement's index, or ""
    quantity: str  # e.g. "blocking_dp", "current_t95", a requirement kind
    unit: str  # display unit ("" for margins and requirement values)
    part: str = ""  # for requirements: "value" or "margin"
    sense: str = ""  # which way is better, for the system figures: "min", "max" or "" (neither)

    @property
    def label(self) -> str:
        """Readable axis label: ``all.blocking_dp_bar`` → ``all coils on: blocking ΔP (bar)``."""
        times = re.fullmatch(rf"({'|'.join(SIGNALS)})_t({'|'.join(LEVEL_NAMES)})", self.quantity)
        text = (f"{times.group(1)} {times.group(2)} % time" if times
                else _WORDS.get(self.quantity, self.quantity.replace("_", " ")))
        if self.scope == "requirement":
            text = f"requirement {self.where} ({self.quantity}): {self.part}"
        if self.scope in ("ride", "strut"):
            text = SYSTEM_QUANTITIES[self.quantity][2]
        return f"{_where(self)}{text}" + (f" ({self.unit})" if self.unit else "")


def _where(column: Column) -> str:
    if column.scope == "step":
        return "step on all coils: " if column.where == "all" else f"step on the {column.where} coil: "
    if column.scope == "ride":
        road, case = column.where.split(".")
        return f"ride on {road}, {case}: "
    if column.scope == "strut":
        return f"strut in {column.where}: " if column.where else "strut: "
    if column.scope == "state":
        return {"off": "coils off: ", "all": "all coils on: "}.get(column.where, f"{column.where}: ")
    return ""


def parse_column(name: str) -> Column:
    """The meaning of a figure column name (see the module docstring); a parameter column parses as
    a design figure without a unit."""
    req = _REQUIREMENT.fullmatch(name)
    if req:
        return Column(name, "requirement", req["index"], req["kind"], "", req["part"])
    system = _SYSTEM.fullmatch(name)
    if system:
        quantity = system["ride"] or system["strut"]
        unit, sense, _ = SYSTEM_QUANTITIES[quantity]
        where = f"{system['road']}.{system['case']}" if system["ride"] else (system["setting"] or "")
        return Column(name, "ride" if system["ride"] else "strut", where, quantity, unit, sense=sense)
    match = _COLUMN.fullmatch(name)
    scope, body = (match["scope"] or "", match["body"]) if match else (name.rpartition(".")[0], name.rpartition(".")[2])
    quantity = _QUANTITY.fullmatch(body)
    what, unit = (quantity["name"], UNITS[quantity["unit"]]) if quantity else (body, "")
    if not scope:
        return Column(name, "design", "", what, unit)
    if scope.startswith("step_"):
        return Column(name, "step", scope.removeprefix("step_"), what, unit)
    return Column(name, "state", scope, what, unit)


def is_figure(name: str) -> bool:
    """Whether a column name is an evaluator figure (it ends with a unit, or is a requirement's)."""
    column = parse_column(name)
    return column.scope == "requirement" or bool(column.unit)


def requirement_margins(columns: Mapping[str, float | None]) -> list[tuple[int, float | None]]:
    """(requirement index, relative margin) of every ``req<k>.<kind>.margin`` column, by index."""
    out = []
    for name, value in columns.items():
        column = parse_column(name)
        if column.scope == "requirement" and column.part == "margin":
            out.append((int(column.where), value))
    return sorted(out, key=lambda item: item[0])


def state_column(state: str, quantity: str, unit: str) -> str:
    """``<state>.<quantity>_<unit>``; `unit` is a key of `UNITS`."""
    return f"{state}.{quantity}_{unit}"


def step_column(coil: str, quantity: str) -> str:
    """``step_<coil>.<quantity>``; `quantity` ends with its unit (``current_t95_ms``), `coil` may be ``all``."""
    return f"step_{coil}.{quantity}"


def requirement_column(index: int, kind: str, part: str) -> str:
    """``req<index>.<kind>.<part>``; `part` is ``value`` or ``margin``."""
    return f"req{index}.{kind}.{part}"


def renamed_column(name: str, state: Mapping[str, str] | None = None, coil: Mapping[str, str] | None = None) -> str:
    """The column `name` with its state renamed by `state` or its step's coil by `coil` (names not in a map, and
    every other kind of column, stay as they are)."""
    column = parse_column(name)
    head, _, rest = name.partition(".")
    if column.scope == "step" and coil is not None:
        stepped = head.removeprefix("step_")
        return step_column(coil.get(stepped, stepped), rest)
    if column.scope == "state" and state is not None:
        return f"{state.get(head, head)}.{rest}"
    return name


def ride_column(road: str, case: str, quantity: str) -> str:
    """``ride.<road>.<case>.<quantity>``; `quantity` is one of `RIDE_QUANTITIES`."""
    return f"ride.{road}.{case}.{quantity}"


def strut_column(quantity: str, setting: str = "") -> str:
    """``strut.<quantity>`` or ``strut.<setting>.<quantity>``; `quantity` is a key of `SYSTEM_QUANTITIES`."""
    return f"strut.{setting}.{quantity}" if setting else f"strut.{quantity}"


def figure_columns(ev: Evaluation) -> dict[str, float | None]:
    """Every scalar figure of an evaluation as a flat column (display units), in a stable order."""
    out: dict[str, float | None] = {}
    for s in ev.states:
        out.update(_state_figures(s))
    for st in ev.steps:
        out.update(_step_figures(st))
    for k, r in enumerate(ev.requirements):
        out[requirement_column(k, r.kind, "value")] = r.value
        out[requirement_column(k, r.kind, "margin")] = r.margin
    out["gap_mm"] = ev.annulus.gap * 1e3
    return out


def _state_figures(s: StateResult) -> dict[str, float]:
    name = s.state.name
    return {
        state_column(name, "gap_H", "kApm"): s.gap_h_active / 1e3,
        state_column(name, "blocking_dp", "bar"): s.blocking_dp / BAR,
        state_column(name, "dp_max_flow", "bar"): float(s.dp.total[-1] / BAR),
        state_column(name, "power", "W"): s.power,
        state_column(name, "field_saturation_flow", "lps"): s.saturation_flow * 1e3,
    }


def step_quantities(st: CoilStep) -> dict[str, float | None]:
    """A step's figures by quantity name (``L_over_R_ms``, ``current_t63_ms``, …), ms; None where not reached.

    The `evaluate` report's responses and the ``step_<coil>.`` columns are both these.
    """
    out = {"L_over_R_ms": _ms(st.l_over_r)}
    for signal, times in st.times.items():
        for k, level in enumerate(LEVEL_NAMES):
            out[f"{signal}_t{level}_ms"] = _ms(times[k])
    return out


def _step_figures(st: CoilStep) -> dict[str, float | None]:
    return {step_column(st.name, name): value for name, value in step_quantities(st).items()}


def _ms(t: float) -> float | None:
    """s → ms; None when not finite (a level never reached)."""
    return None if not math.isfinite(t) else t * 1e3
