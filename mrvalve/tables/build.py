"""Building a lookup table: every point of the current grid solved, each warm-started from its neighbour."""

from __future__ import annotations

import datetime as _dt
import itertools
from collections.abc import Callable, Sequence
from dataclasses import asdict

import numpy as np

from ..base.threads import one_thread
from ..base.version import __version__
from ..design.model import Design
from ..magnetics.solution import FieldSolution
from .grid import current_axes
from .table import Table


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


Solver = Callable[[Sequence[float], FieldSolution | None], FieldSolution]


def build_table(
    design: Design,
    solve: Solver,
    axes: tuple[np.ndarray, ...] | None = None,
    warm: bool = True,
    progress: Callable[[int, int], None] | None = None,
    backend: str | None = None,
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
    # BLAS on one thread: the fd backend's banded solves are small, and threads that
    # wait for a busy core cost them many times their work (and the bits stay the same anywhere)
    with one_thread():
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
    meta = _meta(design, backend or design.settings.backend)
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
    meta = {
        "config": design.raw,
        "config_hash": design.config_hash,
        "magnetics_hash": design.magnetics_hash,
        "config_source": design.source,
        "backend": backend,
        "solver_settings": asdict(design.settings),
        "mrvalve_version": __version__,
        "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }
    repairs = bh_repairs(design)
    if repairs:  # only then, so the tables of unrepaired designs keep their exact form
        meta["bh_repairs"] = repairs
    return meta


def bh_repairs(design: Design) -> dict[str, list[dict]]:
    """The B-H points moved by the curve repair, per material the geometry uses (H in A/m, B in T)."""
    used = dict.fromkeys([design.geometry.background, *(r.material for r in design.geometry.regions)])
    return {name: [r.as_dict() for r in design.materials[name].bh_repairs]
            for name in used if design.materials[name].bh_repairs}


def with_error_estimate(design: Design, table: Table, backend: str | None = None) -> Table:
    """`table` with the fe backend's estimated discretisation errors at its largest currents in its meta.

    meta["discretisation_error"] holds, at the grid's last corner (every coil at its axis' end),
    the relative error of each probe mean, active segment and flux linkage; other backends: unchanged.
    """
    from dataclasses import replace

    from ..design.solve import estimate_at

    if (backend or design.settings.backend) != "fe":
        return table
    currents = [float(a[-1]) for a in table.axes]
    error = estimate_at(design, currents)
    coils = [c.name for c in design.geometry.coils]
    entry = {"currents_A": dict(zip(coils, currents, strict=True)),
             "flux_linkage": dict(zip(coils, error.flux_linkage, strict=True))}
    for k, probe in enumerate(design.geometry.probes):
        entry[f"{probe.name}.mean_H"] = error.probe_mean[k]
        for j, value in enumerate(error.segments[k]):
            entry[f"{probe.name}.active_H[{j}]"] = value
    return replace(table, meta={**table.meta, "discretisation_error": entry})


def error_line(entry: dict) -> str:
    """One line of a table's estimated discretisation errors (meta["discretisation_error"])."""
    at = ", ".join(f"{name} {amps:g} A" for name, amps in entry["currents_A"].items())
    parts = [f"{key} ±{abs(value) * 100:.2g} %" for key, value in entry.items() if key not in ("currents_A",
                                                                                                "flux_linkage")]
    parts += [f"λ {name} ±{abs(value) * 100:.2g} %" for name, value in entry["flux_linkage"].items()]
    return f"estimated discretisation error at {at}: " + ", ".join(parts)
