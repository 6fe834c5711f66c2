"""The current grid of a lookup table: one increasing axis of coil currents (A) per coil."""

from __future__ import annotations

import numpy as np

from ..design import Design
from ..io.yamlsource import Section, Source

DEFAULT_STEPS = 11
REVERSE_REACH = 0.25  # of the operating current: the default axis' negative end in a valve of several coils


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
        if coupled:  # switching coils on together induces a brief reverse current in the slower one
            return np.linspace(-REVERSE_REACH * top, top, DEFAULT_STEPS)
        return np.linspace(0.0, top, DEFAULT_STEPS)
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
