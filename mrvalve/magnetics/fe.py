"""The built-in nonlinear axisymmetric solver (backend ``fe``): P2 triangles on a body-fitted mesh.

`prepare_fe` meshes a `Geometry` (`mesh.py`), numbers its P2 nodes and
precomputes the field matrices and coil loads once (`p2.py`); `FeModel.solve`
then solves any set of coil currents by Newton on the convex energy
Π(a) = Σ_q c_q·w(|B_q|²) − Fᵀa, whose exact Hessian is
Σ_q c_q·[ν_q·D_qᵀD_q + 2ν'_q·(D_qᵀB_q)(D_qᵀB_q)ᵀ] (ν' = dν/d|B|²),
warm-started along a table from the neighbouring point's solution.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..base.errors import MrvalveError
from ..base.threads import one_thread
from ..geometry.model import Geometry
from ..materials.library import Material
from .fd import WarmStart
from .fields import part_saturation
from .mesh import Mesh, mesh_geometry
from .newton import NewtonSettings, flux_linkages, inductance_and_slopes, minimise
from .p2 import P2System, p2_system
from .probes import ProbeSampler, probe_result, probe_sampler
from .solution import FieldSolution, MeshFieldMap, SolverInfo


def is_magnetic(material: Material) -> bool:
    """Whether the material's permeability differs from free space (its corners make the field singular)."""
    return not (material.is_linear and abs(float(material.mu_r) - 1.0) < 1e-9)


class FeEnergy:
    """The P2 discrete energy as `newton.minimise` sees it (the Jacobian from the model's `JacobianMaps`)."""

    def __init__(self, model: FeModel):
        self.system = model.system
        self.maps = model.jacobian_maps
        self.factoriser = model.factoriser
        self.groups = model.groups

    def state(self, a_free: np.ndarray, load: np.ndarray) -> FeState:
        return FeState(self, a_free, load)

    def jacobian(self, state: FeState) -> sp.csc_matrix:
        s, maps = self.system, self.maps
        data = maps.linear @ (s.weight * state.nu).ravel()
        k = maps.nonlinear
        if len(k):
            c = 2.0 * s.weight[k] * state.dnu[k]  # ≥ 0 on a convex B–H table; signed where it is not
            blocks = np.matmul((state.db[k] * c[..., None]).transpose(0, 2, 1), state.db[k])
            data += np.bincount(maps.slots, weights=blocks.reshape(-1)[maps.kept], minlength=len(data))
        return sp.csc_matrix((data, s.pattern.indices, s.pattern.indptr), shape=s.pattern.shape)

    def factorise(self, matrix: sp.csc_matrix):
        return self.factoriser(matrix)


class FeState:
    """a-dependent quadrature-point quantities: B (T), |B|² (`b2`, per point), ν, dν/d|B|², energy, gradient."""

    def __init__(self, energy: FeEnergy, a_free: np.ndarray, load: np.ndarray):
        s = energy.system
        self.psi_free = a_free
        a_e = s.expand(a_free)[s.p2.elements]
        self.b = np.einsum("eqkj,ej->eqk", s.D, a_e)  # (nt, nq, 2)
        b2 = np.einsum("eqk,eqk->eq", self.b, self.b)
        self.nu = np.empty_like(b2)
        self.dnu = np.empty_like(b2)
        w = np.empty_like(b2)
        for mat, idx in energy.groups:
            w[idx], self.nu[idx], self.dnu[idx] = mat.energy_and_reluctivity(b2[idx])
        self.b2 = b2.ravel()
        self.energy = float(np.sum(s.weight * w))
        self.objective = self.energy - float(np.dot(load, a_free))
        self.db = np.einsum("eqk,eqki->eqi", self.b, s.D)  # D_qᵀB_q, (nt, nq, 6)
        self.gradient = s.scatter(np.einsum("eq,eqi->ei", s.weight * self.nu, self.db)) - load


class Cholmod:
    """A CHOLMOD Cholesky factor (scikit-sparse) behind the `.solve` of a SuperLU."""

    def __init__(self, factor):
        self.factor = factor

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return self.factor(rhs)


def factoriser(pattern: sp.csc_matrix) -> Callable[[sp.csc_matrix], object]:
    """Cholesky of SPD matrices of `pattern`'s structure: CHOLMOD with the symbolic analysis done once, where
    scikit-sparse is installed; SuperLU (scipy) otherwise."""
    try:
        from sksparse.cholmod import analyze
    except ImportError:
        return _superlu
    structure = sp.csc_matrix((np.ones(pattern.nnz), pattern.indices, pattern.indptr), shape=pattern.shape)
    symbolic = analyze(structure, mode="simplicial", ordering_method="amd")

    def cholmod(matrix: sp.csc_matrix) -> Cholmod:
        return Cholmod(symbolic.cholesky(matrix))

    return cholmod


def _superlu(matrix: sp.csc_matrix) -> spla.SuperLU:
    return spla.splu(matrix, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True, "DiagPivotThresh": 0.0})


@dataclass(frozen=True)
class JacobianMaps:
    """Fixed per mesh: `linear` (nnz, nt·nq) maps c_q·ν_q to the CSC data of Σ_q c_q·ν_q·D_qᵀD_q; the ν' term is
    assembled on the `nonlinear` elements only, their flattened 6×6 entries `kept` going to CSC `slots`."""

    linear: sp.csr_matrix
    nonlinear: np.ndarray
    kept: np.ndarray
    slots: np.ndarray


def jacobian_maps(system: P2System, nonlinear: np.ndarray) -> JacobianMaps:
    """The maps of `JacobianMaps` for a P2 system and its nonlinear elements."""
    nt, nq = system.weight.shape
    outer = np.einsum("eqki,eqkj->eqij", system.D, system.D).reshape(nt, nq, 36)
    slot = np.full(nt * 36, -1, dtype=np.int64)
    slot[system.entry_keep] = system.entry_slot
    slot = slot.reshape(nt, 1, 36)
    rows = np.broadcast_to(slot, outer.shape)
    cols = np.broadcast_to(np.arange(nt * nq).reshape(nt, nq, 1), outer.shape)
    keep = rows >= 0
    linear = sp.csr_matrix((outer[keep], (rows[keep], cols[keep])), shape=(system.pattern.nnz, nt * nq))
    entries = slot[nonlinear, 0, :].ravel()
    return JacobianMaps(linear, nonlinear, np.flatnonzero(entries >= 0), entries[entries >= 0])


@dataclass(frozen=True)
class FeModel:
    """A geometry meshed for the built-in P2 solver, ready for any currents."""

    geometry: Geometry
    mesh: Mesh
    system: P2System
    materials: tuple[Material, ...]
    material_index: np.ndarray  # (nt,) index into materials
    coil_loads: tuple[np.ndarray, ...]  # free-node load per ampere, one per coil
    newton: NewtonSettings
    groups: tuple[tuple[Material, np.ndarray], ...]  # each material used and its triangles
    jacobian_maps: JacobianMaps
    factoriser: Callable[[sp.csc_matrix], object]  # SPD matrix of the system's pattern → factor with .solve
    samplers: tuple[ProbeSampler, ...]  # one per probe of the geometry

    def solve(self, currents: Sequence[float], start: FieldSolution | None = None) -> FieldSolution:
        """Solve at coil currents (A, in the geometry's coil order), warm-started from `start`'s state if given."""
        t0 = time.perf_counter()
        currents = np.asarray(currents, dtype=float)
        load = sum((i * f for i, f in zip(currents, self.coil_loads, strict=True)),
                   np.zeros(len(self.system.free)))
        warm = start.state if start is not None and isinstance(start.state, WarmStart) else None
        starts = (None,) if warm is None else warm.predict(currents)
        energy = FeEnergy(self)
        with one_thread():
            result = minimise(energy, load, self.newton, start=starts[0],
                              preconditioner=None if warm is None else warm.preconditioner, alternatives=starts[1:])
            if not result.converged:
                raise MrvalveError(
                    f"the nonlinear solve did not converge in {result.iterations} Newton iterations "
                    f"(relative residual {result.residual:.2e}); raise solver.max_iterations"
                )
            if not result.tangent.fresh:  # the converged Jacobian's factor: one solve for the inductances,
                result.tangent.refactorise()  # and the next point's preconditioner
            ld, slopes = inductance_and_slopes(self.coil_loads, result.tangent)
        lam = flux_linkages(self.coil_loads, result.psi_free)
        a = self.system.expand(result.psi_free)
        probes = tuple(probe_result(p, a, self.material_index, self.materials) for p in self.samplers)
        info = SolverInfo(backend="fe", grid_shape=(0, 0), unknowns=len(self.system.free),
                          iterations=result.iterations, residual=result.residual,
                          wall_time=time.perf_counter() - t0, converged=result.converged,
                          elements=len(self.mesh.triangles))
        b2 = result.b2.reshape(self.system.weight.shape)
        return FieldSolution(
            coil_names=tuple(c.name for c in self.geometry.coils),
            currents=currents,
            flux_linkage=lam,
            inductance_incremental=ld,
            energy=result.energy,
            coenergy=float(np.dot(lam, currents)) - result.energy,
            probes=probes,
            saturation=self._saturation(b2),
            solver=info,
            field=MeshFieldMap(self.system.p2.nodes, self.mesh.triangles, self.system.p2.elements, a,
                               np.sqrt(np.maximum(b2, 0.0)), self.mesh.region),
            state=WarmStart(result.psi_free, result.tangent.lu, currents, slopes,
                            None if warm is None or warm.currents is None else (warm.currents, warm.psi_free)),
        )

    def _saturation(self, b2: np.ndarray):
        out = []
        for k, reg in enumerate(self.geometry.regions):
            sel = self.mesh.region == k
            if not np.any(sel):
                continue
            mat = self.materials[self.material_index[np.flatnonzero(sel)[0]]]
            if not mat.is_magnetic:
                continue
            out.append(part_saturation(reg.name, mat, b2[sel].ravel(), self.system.weight[sel].ravel()))
        return tuple(out)


def prepare_fe(geometry: Geometry, materials: Mapping[str, Material], settings=None) -> FeModel:
    """Mesh `geometry` and precompute its P2 system; `settings` is a `SolverSettings` (its `mesh` and `newton`)."""
    from .settings import SolverSettings

    settings = settings or SolverSettings()
    used = _used_materials(geometry)
    magnetic = {name for name in used if is_magnetic(materials[name])}
    return model_on_mesh(geometry, materials, mesh_geometry(geometry, magnetic, settings.mesh), settings.newton)


def model_on_mesh(geometry: Geometry, materials: Mapping[str, Material], mesh: Mesh,
                  newton: NewtonSettings) -> FeModel:
    """The P2 model of `geometry` on a given mesh of it (e.g. a refined one)."""
    system = p2_system(mesh, geometry.box)
    used = _used_materials(geometry)
    lookup = {name: k for k, name in enumerate(used)}
    per_region = np.array([lookup[n] for n in [geometry.background] + [reg.material for reg in geometry.regions]])
    material_index = per_region[mesh.region + 1]
    loads = tuple(_coil_load(geometry, system, c) for c in geometry.coils)
    mats = tuple(materials[n] for n in used)
    groups = tuple((m, idx) for k, m in enumerate(mats) if len(idx := np.flatnonzero(material_index == k)))
    nonlinear = np.sort(np.concatenate([idx for m, idx in groups if not m.is_linear] or [np.zeros(0, np.int64)]))
    return FeModel(geometry, mesh, system, mats, material_index, loads,
                   newton, groups, jacobian_maps(system, nonlinear), factoriser(system.pattern),
                   tuple(probe_sampler(system.p2, p) for p in geometry.probes))


def _used_materials(geometry: Geometry) -> tuple[str, ...]:
    return tuple(dict.fromkeys([geometry.background] + [reg.material for reg in geometry.regions]))


def _coil_load(geometry: Geometry, system: P2System, coil) -> np.ndarray:
    """Free-node load of a coil per ampere: j = ±N/A over each winding's triangles (A the meshed area)."""
    names = [reg.name for reg in geometry.regions]
    density = np.zeros(len(system.element_region))
    area = system.p2.mesh.areas
    for winding in coil.windings:
        sel = system.element_region == names.index(winding.region)
        if not np.any(sel):
            raise MrvalveError(f"coil {coil.name!r}: region {winding.region!r} holds no mesh triangle")
        density[sel] += winding.polarity * winding.turns / float(area[sel].sum())
    return system.load(density)
