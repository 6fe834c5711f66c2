"""The current grid of a lookup table: one increasing axis of coil currents (A) per coil.

`span_axis` is the one rule that spans an axis to a coil's current; the
config's default grid (`current_axes`), the optimiser's grid of each design
(`studies.optimise.coils.table_currents`) and reconcile's grid of the
measured currents (`reconcile.forward.table_axes`) call it with their counts.
"""

from __future__ import annotations

import numpy as np

from ..design.model import Design
from ..io.yamlsource import Section, Source

DEFAULT_STEPS = 11
REVERSE_REACH = 0.25  # of the operating current: the default axis' negative end in a valve of several coils


def span_axis(top: float, points: int, reverse_reach: float = 0.0, reverse_points: int | None = 0) -> np.ndarray:
    """A coil's current axis (A) up to `top` (A), 0 A a grid point.

    `points` from 0 A to `top` evenly, after `reverse_points` from
    −`reverse_reach`·`top` evenly up to (not including) 0 A. With
    `reverse_points` None the `points` spread evenly over the whole span
    −`reverse_reach`·`top` … `top` instead (0 A is a point of it when the step
    divides the reverse reach, as ¼ does for 11 points: the config's default).
    """
    if reverse_reach == 0.0:
        return np.linspace(0.0, top, points)
    low = -reverse_reach * top
    if reverse_points is None:
        return np.linspace(low, top, points)
    positive = np.linspace(0.0, top, points)
    if reverse_points == 0:
        return positive
    return np.concatenate([np.linspace(low, 0.0, reverse_points + 1)[:-1], positive])


def current_axes(design: Design) -> tuple[np.ndarray, ...]:
    """The table's current axis per coil from the config's ``tables.currents`` (A).

    Each coil takes ``{max: A, steps: n}`` (0 … max), ``{min, max, steps}`` or a
    list of currents. A coil not listed runs 0 … its operating current in 11
    steps; in a valve of several coils from −¼ of it, because switching the
    coils on together drives a brief reverse current through the slower one
    (about −10 % on the dual-coil valve), which the step response must find in
    the table. 0 A stays a grid point.
    """
    root = Section(design.raw, "", Source(design.source))
    section = root.mapping("tables", {})
    section.reject_unknown(("currents",))
    spec = section.mapping("currents", {})
    names = [c.name for c in design.geometry.coils]
    for key in spec.key_names():
        if key not in names:
            raise spec.error(f"no coil named {key!r} (coils: {', '.join(names)})", key)
    coupled = len(design.geometry.coils) > 1
    return tuple(_axis(spec, c, coupled) for c in design.geometry.coils)


def _axis(spec: Section, coil, coupled: bool) -> np.ndarray:
    if not spec.has(coil.name):
        top = coil.operating_current
        if top is None or top == 0:
            raise spec.error(f"give a current range for coil {coil.name!r}, e.g. {{max: 1.0, steps: 11}}")
        # switching coils on together induces a brief reverse current in the slower one
        return span_axis(top, DEFAULT_STEPS, REVERSE_REACH if coupled else 0.0, reverse_points=None)
    sub = spec.child(coil.name)
    if isinstance(sub.data, list):
        values = np.array(spec.numbers(coil.name, unit="A"))
    else:
        sub = spec.mapping(coil.name)
        sub.reject_unknown(("min", "max", "steps"))
        lo, hi = sub.number("min", 0.0, unit="A"), sub.number("max", unit="A")
        steps = sub.integer("steps", DEFAULT_STEPS, positive=True)
        values = np.linspace(lo, hi, steps)
    if len(values) == 0 or np.any(np.diff(values) <= 0):
        raise spec.error("currents must be a non-empty, strictly increasing list (A)", coil.name)
    return values
