"""Measured test-rig data: CSV files with units in the column names, read into SI dataclasses.

A file holds one measurement; its header row names what was measured and
decides the kind (`KINDS`, each a dataclass with that `kind` id):

``dp_flow``       flow_* and dp_* (no time), optional I_<coil>: ΔP vs flow at given currents.
``current_step``  t_* and current_*: a coil's current after a supply-voltage step at t = 0.
``field``         H_* and at least one I_<coil>: static mean gap |H| vs coil currents.
``dp_step``       t_* and dp_*: total ΔP after a supply step at t = 0, at constant flow.

Columns (quantity prefix and unit match case-insensitively, coil names
case-sensitively): ``t_s t_ms``, ``flow_lps flow_lpm flow_m3ps``,
``dp_bar dp_kPa dp_MPa dp_Pa``, ``current_A current_mA``, ``H_Apm H_kApm``,
``I_<coil>[_A|_mA]``, ``V_<coil>[_V]``, ``coil`` (text) and ``voltage_V``.
Lines starting with ``#`` and blank lines are skipped; cells are stripped.
Separators: ',' or, when the header holds no comma, ';' or tab (those files
may also write decimal commas, ``1,5``).

Step files may have a YAML sidecar with the same stem (``step.csv`` →
``step.yaml``) with the keys ``coil``, ``voltage_V``, ``voltages_V``
(coil → V), ``flow_lps``, ``noise_A`` / ``noise_bar`` (the σ of one reading,
when known: otherwise reconciliation estimates it from the data) and ``notes``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
import yaml

from ..io.cells import cell_number
from ..io.csvtable import CsvError, CsvTable, read_csv_table

MIN_ROWS = 3

# quantity -> (what it is, {unit as displayed: (multiplier, divisor) to SI})
_UNITS: dict[str, tuple[str, dict[str, tuple[int, int]]]] = {
    "t": ("time", {"s": (1, 1), "ms": (1, 1000)}),
    "flow": ("flow", {"lps": (1, 1000), "lpm": (1, 60000), "m3ps": (1, 1)}),
    "dp": ("pressure drop", {"bar": (100000, 1), "kPa": (1000, 1), "MPa": (1000000, 1), "Pa": (1, 1)}),
    "current": ("measured current", {"A": (1, 1), "mA": (1, 1000)}),
    "H": ("gap field", {"Apm": (1, 1), "kApm": (1000, 1)}),
    "voltage": ("supply voltage", {"V": (1, 1)}),
}
_COIL_UNITS: dict[str, tuple[str, dict[str, tuple[int, int]]]] = {
    "I": ("coil current", {"": (1, 1), "A": (1, 1), "mA": (1, 1000)}),
    "V": ("supply voltage", {"": (1, 1), "V": (1, 1)}),
}
_SIDECAR_KEYS = ("coil", "voltage_V", "voltages_V", "flow_lps", "noise_A", "noise_bar", "notes")

Key = tuple[str, str | None]  # (quantity, coil)
Cols = dict[Key, "_Column"]
Vals = dict[Key, np.ndarray]  # SI values, one per data row


class DataError(CsvError):
    """A measured-data file or its sidecar that cannot be read; the message names file, line and column."""


class _FromFile:
    """What every measurement has: the file it was read from (`path`), and what its kind is (class data)."""

    kind: ClassVar[str]  # the kind's id: KINDS, DatasetFit.kind, effects' `touches`
    columns: ClassVar[frozenset[str]]  # the column quantities its file may hold
    takes: ClassVar[str]  # those columns, as error messages describe them
    values_field: ClassVar[str]  # the field holding the measured values
    what: ClassVar[str]  # the measured quantity, as an axis label
    unit: ClassVar[str]  # the unit values are shown in
    scale: ClassVar[float]  # SI value × scale = value in `unit`

    path: str

    @property
    def label(self) -> str:
        """The file's name."""
        return Path(self.path).name

    @property
    def values(self) -> np.ndarray:
        """The measured values (SI: Pa, A or A/m), one per row."""
        return getattr(self, self.values_field)

    @staticmethod
    def fits(have: set[str]) -> bool:
        """Whether a header holding the column quantities `have` is this kind."""
        raise NotImplementedError


class Static(_FromFile):
    """A measurement at given coil currents (`currents`, (n, n_coils) A), one row per point."""

    currents: np.ndarray


class Step(_FromFile):
    """A measurement after a supply step at t = 0 from rest: samples at `t` (s), stepped `voltages` (V)."""

    t: np.ndarray
    voltages: dict[str, float]


@dataclass(frozen=True)
class FlowCurve(Static):
    """Pressure drop vs flow at given coil currents; coils without an I_ column are at 0 A."""

    kind: ClassVar[str] = "dp_flow"
    columns: ClassVar[frozenset[str]] = frozenset({"flow", "dp", "I"})
    takes: ClassVar[str] = "flow_* and dp_* without time, optionally I_<coil>"
    values_field: ClassVar[str] = "dp"
    what: ClassVar[str] = "ΔP"
    unit: ClassVar[str] = "bar"
    scale: ClassVar[float] = 1e-5

    path: str
    flow: np.ndarray  # m³/s, ≥ 0
    dp: np.ndarray  # Pa
    currents: np.ndarray  # (n, n_coils) A, columns in the order of the reader's coil_names
    lines: np.ndarray  # 1-based source line of each row

    @staticmethod
    def fits(have: set[str]) -> bool:
        return "flow" in have and "dp" in have and "t" not in have


@dataclass(frozen=True)
class CurrentStep(Step):
    """Current (A) of `coil` after a supply step at t = 0 (s) from rest; `voltages` (V) lists every stepped coil."""

    kind: ClassVar[str] = "current_step"
    columns: ClassVar[frozenset[str]] = frozenset({"t", "current", "coil", "voltage", "V"})
    takes: ClassVar[str] = "t_* and current_*, optionally coil, voltage_V and V_<coil>"
    values_field: ClassVar[str] = "current"
    what: ClassVar[str] = "current"
    unit: ClassVar[str] = "A"
    scale: ClassVar[float] = 1.0

    path: str
    t: np.ndarray  # s, strictly increasing, ≥ 0
    current: np.ndarray  # A, of `coil`
    coil: str
    voltages: dict[str, float]  # V, includes `coil`; coils not listed are idle
    lines: np.ndarray
    noise: float | None = None  # A, σ of a reading when known (sidecar noise_A), else estimated from the data

    @staticmethod
    def fits(have: set[str]) -> bool:
        return "t" in have and "current" in have


@dataclass(frozen=True)
class FieldCurve(Static):
    """Static mean gap |H| (A/m) vs coil currents (A); coils without an I_ column are at 0 A."""

    kind: ClassVar[str] = "field"
    columns: ClassVar[frozenset[str]] = frozenset({"H", "I"})
    takes: ClassVar[str] = "H_* and at least one I_<coil>"
    values_field: ClassVar[str] = "h"
    what: ClassVar[str] = "gap |H|"
    unit: ClassVar[str] = "kA/m"
    scale: ClassVar[float] = 1e-3

    path: str
    currents: np.ndarray  # (n, n_coils) A
    h: np.ndarray  # A/m, ≥ 0
    lines: np.ndarray

    @staticmethod
    def fits(have: set[str]) -> bool:
        return "H" in have and "I" in have

    @property
    def varied(self) -> int:
        """Index of the coil whose current varies most (the curve's abscissa)."""
        return int(np.argmax(np.ptp(self.currents, axis=0)))


@dataclass(frozen=True)
class PressureStep(Step):
    """Total pressure drop (Pa) after a supply step at t = 0 (s), at constant flow (m³/s)."""

    kind: ClassVar[str] = "dp_step"
    columns: ClassVar[frozenset[str]] = frozenset({"t", "dp", "flow", "coil", "voltage", "V"})
    takes: ClassVar[str] = "t_* and dp_*, optionally flow_*, coil, voltage_V and V_<coil>"
    values_field: ClassVar[str] = "dp"
    what: ClassVar[str] = "ΔP"
    unit: ClassVar[str] = "bar"
    scale: ClassVar[float] = 1e-5

    path: str
    t: np.ndarray  # s, strictly increasing, ≥ 0
    dp: np.ndarray  # Pa
    flow: float  # m³/s
    voltages: dict[str, float]  # V, the stepped coils
    lines: np.ndarray
    noise: float | None = None  # Pa, σ of a reading when known (sidecar noise_bar), else estimated from the data

    @staticmethod
    def fits(have: set[str]) -> bool:
        return "t" in have and "dp" in have


Measurement = FlowCurve | CurrentStep | FieldCurve | PressureStep
KIND_TYPES: tuple[type[Measurement], ...] = (FlowCurve, CurrentStep, FieldCurve, PressureStep)
KINDS = tuple(k.kind for k in KIND_TYPES)  # "dp_flow", "current_step", "field", "dp_step"


@dataclass(frozen=True)
class _Column:
    index: int  # 0-based
    name: str
    quantity: str
    coil: str | None = None
    mul: int = 1
    div: int = 1

    @property
    def key(self) -> Key:
        return (self.quantity, self.coil)

    @property
    def label(self) -> str:
        return f"column {self.index + 1} ({self.name})"


_Table = CsvTable  # header, rows and their source lines (mrvalve.io.csvtable)


@dataclass(frozen=True)
class _Sidecar:
    path: str
    coil: str | None = None
    voltage: float | None = None  # V, of the measured coil
    voltages: dict[str, float] = field(default_factory=dict)  # V
    flow: float | None = None  # m³/s
    noise: dict[str, float] = field(default_factory=dict)  # "A" / "bar" → σ in SI (A, Pa)

    def where(self, key: str) -> str:
        return f"{self.path} (key {key})"


@dataclass(frozen=True)
class _Given:
    value: float | str
    where: str


# --- reading the table -------------------------------------------------------------------------


def _read_table(path: str | Path) -> _Table:
    try:
        tab = read_csv_table(path, example="t_s,current_A")
        tab.check_widths()
    except CsvError as exc:
        raise DataError(str(exc), exc.path, exc.line, exc.column) from None
    return tab


# --- the header --------------------------------------------------------------------------------


def coil_list(coils: Sequence[str]) -> str:
    return ", ".join(coils) if coils else "none (no coils are defined)"


def _accepted(coils: Sequence[str]) -> str:
    plain = [f"{q}_{u}" for q, (_, units) in _UNITS.items() for u in units]
    return f"{', '.join(plain)}, coil, I_<coil>[_A|_mA] or V_<coil>[_V], with <coil> one of {coil_list(coils)}"


def _unit(units: dict[str, tuple[int, int]], written: str) -> str | None:
    return next((u for u in units if u.lower() == written.lower()), None)


def _names(q: str, coil: str | None = None) -> str:
    units = (_COIL_UNITS if coil else _UNITS)[q][1]
    stem = f"{q}_{coil}" if coil else q
    names = [f"{stem}_{u}" if u else stem for u in units]
    return f"{', '.join(names[:-1])} or {names[-1]}" if len(names) > 1 else names[0]


def _coil_column(at: str, i: int, name: str, q: str, rest: str, coils: Sequence[str]) -> _Column:
    what, units = _COIL_UNITS[q]
    if rest in coils:
        return _Column(i, name, q, rest, *units[""])
    stem, _, written = rest.rpartition("_")
    unit = _unit(units, written) if written else None
    if stem in coils and written:
        if unit is None:
            raise DataError(f"{at}unknown unit {written!r} for {what} (use {_names(q, stem)})")
        return _Column(i, name, q, stem, *units[unit])
    coil = stem if stem and unit is not None else rest
    raise DataError(f"{at}unknown coil {coil!r}; use one of {coil_list(coils)} (coil names are case-sensitive)")


def _column(tab: _Table, i: int, name: str, coils: Sequence[str]) -> _Column:
    at = f"{tab.path}:{tab.header_line}: column {i + 1} ({name}): "
    if not name:
        raise DataError(f"{tab.path}:{tab.header_line}: column {i + 1} has no name; name it or remove the separator")
    if name.lower() == "coil":
        return _Column(i, name, "coil")
    prefix, _, rest = name.partition("_")
    if prefix.upper() in _COIL_UNITS and rest:
        return _coil_column(at, i, name, prefix.upper(), rest, coils)
    q = next((k for k in _UNITS if k.lower() == prefix.lower()), None)
    if q is None:
        raise DataError(f"{at}unknown column; use {_accepted(coils)}")
    what, units = _UNITS[q]
    if not rest:
        raise DataError(f"{at}the {what} has no unit; use {_names(q)}")
    unit = _unit(units, rest)
    if unit is None:
        raise DataError(f"{at}unknown unit {rest!r} for {what} (use {_names(q)})")
    return _Column(i, name, q, None, *units[unit])


def _parse_header(tab: _Table, coils: Sequence[str]) -> Cols:
    cols: Cols = {}
    for i, name in enumerate(tab.header):
        col = _column(tab, i, name, coils)
        if col.key in cols:
            raise DataError(
                f"{tab.path}:{tab.header_line}: {col.label}: the same quantity is already in "
                f"{cols[col.key].label}; keep only one of them"
            )
        cols[col.key] = col
    return cols


def _detect_kind(tab: _Table, cols: Cols) -> type[Measurement]:
    at = f"{tab.path}:{tab.header_line}: "
    names = ", ".join(c.name for c in cols.values())
    have = {q for q, _ in cols}
    kinds = [k for k in KIND_TYPES if k.fits(have)]
    if not kinds:
        needs = "; ".join(f"{k.kind} needs {k.takes}" for k in KIND_TYPES)
        raise DataError(f"{at}the columns {names} match no kind of measurement ({needs}); add or rename columns")
    if len(kinds) > 1:
        raise DataError(f"{at}the columns {names} fit both {' and '.join(k.kind for k in kinds)}; put each "
                        "measurement in its own file")
    kind = kinds[0]
    for col in cols.values():
        if col.quantity not in kind.columns:
            raise DataError(f"{at}{col.label}: does not belong in a {kind.kind} file ({kind.takes}); remove or "
                            "move it")
    return kind


# --- the cells ---------------------------------------------------------------------------------


def _at(tab: _Table, row: int, col: _Column) -> str:
    return f"{tab.path}:{tab.lines[row]}: {col.label}: "


def _number(tab: _Table, row: int, col: _Column, cell: str) -> float:
    try:
        return cell_number(cell, tab.decimal_comma)
    except ValueError as exc:
        raise DataError(f"{_at(tab, row, col)}{cell!r} {exc}") from None


def _cell(tab: _Table, row: int, col: _Column) -> float | str:
    cell = tab.rows[row][col.index]
    if not cell:
        raise DataError(f"{_at(tab, row, col)}the cell is empty; fill it in or delete the row")
    return cell if col.quantity == "coil" else _number(tab, row, col, cell)


def _parse_values(tab: _Table, cols: Cols) -> Vals:
    """Every cell, row by row (so the first bad cell is reported), in SI units."""
    got: dict[Key, list[float | str]] = {key: [] for key in cols}
    for row in range(len(tab.rows)):
        for key, col in cols.items():
            got[key].append(_cell(tab, row, col))
    return {
        key: np.array(v, dtype=object) if key[0] == "coil" else np.array(v, dtype=float) * cols[key].mul / cols[key].div
        for key, v in got.items()
    }


def _check_nonnegative(tab: _Table, col: _Column, values: np.ndarray, what: str) -> None:
    bad = np.flatnonzero(values < 0)
    if bad.size:
        row = int(bad[0])
        raise DataError(f"{_at(tab, row, col)}{what} {tab.rows[row][col.index]} is negative; give its magnitude (≥ 0)")


def _time(tab: _Table, cols: Cols, vals: Vals) -> np.ndarray:
    """The time column (s), checked ≥ 0 and strictly increasing."""
    col, t = cols[("t", None)], vals[("t", None)]
    neg = np.flatnonzero(t < 0)
    back = np.flatnonzero(np.diff(t) <= 0) + 1
    if neg.size and not (back.size and back[0] < neg[0]):
        raise DataError(
            f"{_at(tab, int(neg[0]), col)}time {tab.rows[neg[0]][col.index]} is before the step at t = 0; "
            "shift the time axis so the step is at t = 0 and drop earlier samples"
        )
    if back.size:
        row = int(back[0])
        raise DataError(
            f"{_at(tab, row, col)}time {tab.rows[row][col.index]} does not increase past "
            f"{tab.rows[row - 1][col.index]} on line {tab.lines[row - 1]}; sort the rows and drop repeated samples"
        )
    return t


def _constant(tab: _Table, col: _Column, values: np.ndarray) -> _Given:
    """The one value of a column that must not change, located at the first data row."""
    for row in range(1, len(values)):
        if values[row] != values[0]:
            raise DataError(
                f"{_at(tab, row, col)}{tab.rows[row][col.index]!r} differs from {tab.rows[0][col.index]!r} on line "
                f"{tab.lines[0]}; this column must hold the same value on every row (one step per file)"
            )
    value = values[0] if col.quantity == "coil" else float(values[0])
    return _Given(value, f"{tab.path}:{tab.lines[0]}: {col.label}")


def _currents(cols: Cols, vals: Vals, coils: Sequence[str], n: int) -> np.ndarray:
    columns = [vals.get(("I", c), np.zeros(n)) for c in coils]
    return np.column_stack(columns) if columns else np.zeros((n, 0))


def _lines(tab: _Table) -> np.ndarray:
    return np.array(tab.lines, dtype=int)


# --- the sidecar -------------------------------------------------------------------------------


def _yaml_mapping(path: Path, shown: str) -> dict:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{shown}: the sidecar cannot be read ({exc}); save it as UTF-8 text") from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{shown}:{mark.line + 1}" if mark else shown
        problem = getattr(exc, "problem", None) or "syntax error"
        raise DataError(f"{where}: the sidecar is not valid YAML ({problem}); fix its syntax") from None
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise DataError(f"{shown}: the sidecar must be a mapping of keys ({', '.join(_SIDECAR_KEYS)})")
    return raw


def _yaml_number(shown: str, key: str, value: object) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise DataError(
            f"{shown} (key {key}): {value!r} is not a finite number; write the bare number in the key's unit"
        )
    return float(value)


def check_coil(name: str, coils: Sequence[str], where: str) -> None:
    if name not in coils:
        raise DataError(
            f"{where}: unknown coil {name!r}; use one of {coil_list(coils)} (coil names are case-sensitive)"
        )


def _yaml_voltages(shown: str, raw: object, coils: Sequence[str]) -> dict[str, float]:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise DataError(f"{shown} (key voltages_V): give a mapping of coil to volts, e.g. {{small: 12}}")
    out: dict[str, float] = {}
    for coil, value in raw.items():
        check_coil(str(coil), coils, f"{shown} (key voltages_V)")
        volts = _yaml_number(shown, f"voltages_V.{coil}", value)
        if volts is None:
            raise DataError(
                f"{shown} (key voltages_V.{coil}): the voltage is missing; give it in volts or drop the coil"
            )
        out[str(coil)] = volts
    return out


def _load_sidecar(csv_path: str, coils: Sequence[str]) -> _Sidecar:
    """The optional YAML file next to a step file (same stem, .yaml); absent means empty."""
    path = Path(csv_path).with_suffix(".yaml")
    shown = str(path)
    if not path.is_file():
        return _Sidecar(shown)
    raw = _yaml_mapping(path, shown)
    for key in raw:
        if key not in _SIDECAR_KEYS:
            raise DataError(f"{shown}: unknown key {key!r} in the sidecar; use {', '.join(_SIDECAR_KEYS)}")
    coil = raw.get("coil")
    if coil is not None:
        check_coil(coil if isinstance(coil, str) else repr(coil), coils, f"{shown} (key coil)")
    flow_lps = _yaml_number(shown, "flow_lps", raw.get("flow_lps"))
    if flow_lps is not None and flow_lps < 0:
        raise DataError(f"{shown} (key flow_lps): flow {flow_lps:g} is negative; give its magnitude (≥ 0)")
    noise = {}
    for unit, scale in (("A", 1.0), ("bar", 1e5)):
        sigma = _yaml_number(shown, f"noise_{unit}", raw.get(f"noise_{unit}"))
        if sigma is not None:
            if sigma <= 0:
                raise DataError(f"{shown} (key noise_{unit}): the noise σ must be > 0 {unit}")
            noise[unit] = sigma * scale
    return _Sidecar(
        shown,
        coil,
        _yaml_number(shown, "voltage_V", raw.get("voltage_V")),
        _yaml_voltages(shown, raw.get("voltages_V"), coils),
        None if flow_lps is None else flow_lps / 1000,
        noise,
    )


# --- steps: coil, voltages, flow ---------------------------------------------------------------


def _show(value: float | str, unit: str, scale: float) -> str:
    return repr(value) if isinstance(value, str) else f"{value * scale:.6g} {unit}"


def _same(a: float | str, b: float | str) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return math.isclose(a, b, rel_tol=1e-9)


def _agree(what: str, unit: str, a: _Given | None, b: _Given, scale: float = 1.0) -> _Given:
    """`a` (or `b` when `a` is missing), after checking that both give the same value (shown × `scale` in `unit`)."""
    if a is None:
        return b
    if not _same(a.value, b.value):
        raise DataError(
            f"{b.where}: {what} is {_show(b.value, unit, scale)} but {a.where} gives {_show(a.value, unit, scale)}; "
            "make them agree or give the value only once"
        )
    return a


def _explicit_coil(tab: _Table, cols: Cols, vals: Vals, side: _Sidecar, coils: Sequence[str]) -> str | None:
    """The coil named by the `coil` column and/or the sidecar."""
    given = None
    col = cols.get(("coil", None))
    if col:
        given = _constant(tab, col, vals[col.key])
        check_coil(str(given.value), coils, given.where)
    if side.coil is not None:
        given = _agree("the coil", "", given, _Given(side.coil, side.where("coil")))
    return None if given is None else str(given.value)


def _voltage_sources(tab: _Table, cols: Cols, vals: Vals, side: _Sidecar) -> list[tuple[str, _Given]]:
    """(coil, voltage) from the V_<coil> columns, then the sidecar's voltages_V."""
    pairs = [(str(c.coil), _constant(tab, c, vals[c.key])) for c in cols.values() if c.quantity == "V"]
    return pairs + [(c, _Given(v, side.where("voltages_V"))) for c, v in side.voltages.items()]


def _coil_voltage(tab: _Table, cols: Cols, vals: Vals, side: _Sidecar, coil: str | None) -> list[tuple[str, _Given]]:
    """(coil, voltage) from the voltage_V column and the sidecar's voltage_V, which belong to `coil`."""
    col = cols.get(("voltage", None))
    given = [_constant(tab, col, vals[col.key])] if col else []
    if side.voltage is not None:
        given.append(_Given(side.voltage, side.where("voltage_V")))
    if given and coil is None:
        raise DataError(
            f"{given[0].where}: voltage_V needs the coil it was applied to; add a 'coil' column or "
            f"'coil: <name>' to {side.path}, or give V_<coil> columns instead"
        )
    return [(str(coil), g) for g in given]


def _inferred_coil(tab: _Table, side: _Sidecar, pairs: list[tuple[str, _Given]], coils: Sequence[str]) -> str:
    """The only coil with a nonzero supply voltage."""
    stepped = sorted({c for c, g in pairs if g.value != 0}, key=list(coils).index)
    if len(stepped) == 1:
        return stepped[0]
    reason = f"{' and '.join(stepped)} are stepped" if stepped else "no coil is named and none has a voltage"
    raise DataError(
        f"{tab.path}: cannot tell which coil's current was measured ({reason}); add a 'coil' column or "
        f"'coil: <name>' to {side.path}, with <name> one of {coil_list(coils)}"
    )


def _no_voltage(tab: _Table, side: _Sidecar, coil: str | None) -> DataError:
    if coil is not None:
        return DataError(
            f"{tab.path}: no supply voltage is given for coil {coil}; add a V_{coil} or voltage_V column, "
            f"or 'voltage_V: <volts>' to {side.path}"
        )
    return DataError(
        f"{tab.path}: no supply voltage is given; add V_<coil> columns or 'voltages_V: {{<coil>: <volts>}}' "
        f"to {side.path}"
    )


def _drive(
    tab: _Table, side: _Sidecar, coil: str | None, pairs: list[tuple[str, _Given]], coils: Sequence[str]
) -> dict[str, float]:
    """The stepped coils' voltages (V) in `coils` order; `coil` is kept even at 0 V."""
    given: dict[str, _Given] = {}
    for c, g in pairs:
        given[c] = _agree(f"the supply voltage of coil {c}", "V", given.get(c), g)
    if (coil is not None and coil not in given) or not given:
        raise _no_voltage(tab, side, coil)
    for c, g in given.items():
        if g.value < 0:
            raise DataError(f"{g.where}: the supply voltage of coil {c} is {g.value:g} V; a step from rest is "
                            "modelled with a positive voltage (for a reversed supply, flip the signs of the "
                            "voltage and the recorded current)")
    volts = {c: float(given[c].value) for c in coils if c in given and (given[c].value != 0 or c == coil)}
    if not any(volts.values()):
        raise DataError(f"{tab.path}: every supply voltage is 0 V, so no coil was stepped; give the stepped voltage")
    return volts


def _step_flow(tab: _Table, cols: Cols, vals: Vals, side: _Sidecar) -> float:
    """The constant flow (m³/s) of a pressure step, from a flow column and/or the sidecar."""
    given = None
    col = cols.get(("flow", None))
    if col:
        _check_nonnegative(tab, col, vals[col.key], "flow")
        given = _constant(tab, col, vals[col.key])
    if side.flow is not None:
        given = _agree("the flow", "L/s", given, _Given(side.flow, side.where("flow_lps")), scale=1000)
    if given is None:
        raise DataError(
            f"{tab.path}: no flow is given for the pressure step; add a constant {_names('flow')} column "
            f"or 'flow_lps: <L/s>' to {side.path}"
        )
    return float(given.value)


# --- the four kinds ----------------------------------------------------------------------------


def _flow_curve(tab: _Table, cols: Cols, vals: Vals, coils: Sequence[str]) -> FlowCurve:
    flow = vals[("flow", None)]
    _check_nonnegative(tab, cols[("flow", None)], flow, "flow")
    return FlowCurve(tab.path, flow, vals[("dp", None)], _currents(cols, vals, coils, len(flow)), _lines(tab))


def _field_curve(tab: _Table, cols: Cols, vals: Vals, coils: Sequence[str]) -> FieldCurve:
    h = vals[("H", None)]
    _check_nonnegative(tab, cols[("H", None)], h, "|H|")
    return FieldCurve(tab.path, _currents(cols, vals, coils, len(h)), h, _lines(tab))


def _current_step(tab: _Table, cols: Cols, vals: Vals, coils: Sequence[str]) -> CurrentStep:
    side = _load_sidecar(tab.path, coils)
    t = _time(tab, cols, vals)
    pairs = _voltage_sources(tab, cols, vals, side)
    coil = _explicit_coil(tab, cols, vals, side, coils) or _inferred_coil(tab, side, pairs, coils)
    volts = _drive(tab, side, coil, pairs + _coil_voltage(tab, cols, vals, side, coil), coils)
    return CurrentStep(tab.path, t, vals[("current", None)], coil, volts, _lines(tab), noise=side.noise.get("A"))


def _pressure_step(tab: _Table, cols: Cols, vals: Vals, coils: Sequence[str]) -> PressureStep:
    side = _load_sidecar(tab.path, coils)
    t = _time(tab, cols, vals)
    flow = _step_flow(tab, cols, vals, side)
    coil = _explicit_coil(tab, cols, vals, side, coils)
    pairs = _voltage_sources(tab, cols, vals, side) + _coil_voltage(tab, cols, vals, side, coil)
    return PressureStep(tab.path, t, vals[("dp", None)], flow, _drive(tab, side, coil, pairs, coils), _lines(tab),
                        noise=side.noise.get("bar"))


_BUILDERS: dict[type[Measurement], Callable[[_Table, Cols, Vals, Sequence[str]], Measurement]] = {
    FlowCurve: _flow_curve,
    CurrentStep: _current_step,
    FieldCurve: _field_curve,
    PressureStep: _pressure_step,
}


def read_measurement(path: str | Path, coil_names: Sequence[str]) -> Measurement:
    """Read one measured-data CSV (and, for steps, its sidecar) into SI units; user mistakes raise DataError."""
    coils = tuple(coil_names)
    tab = _read_table(path)
    cols = _parse_header(tab, coils)
    kind = _detect_kind(tab, cols)
    if len(tab.rows) < MIN_ROWS:
        raise DataError(
            f"{tab.path}: only {len(tab.rows)} data row{'' if len(tab.rows) == 1 else 's'}; a measurement needs "
            f"at least {MIN_ROWS}, so add rows or check that they are not commented out"
        )
    return _BUILDERS[kind](tab, cols, _parse_values(tab, cols), coils)


def read_measurements(paths: Sequence[str | Path], coil_names: Sequence[str]) -> tuple[Measurement, ...]:
    """Read several files, in order; the first mistake raises DataError."""
    return tuple(read_measurement(p, coil_names) for p in paths)
