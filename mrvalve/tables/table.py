"""Lookup tables of gap field and coil flux linkage / inductance over a grid of coil currents.

The thesis ran FEMM once per current combination and interpolated a table
(its §6.2); here a table is built once per design and read by everything
downstream, which never re-solves a point the table holds.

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
"""

from __future__ import annotations

import csv
import datetime as _dt
import itertools
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import yaml
from scipy.interpolate import RegularGridInterpolator

from ..design import Design
from ..errors import MrvalveError
from ..io.files import atomic_write, atomic_write_text
from ..io.yamlsource import Section, Source
from ..magnetics.solution import FieldSolution
from ..version import __version__

DEFAULT_STEPS = 11
CHECK_RTOL = 1e-4  # of each quantity's largest magnitude over the table


@dataclass(frozen=True)
class Table:
    """Quantities on the full grid of coil currents (SI units).

    `quantities` maps names such as ``gap.mean_H`` (A/m),
    ``gap.active_H[0]`` (A/m), ``small.flux_linkage`` (Wb-turn),
    ``small.L_secant``, ``small.L_incremental`` (H), ``small.L_over_R`` (s)
    and ``L_incremental[small,large]`` (H) to arrays of the grid's shape;
    `profiles` maps each probe to (z in m, |H| of shape grid + (n_z,)).
    """

    coil_names: tuple[str, ...]
    axes: tuple[np.ndarray, ...]  # A, one increasing axis per coil
    resistance: dict[str, float]  # Ω
    quantities: dict[str, np.ndarray]
    profiles: dict[str, tuple[np.ndarray, np.ndarray]]
    meta: dict = field(default_factory=dict, compare=False)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    def interpolate(self, name: str, currents: Sequence[float] | Mapping[str, float]) -> float:
        """Multilinear interpolation of a scalar quantity at coil currents (A)."""
        point = self._point(currents)
        if name not in self.quantities:
            raise MrvalveError(f"the table has no quantity {name!r} (it has: {', '.join(sorted(self.quantities))})")
        return float(grid_interpolator(self.axes, self.quantities[name])(point)[0])

    def profile(self, probe: str, currents: Sequence[float] | Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """(z in m, |H| in A/m) along a probe, interpolated at coil currents (A)."""
        z, h = self.profiles[probe]
        return z, grid_interpolator(self.axes, h)(self._point(currents))[0]

    def slice(self, fixed: Mapping[str, float]) -> Table:
        """The table over the other coils, with the coils in `fixed` held at those currents (A)."""
        keep = [k for k, n in enumerate(self.coil_names) if n not in fixed]
        quantities, profiles = dict(self.quantities), dict(self.profiles)
        for k in sorted((self.coil_names.index(n) for n in fixed), reverse=True):
            value = fixed[self.coil_names[k]]
            self._point([value if j == k else a[0] for j, a in enumerate(self.axes)])  # range check
            quantities = {n: _along_axis(v, k, value, self.axes[k]) for n, v in quantities.items()}
            profiles = {n: (z, _along_axis(h, k, value, self.axes[k])) for n, (z, h) in profiles.items()}
        return Table(
            coil_names=tuple(self.coil_names[k] for k in keep),
            axes=tuple(self.axes[k] for k in keep),
            resistance={n: self.resistance[n] for n in self.coil_names if n not in fixed},
            quantities=quantities,
            profiles=profiles,
            meta=self.meta,
        )

    def _point(self, currents) -> np.ndarray:
        if isinstance(currents, Mapping):
            missing = [c for c in self.coil_names if c not in currents]
            if missing:
                raise MrvalveError(f"no current given for coil(s) {', '.join(missing)}")
            currents = [currents[c] for c in self.coil_names]
        point = np.asarray(currents, dtype=float).reshape(1, -1)
        for k, (value, axis) in enumerate(zip(point[0], self.axes, strict=True)):
            if not axis[0] - 1e-12 <= value <= axis[-1] + 1e-12:
                raise MrvalveError(
                    f"current {value:g} A of coil {self.coil_names[k]!r} lies outside the table "
                    f"({axis[0]:g} … {axis[-1]:g} A); extend tables.currents and rebuild"
                )
        return point


def _along_axis(values: np.ndarray, k: int, x: float, axis: np.ndarray) -> np.ndarray:
    """`values` linearly interpolated at x along array axis k (which the table's axis `axis` labels)."""
    if len(axis) == 1:
        return np.take(values, 0, axis=k)
    i = int(np.clip(np.searchsorted(axis, x, side="right") - 1, 0, len(axis) - 2))
    w = (x - axis[i]) / (axis[i + 1] - axis[i])
    return (1 - w) * np.take(values, i, axis=k) + w * np.take(values, i + 1, axis=k)


def grid_interpolator(axes, values) -> RegularGridInterpolator:
    # singleton axes (a coil tabulated at one current) are handled by clipping to it
    axes = tuple(a if len(a) > 1 else np.array([a[0], a[0] + 1.0]) for a in axes)
    values = np.asarray(values)
    for k in range(len(axes)):
        if values.shape[k] == 1:
            values = np.concatenate([values, values], axis=k)
    return RegularGridInterpolator(axes, values, method="linear", bounds_error=False, fill_value=None)


# -- the current grid ------------------------------------------------------------------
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
            return np.linspace(-0.25 * top, top, DEFAULT_STEPS)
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


def serpentine(shape: Sequence[int]) -> list[tuple[int, ...]]:
    """Grid indices ordered so that consecutive points are neighbours (boustrophedon)."""
    if len(shape) == 1:
        return [(i,) for i in range(shape[0])]
    inner = serpentine(shape[1:])
    out = []
    for i in range(shape[0]):
        for idx in inner if i % 2 == 0 else inner[::-1]:
            out.append((i, *idx))
    return out


# -- building ------------------------------------------------------------------------------
Solver = Callable[[Sequence[float], FieldSolution | None], FieldSolution]


def build_table(
    design: Design,
    solve: Solver,
    axes: tuple[np.ndarray, ...] | None = None,
    warm: bool = True,
    progress: Callable[[int, int], None] | None = None,
    backend: str = "fd",
) -> Table:
    """Solve every point of the current grid, each warm-started from its neighbour.

    `solve(currents, previous)` is a backend's solve (e.g. `FdModel.solve`);
    `progress(done, total)` is called after each point.
    """
    axes = current_axes(design) if axes is None else axes
    shape = tuple(len(a) for a in axes)
    coils = design.geometry.coils
    names = tuple(c.name for c in coils)
    quantities: dict[str, np.ndarray] = {}
    profiles: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    previous = None
    order = serpentine(shape)
    for done, idx in enumerate(order, start=1):
        currents = [float(axes[k][i]) for k, i in enumerate(idx)]
        sol = solve(currents, previous if warm else None)
        for name, value in _point_quantities(sol, coils).items():
            quantities.setdefault(name, np.zeros(shape))[idx] = value
        for p in sol.probes:
            z, h = profiles.setdefault(p.name, (p.z, np.zeros(shape + (len(p.z),))))
            h[idx] = p.h
        previous = sol
        if progress:
            progress(done, len(order))
    meta = _meta(design, backend)
    return Table(names, tuple(np.asarray(a, dtype=float) for a in axes),
                 {c.name: c.resistance for c in coils}, quantities, profiles, meta)


def _point_quantities(sol: FieldSolution, coils) -> dict[str, float]:
    out: dict[str, float] = {}
    for p in sol.probes:
        out[f"{p.name}.mean_H"] = p.mean_h
        for k, s in enumerate(p.segments):
            out[f"{p.name}.active_H[{k}]"] = s.mean_h
    l_sec = sol.inductance_secant
    for k, c in enumerate(coils):
        out[f"{c.name}.flux_linkage"] = float(sol.flux_linkage[k])
        out[f"{c.name}.L_secant"] = float(l_sec[k])
        out[f"{c.name}.L_incremental"] = float(sol.inductance_incremental[k, k])
        out[f"{c.name}.L_over_R"] = float(l_sec[k]) / (c.resistance + c.source_resistance)
    for (j, a), (k, b) in itertools.combinations(enumerate(coils), 2):
        out[f"L_incremental[{a.name},{b.name}]"] = float(sol.inductance_incremental[j, k])
    out["energy"] = sol.energy
    out["coenergy"] = sol.coenergy
    return out


def _meta(design: Design, backend: str) -> dict:
    return {
        "config": design.raw,
        "config_hash": design.config_hash,
        "magnetics_hash": design.magnetics_hash,
        "config_source": design.source,
        "backend": backend,
        "solver_settings": asdict(design.settings),
        "mrvalve_version": __version__,
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


# -- files -----------------------------------------------------------------------------------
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
    _write_csv(folder / "table.csv", current_cols + names, rows)
    for probe, (z, h) in table.profiles.items():
        header = current_cols + [f"H_Apm@z={zi * 1e3:.4f}mm" for zi in z]
        prows = [list(pt) + list(h[idx]) for pt, idx in zip(grid, np.ndindex(*table.shape), strict=True)]
        _write_csv(folder / f"profile_{probe}.csv", header, prows)
    data = {
        "coils": list(table.coil_names),
        "axes_A": [a.tolist() for a in table.axes],
        "resistance_ohm": table.resistance,
        "quantities": {n: table.quantities[n].tolist() for n in names},
        "profiles": {p: {"z_m": z.tolist(), "H_Apm": h.tolist()} for p, (z, h) in table.profiles.items()},
    }
    atomic_write_text(folder / "table.json", json.dumps(data, indent=1))
    atomic_write_text(folder / "meta.yaml", yaml.safe_dump(table.meta, sort_keys=False))
    return folder


def _write_csv(path: Path, header: list[str], rows: list[list[float]]) -> None:
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            for row in rows:
                writer.writerow([f"{float(v):.10g}" for v in row])

    atomic_write(path, write)


def load_table(folder: str | Path) -> Table:
    """Read a table folder written by `save_table`."""
    folder = Path(folder)
    path = folder / "table.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise MrvalveError(f"{path}: no table here; build it with `mrvalve tables CONFIG --out {folder}`") from None
    except json.JSONDecodeError as exc:
        raise MrvalveError(f"{path}:{exc.lineno}: not a valid table file ({exc.msg})") from None
    meta_path = folder / "meta.yaml"
    meta = yaml.safe_load(meta_path.read_text(encoding="utf-8")) if meta_path.exists() else {}
    return Table(
        coil_names=tuple(data["coils"]),
        axes=tuple(np.array(a, dtype=float) for a in data["axes_A"]),
        resistance={k: float(v) for k, v in data["resistance_ohm"].items()},
        quantities={k: np.array(v, dtype=float) for k, v in data["quantities"].items()},
        profiles={p: (np.array(v["z_m"]), np.array(v["H_Apm"])) for p, v in data["profiles"].items()},
        meta=meta or {},
    )


# -- drift check -------------------------------------------------------------------------------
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
    if committed.meta.get("magnetics_hash") != design.magnetics_hash:
        diffs.append("the config's geometry, coils, materials, solver or table grid changed since the committed "
                     "table was written (its magnetics hash differs)")
    return diffs + compare_tables(committed, fresh, rtol)


def table_folder(design: Design, out: str | Path | None) -> Path:
    """Where `mrvalve tables` writes: `out`, else results/<valve name>."""
    return Path(out) if out is not None else Path("results") / design.name
