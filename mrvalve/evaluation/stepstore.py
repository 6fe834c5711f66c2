"""Coupled step responses kept on disk beside the tables: designs with the same table and circuits share one.

A sweep's fluid and hydraulics variants of one geometry read the same lookup
table, and their coils see the same circuits, so the coil currents after a
supply step are the same; only the pressures read along them differ. The
step of several coils at once is the costliest part of an evaluation (a stiff
integration, about 0.2 s), so `StepStore` keeps it: one ``.npz`` file per
table (magnetics hash and current axes), circuits (winding, source and hot
resistances, thermal time constants) and supply voltages. One-coil steps are
a quadrature of a few milliseconds and are not stored. A table without a
magnetics hash in its meta (one made by hand) is never stored.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design.model import Design
from ..io.store import KeyedStore, hash_key
from ..tables.key import table_key
from ..tables.table import Table
from .response import StepResponse


@dataclass(frozen=True)
class StepStore:
    """A folder of stored coupled step responses."""

    folder: Path

    def response(self, design: Design, table: Table, voltages: dict[str, float],
                 compute: Callable[[], StepResponse]) -> StepResponse:
        """The stored response of stepping `voltages` (V) on `design`'s `table`, else `compute()` stored."""
        key = _key(design, table, voltages)
        if key is None or len(voltages) < 2:
            return compute()
        store = KeyedStore(self.folder, ".npz")
        stored = store.read(key, _load)
        if stored is not None:
            return stored
        response = compute()
        store.write(key, lambda tmp: _save(tmp, response))
        return response


def _load(path: Path) -> StepResponse:
    with np.load(path, allow_pickle=False) as data:
        return StepResponse(data["t"], data["currents"], tuple(data["coil_names"].tolist()),
                            tuple(data["driven"].tolist()), data["steady"])


def _save(path: Path, response: StepResponse) -> None:
    with path.open("wb") as f:
        np.savez(f, t=response.t, currents=response.currents, coil_names=np.array(response.coil_names),
                 driven=np.array(response.driven), steady=response.steady)


def _key(design: Design, table: Table, voltages: dict[str, float]) -> str | None:
    magnetics = table.meta.get("magnetics_hash") if isinstance(table.meta, dict) else None
    if not magnetics:
        return None
    circuits = [(c.name, c.resistance, c.source_resistance, c.hot_resistance,
                 c.heating.time_constant if c.hot_resistance != c.resistance else None)
                for c in design.geometry.coils]
    return hash_key({"table": table_key(axes=table.axes, magnetics=magnetics), "circuits": circuits,
                     "voltages": sorted(voltages.items())})
