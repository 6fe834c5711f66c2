"""The identity of a lookup table: one key (`table_key`) for every cache that keeps tables or what they give.

A table is fixed by the config sections its field depends on (the magnetics
hash, `mrvalve.design.model.magnetics_hash`, which also names the solver backend
and its revision) and by its current axes. Three keys follow from that, each
naming folders already on disk, so each keeps its form:

- the config's own grid: the magnetics hash (cut to the store's KEY_CHARS);
- another grid (a sweep point's sub-grid, a step response's table): the hash of
  the magnetics hash and the axes;
- reconcile's tables (``static_field``): `field_hash` (without the coils'
  temperatures, supplies and heating, or the materials' conductivities, which
  the static field does not see) and the axes, in reconcile's 16-digit digest.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence

import numpy as np

from ..design.model import MAGNETIC_SECTIONS, config_hash, magnetics_hash
from ..io.store import hash_key, key_of, parts_key

STATIC_FIELD_CHARS = 16  # hex digits of reconcile's table keys (the names of its cached tables)


def field_hash(raw: Mapping) -> str:
    """Hash of what the static field depends on: the magnetic sections without coil temperatures, heating,
    supplies and material conductivities."""
    magnetic = copy.deepcopy({k: raw[k] for k in MAGNETIC_SECTIONS if k in raw})
    for coil in magnetic.get("coils", []):
        coil.pop("temperature_C", None)
        coil.pop("supply", None)
        coil.pop("heating", None)
    for spec in (magnetic.get("materials") or {}).values():
        if isinstance(spec, dict):
            spec.pop("conductivity", None)
    return config_hash(magnetic)


def table_key(raw: Mapping | None = None, axes: Sequence[np.ndarray] | None = None, *,
              magnetics: str | None = None, static_field: str | None = None) -> str:
    """The key of the table of config `raw` on current `axes` (A; None: the config's own grid).

    `magnetics` is the magnetics hash when already known (`Design.magnetics_hash`,
    a table's ``meta["magnetics_hash"]``), so `raw` may be left out;
    `static_field`, a config's `field_hash`, gives reconcile's key (with `axes`). See the module text.
    """
    if static_field is not None:
        if axes is None:
            raise ValueError("a static-field table key needs the axes")
        return parts_key(static_field, *axes, chars=STATIC_FIELD_CHARS)
    if magnetics is None:
        if raw is None:
            raise ValueError("a table key needs the config or its magnetics hash")
        magnetics = magnetics_hash(dict(raw))
    if axes is None:
        return key_of(magnetics)
    return hash_key({"magnetics": magnetics, "axes": [np.asarray(a).tolist() for a in axes]})
