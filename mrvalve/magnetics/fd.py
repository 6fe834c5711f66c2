"""The built-in nonlinear axisymmetric solver (backend ``fd``).

`prepare` turns a `Geometry` into a grid, per-cell matrices, cell materials
and coil load vectors once; `FdModel.solve` then solves any set of coil
currents, optionally warm-started from a previous solution's state.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..base.errors import MrvalveError
from ..base.threads import one_thread
from ..geometry.model import Geometry
from ..materials.library import Material
from .discretise import CellSystem, cell_system, expand, scatter
from .fields import part_saturation, probe_result
from .grid import Grid, build_grid
from .newton import (
    MaterialCells,
    flux_linkages,
    inductance_and_slopes,
    solve_newton,
)
from .settings import SolverSettings
from .solution import FieldMap, FieldSolution, SolverInfo

MAX_STEP_RATIO = 2.0  # longest step ahead, relative to the step behind, that a curvature prediction spans


@dataclass(frozen=True)
class WarmStart:
    """What a neighbouring solve hands on: its ψ, ∂ψ/∂I and its Jacobian's factorisation.

    `currents` (A) are the solve's own; `slopes` (n_free, n_coils) is
    ∂ψ/∂I_k = J⁻¹·f_k (Wb per A) at its solution; `origin` is the
    (currents, ψ) of the solve it started from, if any.
    """

    psi_free: np.ndarray
    preconditioner: object
    currents: np.ndarray | None = None
    slopes: np.ndarray | None = None
    origin: tuple[np.ndarray, np.ndarray] | None = None

    def predict(self, currents: np.ndarray) -> tuple[np.ndarray, ...]:
        """Start ψ candidates for a solve at `currents` (A), the likeliest first.

        The Taylor step ψ + (∂ψ/∂I)·ΔI; when the origin lies on the line of ΔI
        (a straight run of table points), plus the curvature that the origin's ψ
        shows along that line, scaled by the square of the step ratio. Off a
        straight run (a turn of the table's path) this solve's own ψ too, as a
        long Taylor step through saturation can land further away.
        """
        if self.currents is None or self.slopes is None:
            return (self.psi_free,)
        ahead = currents - self.currents
        guess = self.psi_free + self.slopes @ ahead
        if self.origin is None:
            return guess, self.psi_free
        before, psi_before = self.origin
        back = before - self.currents
        length = float(np.dot(back, back))
        t = float(np.dot(back, ahead)) / length if length > 0.0 else 0.0
        if t == 0.0 or abs(t) > MAX_STEP_RATIO or np.linalg.norm(ahead - t * back) > 1e-9 * np.linalg.norm(ahead):
            return guess, self.psi_free
        curvature = psi_before - self.psi_free - self.slopes @ back  # ½·ψ''[back, back]
        return (guess + t * t * curvature,)


@dataclass(frozen=True)
class FdModel:
    """A geometry discretised for the built-in solver, ready for any currents."""

    geometry: Geometry
    grid: Grid
    system: CellSystem
    cells: MaterialCells
    region_index: np.ndarray  # (nz-1, nr-1) region of each cell, −1 = background
    coil_loads: tuple[np.ndarray, ...]  # free-node load per ampere, one per coil
    settings: SolverSettings

    def solve(self, currents: Sequence[float], start: FieldSolution | None = None) -> FieldSolution:
        """Solve at coil currents (A, in the geometry's coil order).

        `start`, a solution of this model at nearby currents, warm-starts the
        Newton iteration from the ψ it predicts here (`WarmStart.predict`) and
        reuses its factorisation as the preconditioner.
        """
        t0 = time.perf_counter()
        currents = np.asarray(currents, dtype=float)
        load = sum((i * f for i, f in zip(currents, self.coil_loads, strict=True)),
                   np.zeros(len(self.system.free)))
        warm = start.state if start is not None and isinstance(start.state, WarmStart) else None
        starts = (None,) if warm is None else warm.predict(currents)
        with one_thread():  # the banded solves are small: BLAS threads waiting for a busy core cost more than they give
            result = solve_newton(
                self.system, self.cells, load, self.settings.newton, start=starts[0],
                preconditioner=None if warm is None else warm.preconditioner, alternatives=starts[1:],
            )
        if not result.converged:
            raise MrvalveError(
                f"the nonlinear solve did not converge in {result.iterations} Newton iterations "
                f"(relative residual {result.residual:.2e}); raise solver.max_iterations"
            )
        lam = flux_linkages(self.coil_loads, result.psi_free)
        with one_thread():
            if not result.tangent.fresh:  # the converged Jacobian's factor: exact inductances and slopes,
                result.tangent.refactorise()  # and the next point's preconditioner
            ld, slopes = inductance_and_slopes(self.coil_loads, result.tangent)
        psi = expand(self.system, result.psi_free).reshape(self.grid.shape)
        nz, nr = self.grid.shape
        mat_cells = self.cells.index.reshape(nz - 1, nr - 1)
        probes = tuple(
            probe_result(self.grid, psi, p, mat_cells, self.cells.materials)
            for p in self.geometry.probes
        )
        info = SolverInfo(
            backend="fd",
            grid_shape=self.grid.shape,
            unknowns=len(self.system.free),
            iterations=result.iterations,
            residual=result.residual,
            wall_time=time.perf_counter() - t0,
            converged=result.converged,
        )
        return FieldSolution(
            coil_names=tuple(c.name for c in self.geometry.coils),
            currents=currents,
            flux_linkage=lam,
            inductance_incremental=ld,
            energy=result.energy,
            coenergy=float(np.dot(lam, currents)) - result.energy,
            probes=probes,
            saturation=self._saturation(result.b2),
            solver=info,
            field=FieldMap(self.grid.r, self.grid.z, psi, np.sqrt(np.maximum(result.b2, 0.0)).reshape(nz - 1, nr - 1)),
            state=WarmStart(result.psi_free, result.tangent.lu, currents, slopes,
                            None if warm is None or warm.currents is None else (warm.currents, warm.psi_free)),
        )

    def _saturation(self, b2: np.ndarray):
        flat = self.region_index.ravel()
        out = []
        for k, reg in enumerate(self.geometry.regions):
            mat = self.cells.materials[self.cells.index[flat == k][0]] if np.any(flat == k) else None
            if mat is None or not mat.is_magnetic:
                continue
            sel = flat == k
            out.append(part_saturation(reg.name, mat, b2[sel], self.system.volume[sel]))
        return tuple(out)


def prepare(
    geometry: Geometry, materials: Mapping[str, Material], settings: SolverSettings | None = None
) -> FdModel:
    """Discretise `geometry` on a graded tensor grid (see `grid.py`)."""
    settings = settings or SolverSettings()
    r_breaks, z_breaks = geometry.breakpoints()
    grid = build_grid(r_breaks, z_breaks, geometry.device_extent(), settings.grid)
    system = cell_system(grid)
    rc, zc = np.meshgrid(grid.r_centres, grid.z_centres)
    region_index = geometry.region_index_at(rc, zc)
    names = [geometry.background] + [reg.material for reg in geometry.regions]
    used = tuple(dict.fromkeys(names))
    lookup = {name: k for k, name in enumerate(used)}
    per_region = np.array([lookup[n] for n in names])
    cells = MaterialCells(
        materials=tuple(materials[name] for name in used),
        index=per_region[region_index.ravel() + 1],
    )
    loads = tuple(_coil_load(geometry, system, region_index.ravel(), c) for c in geometry.coils)
    return FdModel(geometry, grid, system, cells, region_index, loads, settings)


def _coil_load(geometry: Geometry, system: CellSystem, region_of_cell: np.ndarray, coil) -> np.ndarray:
    """Free-node load of a coil per ampere: J = ±N/A_grid over each winding's cells."""
    cell_load = np.zeros_like(system.load)
    rs, zs = system.grid.r, system.grid.z
    nr = len(rs) - 1
    dr = np.diff(rs)
    dz = np.diff(zs)
    names = [reg.name for reg in geometry.regions]
    for winding in coil.windings:
        sel = region_of_cell == names.index(winding.region)
        if not np.any(sel):
            raise MrvalveError(
                f"coil {coil.name!r}: region {winding.region!r} covers no grid cell; "
                "refine the grid (solver.h_max) or enlarge the region"
            )
        idx = np.flatnonzero(sel)
        area = float(np.sum(dr[idx % nr] * dz[idx // nr]))
        cell_load[idx] += (winding.polarity * winding.turns / area) * system.load[idx]
    return scatter(system, cell_load)
