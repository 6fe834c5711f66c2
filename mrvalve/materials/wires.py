"""Magnet wire, winding fill and coil resistance (no geometry here).

SI units: diameters and lengths in m, areas in m^2, resistivity in ohm*m.  The wire
tables (AWG and IEC 60317 metric, docs/data_sources.md §3) live in mrvalve/data/wires_*.csv.

Fill convention used throughout: a winding of N turns of insulated outer diameter d_o
fits in a window of area A when N * d_o**2 <= fill * A.  So fill = 1 is ideal square
(layer-on-layer) packing of the insulated wire, ideal orthocyclic (hexagonal) packing
is 2/sqrt(3) = 1.155, and practical windings are lower because of the bobbin, layer
insulation, lead exits and imperfect layers.  The copper fraction of the window is
fill * (pi/4) * (d_bare/d_o)**2 (``copper_fraction``); the practical net copper fills of
docs/data_sources.md §3, 70-75 % (orthocyclic) and 45-50 % (wild), correspond, for 0.25 mm
grade-1 wire (d_bare/d_o = 0.89), to fill = 1.13-1.16 (at the ideal limit) and 0.72-0.80 [CALC].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from typing import Any

from ..io.csvtable import dict_rows

COPPER_RHO20: float = 1.7241e-8
"""Resistivity of annealed copper at 20 C in ohm*m (IEC 60028, 100 % IACS; docs/data_sources.md §3)."""

COPPER_ALPHA20: float = 0.00393
"""Temperature coefficient of copper resistance at 20 C in 1/K (IEC 60028; docs/data_sources.md §3)."""

ABSOLUTE_ZERO_C: float = -273.15
"""Absolute zero in deg C: no temperature lies at or below it."""

COPPER_ZERO_RESISTIVITY_C: float = 20.0 - 1.0 / COPPER_ALPHA20
"""Temperature (deg C, -234.45) where the linear law of `copper_resistivity` reaches zero resistivity."""

COPPER_USUAL_RANGE_C: tuple[float, float] = (-70.0, 250.0)
"""Winding temperatures (deg C) where copper's linear law and enamelled wire are trusted; outside it
the config loader warns.  The top lies just above the hottest enamel thermal class (polyimide, 240 C);
the bottom is where the linear law drifts from copper's measured resistivity by several per cent."""

ORTHOCYCLIC_IDEAL_FILL: float = 2.0 / math.sqrt(3.0)
"""Fill (in the N * d_o**2 <= fill * A convention) of ideal hexagonal packing."""

_GRADES = ("grade1", "grade2")
_WIRE_KEYS = ("awg", "diameter_mm", "insulation", "outer_diameter_mm")
_METRIC_MATCH_RTOL = 0.01


def copper_resistivity(temperature_c: float) -> float:
    """Copper resistivity in ohm*m at ``temperature_c`` (deg C), linear in temperature.

    rho(T) = rho20 * (1 + alpha20 * (T - 20)) with the annealed-copper (IEC 60028) pair
    rho20 = 1.7241e-8 ohm*m and alpha20 = 0.00393 /K of docs/data_sources.md §3.  The
    thesis used 1.68e-8 ohm*m at room temperature (text after thesis eq. 2.12).  Raises ValueError
    at or below `COPPER_ZERO_RESISTIVITY_C` (-234.45 C), where the law would give rho <= 0.

    >>> copper_resistivity(20.0)
    1.7241e-08
    >>> round(copper_resistivity(100.0) / copper_resistivity(20.0), 4)  # 1 + 0.00393 * 80
    1.3144
    """
    if not temperature_c > COPPER_ZERO_RESISTIVITY_C:
        raise ValueError(
            f"temperature_C: {temperature_c} C is at or below {COPPER_ZERO_RESISTIVITY_C:.2f} C, where the linear "
            "copper law gives no positive resistivity (absolute zero is -273.15 C)"
        )
    return COPPER_RHO20 * (1.0 + COPPER_ALPHA20 * (temperature_c - 20.0))


@dataclass(frozen=True)
class Wire:
    """Round enamelled copper wire; diameters in m."""

    label: str
    bare_diameter: float
    outer_diameter: float

    def __post_init__(self) -> None:
        if not self.bare_diameter > 0.0:
            raise ValueError(f"bare diameter must be positive (got {self.bare_diameter} m)")
        if not self.outer_diameter >= self.bare_diameter:
            raise ValueError(
                f"outer diameter {self.outer_diameter} m is below the bare diameter "
                f"{self.bare_diameter} m"
            )

    @property
    def copper_area(self) -> float:
        """Copper cross-section in m^2."""
        return math.pi / 4.0 * self.bare_diameter**2


def _read_table(filename: str) -> list[dict[str, str]]:
    """Rows of a packaged CSV table (lines starting with '#' are comments)."""
    text = (resources.files("mrvalve") / "data" / filename).read_text("utf-8")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
    return dict_rows(lines)


def _mm(cell: str) -> float | None:
    return float(cell) * 1e-3 if cell.strip() else None


def _awg_wire(awg: Any, grade: int) -> Wire:
    if isinstance(awg, bool) or not isinstance(awg, int):
        raise ValueError(f"awg: expected an integer gauge (got {awg!r})")
    rows = {int(r["AWG"]): r for r in _read_table("wires_awg.csv")}
    if awg not in rows:
        span = f"{min(rows)}-{max(rows)}"
        raise ValueError(f"awg: no table entry for AWG {awg} (the table covers AWG {span})")
    row = rows[awg]
    name = "grade1_single" if grade == 1 else "grade2_heavy"
    outer = _mm(row[f"OD_grade{grade}_max_mm"]) or _mm(row[f"OD_{name}_nom_mm"])
    return Wire(f"AWG {awg} grade {grade}", _mm(row["d_bare_mm"]), outer)


def _metric_wire(diameter_mm: Any, grade: int) -> Wire:
    d = _positive(diameter_mm, "diameter_mm")
    rows = _read_table("wires_metric.csv")
    sizes = [(float(r["d_nom_mm"]), float(r[f"G{grade}_max_mm"])) for r in rows]
    nominal, outer = min(sizes, key=lambda s: abs(s[0] - d) / s[0])
    if abs(nominal - d) <= _METRIC_MATCH_RTOL * nominal:
        return Wire(f"{nominal:.3f} mm grade {grade}", nominal * 1e-3, outer * 1e-3)
    outer = _estimate_outer(d, sizes)
    inside = min(sizes)[0] < d < max(sizes)[0]
    how = "interpolated between neighbouring sizes" if inside else "scaled from the nearest size"
    label = f"{d:.3f} mm grade {grade} (not an IEC 60317 size; outer diameter {how})"
    return Wire(label, d * 1e-3, outer * 1e-3)


def _estimate_outer(d: float, sizes: list[tuple[float, float]]) -> float:
    """Outer diameter (mm) for a non-standard bare d (mm).

    Inside the table the insulation build (outer - bare) is interpolated linearly in d
    between the two neighbouring sizes; outside it the end size's outer/bare ratio is used.
    """
    sizes = sorted(sizes)
    if d <= sizes[0][0]:
        return d * sizes[0][1] / sizes[0][0]
    if d >= sizes[-1][0]:
        return d * sizes[-1][1] / sizes[-1][0]
    for (d0, o0), (d1, o1) in zip(sizes, sizes[1:], strict=False):
        if d0 <= d <= d1:
            w = (d - d0) / (d1 - d0)
            return d + (1 - w) * (o0 - d0) + w * (o1 - d1)
    raise AssertionError("unreachable: d lies inside the table range")


def _positive(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise ValueError(f"{key}: expected a number (got {value!r})")
    try:
        x = float(value)
    except ValueError:
        raise ValueError(f"{key}: expected a number (got {value!r})") from None
    if not (math.isfinite(x) and x > 0.0):
        raise ValueError(f"{key}: must be a positive number (got {value!r})")
    return x


def _grade(spec: dict) -> int:
    insulation = spec.get("insulation", "grade1")
    if insulation not in _GRADES:
        raise ValueError(f"insulation: unknown grade {insulation!r} (use grade1 or grade2)")
    return _GRADES.index(insulation) + 1


def wire_from_spec(spec: dict) -> Wire:
    """Wire from a config mapping.

    Keys: ``awg`` (int, table 20-40) or ``diameter_mm`` (bare, metric; a size within 1 %
    of an IEC 60317 size takes that table row, otherwise the outer diameter is estimated
    from the neighbouring sizes and the label says so); ``insulation``: "grade1"
    (default) or "grade2"; optional ``outer_diameter_mm`` overrides the outer diameter.
    The outer diameter is the grade's maximum where the table has one, else nominal.
    Errors are ValueErrors that start with the offending key.  The tables and their
    sources: docs/data_sources.md §3.  Returns a `Wire` with diameters in m.

    >>> wire_from_spec({"awg": 30}).label
    'AWG 30 grade 1'
    >>> wire = wire_from_spec({"diameter_mm": 0.4})
    >>> round(wire.bare_diameter * 1e3, 3), round(wire.outer_diameter * 1e3, 3)  # mm
    (0.4, 0.439)
    """
    if not isinstance(spec, dict):
        raise ValueError(f"expected a mapping of wire properties (got {type(spec).__name__})")
    for key in spec:
        if key not in _WIRE_KEYS:
            raise ValueError(f"{key}: unknown wire key (allowed: {', '.join(_WIRE_KEYS)})")
    if ("awg" in spec) == ("diameter_mm" in spec):
        raise ValueError("awg/diameter_mm: give exactly one of awg or diameter_mm")
    grade = _grade(spec)
    by_gauge = "awg" in spec
    wire = _awg_wire(spec["awg"], grade) if by_gauge else _metric_wire(spec["diameter_mm"], grade)
    if "outer_diameter_mm" not in spec:
        return wire
    outer = _positive(spec["outer_diameter_mm"], "outer_diameter_mm") * 1e-3
    if outer < wire.bare_diameter:
        raise ValueError(
            f"outer_diameter_mm: {outer * 1e3} mm is below the bare diameter "
            f"{wire.bare_diameter * 1e3:.4f} mm"
        )
    label = f"{wire.label.split(' (')[0]} (outer diameter {outer * 1e3:.3f} mm given)"
    return Wire(label, wire.bare_diameter, outer)


def resistance(
    turns: int, mean_turn_length: float, wire: Wire, temperature_c: float = 20.0
) -> float:
    """Winding resistance in ohm: rho_Cu(T) * turns * mean_turn_length / copper_area.

    Pouillet's law R = rho * l / A_w (thesis eq. 2.12) with wire length l = turns *
    mean_turn_length.  ``turns`` >= 0; ``mean_turn_length`` in m (2 pi times the mean
    winding radius); ``wire`` gives the bare copper area A_w (m^2); ``temperature_c`` in
    deg C sets rho through `copper_resistivity`.

    >>> wire = wire_from_spec({"diameter_mm": 0.2})
    >>> round(resistance(200, 2 * math.pi * 0.015, wire), 4)  # 200 turns at r_m = 15 mm
    10.3446
    """
    if turns < 0:
        raise ValueError(f"turns must be >= 0 (got {turns})")
    if mean_turn_length < 0.0:
        raise ValueError(f"mean turn length must be >= 0 (got {mean_turn_length} m)")
    return copper_resistivity(temperature_c) * turns * mean_turn_length / wire.copper_area


def _check_fill(fill: float) -> None:
    if not fill > 0.0:
        raise ValueError(f"fill must be positive (got {fill})")


def turns_that_fit(area: float, wire: Wire, fill: float) -> int:
    """Largest N with N * outer_diameter**2 <= fill * area (area in m^2; see module doc).

    ``area`` is the winding window (m^2, >= 0), ``fill`` > 0 the packing factor of the
    module docstring (1 = ideal square packing, ``ORTHOCYCLIC_IDEAL_FILL`` = 1.155 ideal
    hexagonal; docs/data_sources.md §3).  Returns the turn count N (int).

    >>> wire = wire_from_spec({"diameter_mm": 0.2})  # grade 1: outer 0.226 mm
    >>> turns_that_fit(1e-4, wire, 1.0), turns_that_fit(1e-4, wire, ORTHOCYCLIC_IDEAL_FILL)
    (1957, 2260)
    """
    _check_fill(fill)
    if area < 0.0:
        raise ValueError(f"winding area must be >= 0 (got {area} m^2)")
    # the relative nudge absorbs rounding, so turns_that_fit(winding_area_needed(N)) == N
    return math.floor(fill * area / wire.outer_diameter**2 * (1.0 + 1e-12))


def winding_area_needed(turns: int, wire: Wire, fill: float) -> float:
    """Window area in m^2 that holds ``turns`` at the given fill (see module doc).

    A = turns * outer_diameter**2 / fill, the inverse of `turns_that_fit`; ``turns`` >= 0,
    ``fill`` > 0.

    >>> wire = wire_from_spec({"diameter_mm": 0.2})  # outer 0.226 mm
    >>> round(winding_area_needed(200, wire, 1.0) * 1e6, 4)  # mm^2
    10.2152
    """
    _check_fill(fill)
    if turns < 0:
        raise ValueError(f"turns must be >= 0 (got {turns})")
    return turns * wire.outer_diameter**2 / fill


def copper_fraction(fill: float, wire: Wire) -> float:
    """Copper area / window area for a winding at ``fill``: fill * (pi/4) * (d_bare/d_o)^2.

    Dimensionless.  Compare with the practical net copper fills of docs/data_sources.md §3
    (70-75 % orthocyclic, 45-50 % wild).

    >>> wire = wire_from_spec({"diameter_mm": 0.25})  # grade 1: outer 0.281 mm
    >>> round(copper_fraction(ORTHOCYCLIC_IDEAL_FILL, wire), 2)  # ideal hexagonal packing
    0.72
    """
    return fill * math.pi / 4.0 * (wire.bare_diameter / wire.outer_diameter) ** 2
