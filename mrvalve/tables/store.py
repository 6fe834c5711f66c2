"""Table folders on disk: writing, reading, the drift check of committed tables, and the table cache.

A table lives in a folder (``results/NAME/``):

``table.csv``
    one row per grid point: the coil currents, every scalar quantity.
``profile_<probe>.csv``
    one row per grid point: the currents, then |H| at each sample height.
``table.json``
    the machine-readable form (axes, quantities, profiles) that `load_table` reads.
``meta.yaml``
    the config as written, its hash, the backend and solver settings, the
    package version and the date (the date is not compared by ``--check``).

Sweeps, the optimiser and reconciliation keep the tables they build in a
cache folder, in ``tables/<magnetics hash>/`` below it (`cached_table`).
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml

from ..base.errors import MrvalveError, MrvalveWarning
from ..design.model import Design
from ..io.csvtable import write_csv_table
from ..io.store import KeyedStore, atomic_write_text, key_of
from .key import table_key
from .table import CHECK_RTOL, Table

TABLE_FILE = "table.json"  # written last: a folder holding it holds a whole table


def save_table(table: Table, folder: str | Path) -> Path:
    """Write the table's CSV, JSON and metadata files into `folder` (atomically, file by file, with
    temporary names unique to the process, so parallel workers caching the same table cannot clash)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    grid = [tuple(float(table.axes[k][i]) for k, i in enumerate(idx)) for idx in np.ndindex(*table.shape)]
    current_cols = [f"I_{n}_A" for n in table.coil_names]
    names = sorted(table.quantities)
    rows = [list(pt) + [table.quantities[n][idx] for n in names] for pt, idx in zip(grid, np.ndindex(*table.shape),
                                                                                      strict=True)]
    write_csv_table(folder / "table.csv", current_cols + names, rows)
    for probe, (z, h) in table.profiles.items():
        header = current_cols + [f"H_Apm@z={zi * 1e3:.4f}mm" for zi in z]
        prows = [list(pt) + list(h[idx]) for pt, idx in zip(grid, np.ndindex(*table.shape), strict=True)]
        write_csv_table(folder / f"profile_{probe}.csv", header, prows)
    data = {
        "coils": list(table.coil_names),
        "axes_A": [a.tolist() for a in table.axes],
        "resistance_ohm": table.resistance,
        "quantities": {n: table.quantities[n].tolist() for n in names},
        "profiles": {p: {"z_m": z.tolist(), "H_Apm": h.tolist()} for p, (z, h) in table.profiles.items()},
    }
    atomic_write_text(folder / "meta.yaml", yaml.safe_dump(table.meta, sort_keys=False))
    atomic_write_text(folder / TABLE_FILE, json.dumps(data, indent=1))  # last: `is_stored` reads it
    return folder


def load_table(folder: str | Path) -> Table:
    """Read a table folder written by `save_table`."""
    folder = Path(folder)
    path = folder / TABLE_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, NotADirectoryError):
        what = "is not a folder" if folder.exists() and not folder.is_dir() else "holds no table"
        raise MrvalveError(f"{folder} {what}; build a table with `mrvalve tables CONFIG --out {folder}`") from None
    except json.JSONDecodeError as exc:
        raise MrvalveError(f"{path}:{exc.lineno}: not a valid table file ({exc.msg})") from None
    meta_path = folder / "meta.yaml"
    meta = yaml.safe_load(meta_path.read_text(encoding="utf-8")) if meta_path.exists() else {}
    try:
        return _table(data, meta)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise MrvalveError(f"{path}: not a table written by mrvalve ({type(exc).__name__}: {exc}); "
                           f"rebuild it with `mrvalve tables CONFIG --out {folder}`") from None


def _table(data: dict, meta: dict | None) -> Table:
    """The Table of a table.json's data and its metadata."""
    return Table(
        coil_names=tuple(data["coils"]),
        axes=tuple(np.array(a, dtype=float) for a in data["axes_A"]),
        resistance={k: float(v) for k, v in data["resistance_ohm"].items()},
        quantities={k: np.array(v, dtype=float) for k, v in data["quantities"].items()},
        profiles={p: (np.array(v["z_m"]), np.array(v["H_Apm"])) for p, v in data["profiles"].items()},
        meta=meta or {},
    )


def compare_tables(committed: Table, fresh: Table, rtol: float = CHECK_RTOL, limit: int = 12) -> list[str]:
    """Readable differences beyond `rtol` × each quantity's largest magnitude; empty when they agree."""
    if committed.coil_names != fresh.coil_names or committed.shape != fresh.shape or not all(
        np.allclose(a, b, rtol=1e-12, atol=0) for a, b in zip(committed.axes, fresh.axes, strict=True)
    ):
        return [f"the current grid changed: committed {committed.coil_names} {committed.shape}, "
                f"now {fresh.coil_names} {fresh.shape}"]
    diffs = []
    for name in sorted(set(committed.quantities) | set(fresh.quantities)):
        if name not in committed.quantities or name not in fresh.quantities:
            diffs.append(f"{name}: present in only one of the tables")
            continue
        a, b = committed.quantities[name], fresh.quantities[name]
        diffs.extend(_differences(name, a, b, committed, rtol))
    for probe in sorted(set(committed.profiles) | set(fresh.profiles)):
        if probe not in committed.profiles or probe not in fresh.profiles:
            diffs.append(f"profile {probe}: present in only one of the tables")
            continue
        (za, ha), (zb, hb) = committed.profiles[probe], fresh.profiles[probe]
        if za.shape != zb.shape or not np.allclose(za, zb, rtol=0, atol=1e-9):
            diffs.append(f"profile {probe}: the sample heights changed ({len(za)} → {len(zb)} points)")
            continue
        diffs.extend(_profile_differences(probe, ha, hb, committed, rtol))
    if len(diffs) > limit:
        diffs = diffs[:limit] + [f"… and {len(diffs) - limit} more"]
    return diffs


def _differences(name: str, a: np.ndarray, b: np.ndarray, table: Table, rtol: float) -> list[str]:
    scale = max(float(np.max(np.abs(a))), 1e-300)
    bad = np.argwhere(np.abs(a - b) > rtol * scale)
    out = []
    for idx in map(tuple, bad[:3]):
        rel = (b[idx] - a[idx]) / scale
        out.append(f"{name} at {_point_label(table, idx)}: committed {a[idx]:.6g}, now {b[idx]:.6g} "
                   f"({rel:+.2e} of its largest value)")
    if len(bad) > 3:
        out.append(f"{name}: {len(bad) - 3} more grid points differ")
    return out


def _profile_differences(probe: str, a: np.ndarray, b: np.ndarray, table: Table, rtol: float) -> list[str]:
    scale = max(float(np.max(np.abs(a))), 1e-300)
    worst = np.max(np.abs(a - b), axis=-1)
    bad = np.argwhere(worst > rtol * scale)
    out = [f"profile {probe} at {_point_label(table, tuple(idx))}: |H| differs by up to {worst[tuple(idx)]:.4g} A/m "
           f"({worst[tuple(idx)] / scale:.2e} of its largest value)" for idx in bad[:3]]
    if len(bad) > 3:
        out.append(f"profile {probe}: {len(bad) - 3} more grid points differ")
    return out


def _point_label(table: Table, idx: tuple[int, ...]) -> str:
    return ", ".join(f"I_{n}={table.axes[k][i]:.4g} A" for k, (n, i) in enumerate(zip(table.coil_names, idx,
                                                                                      strict=True)))


def check_table(design: Design, folder: str | Path, fresh: Table, rtol: float = CHECK_RTOL) -> list[str]:
    """Differences between the committed table in `folder` and a freshly built one."""
    committed = load_table(folder)
    diffs = []
    if not is_own_table(committed, design):
        diffs.append("the config's geometry, coils, materials, solver or table grid changed since the committed "
                     "table was written (its magnetics hash differs)")
    return diffs + compare_tables(committed, fresh, rtol)


def is_own_table(table: Table, design: Design) -> bool:
    """Whether `table` was built from `design`'s magnetics (its metadata records the same magnetics hash)."""
    return table.meta.get("magnetics_hash") == design.magnetics_hash


def table_folder(design: Design, out: str | Path | None) -> Path:
    """Where `mrvalve tables` writes: `out`, else results/<valve name>."""
    return Path(out) if out is not None else Path("results") / design.name


def cache_folder(cache_dir: str | Path, key: str) -> Path:
    """The folder of the cached table with key `key` (`table_key`, or a magnetics hash, cut to the store's
    KEY_CHARS): ``cache_dir/tables/<key[:20]>``."""
    return KeyedStore(Path(cache_dir) / "tables").path(key_of(key))


def is_stored(folder: str | Path) -> bool:
    """Whether `folder` holds a table."""
    return (Path(folder) / TABLE_FILE).exists()


def cached_table(design: Design, cache_dir: str | Path | None, build: Callable[[], Table],
                 key: str | None = None) -> tuple[Table, bool]:
    """(the table, whether it came from the cache): read from `cache_dir`, else `build()` and stored there.

    The table's folder is named by `key` (`table_key`), by default that of the
    design's own grid; without a `cache_dir` the table is built and not stored.
    """
    if cache_dir is None:
        return build(), False
    folder = cache_folder(cache_dir, key or table_key(magnetics=design.magnetics_hash))
    if is_stored(folder):
        return load_table(folder), True
    table = build()
    save_table(table, folder)
    return table, False


def matching_table(table: Table, design: Design, folder: str | Path, foreign_ok: bool = False) -> Table:
    """`table` (read from `folder`) if it is the design's own; MrvalveError naming both configs if not.

    A table of other coils can never be used. A table of the same coils built
    from another geometry, other materials or other coil data is refused
    unless `foreign_ok` (its fields would be reported as the design's own).
    """
    own = tuple(c.name for c in design.geometry.coils)
    built_from = _built_from(table)
    if table.coil_names != own:
        raise MrvalveError(f"{folder}: the table of {built_from} has coils {list(table.coil_names)}, "
                           f"but {design.name} ({design.source or 'this config'}) has {list(own)}")
    if is_own_table(table, design):
        return table
    if foreign_ok:
        warnings.warn(f"{folder}: using the table of {built_from} for {design.name} (--foreign-table)",
                      MrvalveWarning, stacklevel=2)
    else:
        raise MrvalveError(f"{folder}: the table was built from {built_from}, not from {design.name} "
                           f"({design.source or 'this config'}): their geometry, coils, materials or solver "
                           "differ (magnetics hash); rebuild it with `mrvalve tables CONFIG --out FOLDER`, "
                           "or pass --foreign-table to use it anyway")
    return table


def _built_from(table: Table) -> str:
    """`name (source)` of the config a table was built from, as its metadata records it."""
    name = (table.meta.get("config") or {}).get("name", "an unnamed valve")
    source = table.meta.get("config_source")
    return f"{name} ({source})" if source else name
