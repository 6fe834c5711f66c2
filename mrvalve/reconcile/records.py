"""A measurement written back and described: the canonical CSV of any `Measurement` (SI units,
repr-precision floats, reading back exactly) and the one line that says what it holds."""

from __future__ import annotations

from collections.abc import Sequence
from functools import singledispatch
from pathlib import Path

import numpy as np

from ..io.csvtable import csv_text
from ..io.files import atomic_write_text
from .measured import (
    CurrentStep,
    DataError,
    FieldCurve,
    FlowCurve,
    Measurement,
    PressureStep,
    Step,
    check_coil,
    coil_list,
)

# --- writing -----------------------------------------------------------------------------------


def _fmt(values: np.ndarray) -> list[str]:
    return [repr(float(x)) for x in values]


def _current_columns(m: FlowCurve | FieldCurve, coils: Sequence[str]) -> tuple[list[str], list[list[str]]]:
    currents = np.asarray(m.currents, dtype=float)
    if currents.ndim != 2 or currents.shape[1] != len(coils):
        raise DataError(
            f"{m.path}: the measurement has currents of shape {currents.shape} but {len(coils)} coil names "
            f"({coil_list(coils)}) were given; pass the coil names it was read with"
        )
    return [f"I_{c}_A" for c in coils], [_fmt(currents[:, j]) for j in range(len(coils))]


def _voltage_columns(m: Step, coils: Sequence[str], n: int) -> tuple[list[str], list[list[str]]]:
    for c in m.voltages:
        check_coil(c, coils, f"{m.path} (voltages)")
    stepped = [c for c in coils if c in m.voltages]
    return [f"V_{c}_V" for c in stepped], [[repr(float(m.voltages[c]))] * n for c in stepped]


Canonical = tuple[list[str], list[list[str]]]  # header, columns as text


@singledispatch
def _canonical(m: Measurement, coils: Sequence[str]) -> Canonical:
    """Header and columns (as text, SI units) of the file that reads back as `m`."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@_canonical.register
def _(m: FlowCurve, coils: Sequence[str]) -> Canonical:
    names, currents = _current_columns(m, coils)
    return ["flow_m3ps", "dp_Pa", *names], [_fmt(m.flow), _fmt(m.dp), *currents]


@_canonical.register
def _(m: FieldCurve, coils: Sequence[str]) -> Canonical:
    names, currents = _current_columns(m, coils)
    return [*names, "H_Apm"], [*currents, _fmt(m.h)]


@_canonical.register
def _(m: CurrentStep, coils: Sequence[str]) -> Canonical:
    check_coil(m.coil, coils, f"{m.path} (coil)")
    if m.coil not in m.voltages:
        raise DataError(f"{m.path}: the voltages do not include the measured coil {m.coil}; add its voltage")
    names, volts = _voltage_columns(m, coils, len(m.t))
    return ["t_s", "current_A", "coil", *names], [_fmt(m.t), _fmt(m.current), [m.coil] * len(m.t), *volts]


@_canonical.register
def _(m: PressureStep, coils: Sequence[str]) -> Canonical:
    names, volts = _voltage_columns(m, coils, len(m.t))
    flow = [repr(float(m.flow))] * len(m.t)
    return ["t_s", "dp_Pa", "flow_m3ps", *names], [_fmt(m.t), _fmt(m.dp), flow, *volts]


def write_measurement(m: Measurement, path: str | Path, coil_names: Sequence[str]) -> Path:
    """Write `m` as a self-contained canonical CSV (SI units, repr-precision floats) that reads back exactly."""
    header, columns = _canonical(m, tuple(coil_names))
    try:
        return atomic_write_text(Path(path), csv_text(header, zip(*columns, strict=True), newline="\n"))
    except OSError as exc:
        raise DataError(f"{path}: cannot be written ({exc.strerror}); check that its folder exists") from None


# --- describing --------------------------------------------------------------------------------


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def _span(t: np.ndarray) -> str:
    return f"{t[0]:g}–{t[-1]:g} s"


def _volts(voltages: dict[str, float]) -> str:
    return ", ".join(f"{c} at {v:g} V" for c, v in voltages.items())


@singledispatch
def describe(m: Measurement) -> str:
    """One short line saying what `m` holds."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@describe.register
def _(m: FlowCurve) -> str:
    settings = len({tuple(row) for row in np.asarray(m.currents)})
    return f"ΔP–flow, {_count(settings, 'current setting')}, {_count(len(m.flow), 'point')}"


@describe.register
def _(m: FieldCurve) -> str:
    top = float(np.abs(m.currents).max()) if np.size(m.currents) else 0.0
    return f"|H| vs coil currents, {_count(len(m.h), 'point')}, |I| ≤ {top:g} A"


@describe.register
def _(m: CurrentStep) -> str:
    others = {c: v for c, v in m.voltages.items() if c != m.coil}
    also = f" (with {_volts(others)})" if others else ""
    v = m.voltages.get(m.coil, 0.0)
    return f"current step of coil {m.coil} at {v:g} V{also}, {_count(len(m.t), 'sample')}, {_span(m.t)}"


@describe.register
def _(m: PressureStep) -> str:
    return f"ΔP step at {m.flow * 1000:g} L/s, {_volts(m.voltages)}, {_count(len(m.t), 'sample')}, {_span(m.t)}"
