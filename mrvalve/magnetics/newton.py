"""Newton–Raphson for the nonlinear discrete magnetostatic energy.

The discrete problem is the minimum of the convex energy
Π(ψ) = Σ_c V_c·w_c(B²_c) − Fᵀψ, so Newton's step uses the exact Hessian and
a backtracking line search on Π guarantees progress from any start (zero or
a neighbouring solution). The linear solves are conjugate gradients
preconditioned by an earlier factorisation of the Jacobian, else a fresh one:
a banded Cholesky (LAPACK) on the tensor grid's narrow band, the sparse LU
(SuperLU) when the band is too wide or the matrix not positive definite.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

from ..materials.library import Material
from .discretise import CellSystem, expand, scatter

ROUNDOFF_TRIALS = 4  # line-search steps in a row whose energy change is round-off before it gives up
PCG_RATE_CHECKS = (3, 6)  # CG iterations after which a too slow convergence gives up for a fresh factorisation
INDUCTANCE_RTOL = 1e-6  # relative residual of the J·x = f solves behind the incremental inductances
# widest band (diagonals kept, i.e. half-bandwidth + 1) factorised banded: on a grid of ~255 free nodes
# across, the band's back-substitutions fall behind the sparse LU's, and its memory grows as n·width
MAX_BAND_WIDTH = 256


@dataclass(frozen=True)
class NewtonSettings:
    """Convergence controls of the nonlinear solve."""

    tolerance: float = 1e-7  # relative residual ‖∇Π‖ / ‖F‖
    step_tolerance: float = 1e-8  # or relative Newton step ‖Δψ‖ / ‖ψ‖ (kinks of ν(B²) at round-off)
    stall_step_tolerance: float = 1e-6  # relative step accepted when the energy no longer falls
    max_iterations: int = 60


@dataclass(frozen=True)
class MaterialCells:
    """Cells grouped by material, so each B–H curve is evaluated once per step."""

    materials: tuple[Material, ...]
    index: np.ndarray  # (nc,) index into materials

    def groups(self) -> list[tuple[Material, np.ndarray]]:
        return [(m, np.flatnonzero(self.index == k)) for k, m in enumerate(self.materials)]


@dataclass(frozen=True)
class NewtonResult:
    """Converged free-node ψ with the per-cell state and the final factorised Jacobian."""

    psi_free: np.ndarray
    b2: np.ndarray  # (nc,) energy-mean |B|² per cell, T²
    nu: np.ndarray  # (nc,) reluctivity per cell, m/H
    energy: float  # J
    iterations: int
    residual: float
    converged: bool
    tangent: Tangent  # exact Jacobian at the solution, for sensitivities


class EnergyState:
    """ψ-dependent cell quantities of the energy functional."""

    def __init__(self, system: CellSystem, groups, psi_free: np.ndarray, load: np.ndarray):
        self.psi_free = psi_free
        pc = expand(system, psi_free)[system.nodes]
        self.gp = np.einsum("cij,cj->ci", system.G, pc)
        self.b2 = np.einsum("ci,ci->c", pc, self.gp) / system.volume
        nc = len(self.b2)
        self.nu = np.empty(nc)
        self.dnu = np.empty(nc)
        w = np.empty(nc)
        for mat, idx in groups:
            self.nu[idx], self.dnu[idx] = mat.reluctivity(self.b2[idx])
            w[idx] = mat.energy_density(self.b2[idx])
        self.energy = float(np.dot(system.volume, w))
        self.objective = self.energy - float(np.dot(load, psi_free))
        self.gradient = scatter(system, self.nu[:, None] * self.gp) - load


def jacobian(system: CellSystem, state: EnergyState) -> sp.csc_matrix:
    """Newton's exact Jacobian (the energy's Hessian) at `state`: Σ_c ν_c·G_c + (2ν'_c/V_c)·g_c·g_cᵀ."""
    coef = 2.0 * state.dnu / system.volume
    g = state.gp
    outer = (coef[:, None] * g)[:, :, None] * g[:, None, :]
    data = system.permeance_map @ state.nu + system.entry_map @ outer.reshape(-1)
    # the pattern is symmetric: its CSR arrays are the CSC arrays of Jᵀ = J
    return sp.csc_matrix((data, system.pattern.indices, system.pattern.indptr), shape=system.pattern.shape)


def factorise(matrix: sp.csc_matrix) -> spla.SuperLU:
    return spla.splu(matrix, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})


class BandTooWideError(ValueError):
    """The matrix's band is wider than `MAX_BAND_WIDTH`: the sparse LU is the faster and leaner solve there."""


class BandedCholesky:
    """L·Lᵀ of a symmetric positive definite matrix, in LAPACK band storage.

    `order` (None: the natural one) numbers the unknowns so that the band is
    narrow: on a tensor grid numbered along its shorter side the half-bandwidth
    is that side's node count, and the dense band kernels beat the general
    sparse LU for the factorisation and the back-substitution alike. Reads the
    lower triangle. Raises `numpy.linalg.LinAlgError` if the matrix is not
    positive definite, `BandTooWideError` beyond `MAX_BAND_WIDTH`.
    """

    def __init__(self, matrix: sp.csc_matrix, order: np.ndarray | None = None):
        n = matrix.shape[0]
        rows = matrix.indices
        cols = np.repeat(np.arange(n), np.diff(matrix.indptr))
        if order is not None:
            rank = np.empty(n, dtype=np.int64)
            rank[order] = np.arange(n)
            rows, cols = rank[rows], rank[cols]
        lower = rows >= cols
        offset, cols = rows[lower] - cols[lower], cols[lower]
        width = int(offset.max()) + 1
        if width > MAX_BAND_WIDTH:
            raise BandTooWideError(f"half-bandwidth {width - 1} > {MAX_BAND_WIDTH - 1}")
        band = np.zeros((width, n), order="F")
        band.ravel(order="F")[offset + width * cols] = matrix.data[lower]
        factor, info = lapack.dpbtrf(band, lower=1, overwrite_ab=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"not positive definite (LAPACK dpbtrf info {info})")
        self.factor = factor
        self.order = order

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """matrix⁻¹·rhs for rhs (n,) or (n, k)."""
        if self.order is None:
            return lapack.dpbtrs(self.factor, rhs, lower=1)[0]
        out = np.empty_like(rhs, dtype=float)
        out[self.order] = lapack.dpbtrs(self.factor, rhs[self.order], lower=1)[0]
        return out


def factorise_spd(matrix: sp.csc_matrix, order: np.ndarray | None = None) -> BandedCholesky | spla.SuperLU:
    """Banded Cholesky of a Jacobian (unknowns in `order`); its sparse LU if the band is too wide
    or the matrix not positive definite."""
    try:
        return BandedCholesky(matrix, order)
    except (np.linalg.LinAlgError, BandTooWideError):
        return factorise(matrix)


@dataclass
class Tangent:
    """Solves with the exact Jacobian J: by conjugate gradients preconditioned with
    the latest sparse LU factorisation while that converges fast, else by a fresh LU.

    Newton's Jacobians change little between late iterations and between
    neighbouring current points, so an older factorisation is an excellent
    preconditioner and most steps cost a few sparse products instead of a
    factorisation. J is symmetric positive definite (the energy is convex).
    While the LU factorises J itself (`fresh`), a solve is one back-substitution.
    """

    matrix: sp.csc_matrix
    lu: BandedCholesky | spla.SuperLU | None = None
    order: np.ndarray | None = None  # unknowns' order for the banded factorisation (None: natural)
    factoriser: Callable[[sp.csc_matrix], object] | None = None  # None: `factorise_spd` in `order`
    max_cg: int = 12
    factorisations: int = 0
    fresh: bool = False  # lu factorises `matrix` itself

    def solve(self, rhs: np.ndarray, rtol: float) -> np.ndarray:
        """J⁻¹·rhs to relative residual `rtol` per column (rhs: (n,) or (n, k))."""
        if self.lu is not None and self.fresh:
            return self.lu.solve(rhs)
        if self.lu is not None:
            x, ok = _pcg(self.matrix, rhs, self.lu.solve, rtol, self.max_cg)
            if ok:
                return x
        self.refactorise()
        return self.lu.solve(rhs)

    def refactorise(self) -> None:
        """Factorise the current Jacobian (the LU is then fresh)."""
        self.lu = factorise_spd(self.matrix, self.order) if self.factoriser is None else self.factoriser(self.matrix)
        self.factorisations += 1
        self.fresh = True

    def update(self, matrix: sp.csc_matrix) -> None:
        self.matrix = matrix
        self.fresh = False


def _pcg(matrix: sp.csc_matrix, rhs: np.ndarray, precond, rtol: float, maxiter: int) -> tuple[np.ndarray, bool]:
    """Preconditioned conjugate gradients on every column of `rhs` at once.

    Stops each column at ‖r‖ ≤ rtol·‖rhs‖; returns (x, whether all columns did
    within `maxiter` iterations). x has the shape of `rhs`.
    """
    b = rhs.reshape(len(rhs), -1)
    x = np.zeros_like(b)
    target = rtol * np.linalg.norm(b, axis=0)
    active = np.flatnonzero(target > 0.0)  # a zero column has the solution zero
    if not len(active):
        return x.reshape(rhs.shape), True
    r = b[:, active].copy()
    z = precond(r)
    p = z.copy()
    rz = np.einsum("ij,ij->j", r, z)
    start = np.linalg.norm(r, axis=0)
    for k in range(1, maxiter + 1):
        q = matrix @ p
        alpha = rz / np.einsum("ij,ij->j", p, q)
        x[:, active] += alpha * p
        r -= alpha * q
        norm = np.linalg.norm(r, axis=0)
        going = norm > target[active]
        if not np.any(going):
            return x.reshape(rhs.shape), True
        if k in PCG_RATE_CHECKS and _too_slow(norm / start, rtol, k, maxiter):
            return x.reshape(rhs.shape), False
        if not np.all(going):
            active, r, p, rz, start = active[going], r[:, going], p[:, going], rz[going], start[going]
        z = precond(r)
        rz_new = np.einsum("ij,ij->j", r, z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return x.reshape(rhs.shape), False


def _too_slow(reduction: np.ndarray, rtol: float, done: int, maxiter: int) -> bool:
    """Whether CG, having reduced the residuals by `reduction` in `done` iterations,
    would need more than `maxiter` in all at that geometric rate to reach `rtol`."""
    worst = float(np.max(reduction))
    if worst >= 1.0:
        return True
    return np.log(rtol) / (np.log(worst) / done) > maxiter


class FdEnergy:
    """The tensor grid's discrete energy as `minimise` sees it: states and Jacobians of free-node ψ."""

    def __init__(self, system: CellSystem, cells: MaterialCells):
        self.system = system
        self.groups = cells.groups()
        self.order = system.band_order

    def state(self, psi_free: np.ndarray, load: np.ndarray) -> EnergyState:
        return EnergyState(self.system, self.groups, psi_free, load)

    def jacobian(self, state: EnergyState) -> sp.csc_matrix:
        return jacobian(self.system, state)

    def factorise(self, matrix: sp.csc_matrix) -> BandedCholesky | spla.SuperLU:
        return factorise_spd(matrix, self.order)


def solve_newton(
    system: CellSystem,
    cells: MaterialCells,
    load: np.ndarray,
    settings: NewtonSettings,
    start: np.ndarray | None = None,
    preconditioner: BandedCholesky | spla.SuperLU | None = None,
    alternatives: Sequence[np.ndarray] = (),
) -> NewtonResult:
    """Minimise the tensor grid's discrete energy for the free-node load vector `load` (A·m) (see `minimise`)."""
    return minimise(FdEnergy(system, cells), load, settings, start, preconditioner, alternatives)


def minimise(
    problem,
    load: np.ndarray,
    settings: NewtonSettings,
    start: np.ndarray | None = None,
    preconditioner=None,
    alternatives: Sequence[np.ndarray] = (),
) -> NewtonResult:
    """Newton with a line search on a convex discrete energy Π(x) = W(x) − loadᵀx.

    `problem` gives `state(x, load)` (with psi_free, b2, nu, energy, objective,
    gradient), `jacobian(state)` (sparse SPD) and `factorise(matrix)`. `start`
    warm-starts x, or the one of `alternatives` of lower Π does;
    `preconditioner` is a factorisation from a nearby solve to reuse.
    """
    if not np.any(load):  # no current: the field is zero, whatever the start
        start = None
    n = len(load)
    psi = np.zeros(n) if start is None else np.asarray(start, dtype=float).copy()
    state = problem.state(psi, load)
    if start is not None:
        for other in alternatives:  # the start of lowest energy Π is nearest the minimum of the convex Π
            candidate = problem.state(np.asarray(other, dtype=float).copy(), load)
            if candidate.objective < state.objective:
                state = candidate
    scale = max(float(np.linalg.norm(load)), 1e-300)
    residual = float(np.linalg.norm(state.gradient)) / scale
    iterations = 0
    tangent = Tangent(problem.jacobian(state), preconditioner, factoriser=problem.factorise)
    converged = residual <= settings.tolerance
    while not converged and iterations < settings.max_iterations:
        step = -tangent.solve(state.gradient, rtol=forcing(residual, settings.tolerance))
        state, progressed = _line_search(problem, state, step, load)
        iterations += 1
        residual = float(np.linalg.norm(state.gradient)) / scale
        tangent.update(problem.jacobian(state))
        relative_step = np.linalg.norm(step) / max(np.linalg.norm(state.psi_free), 1e-300)
        # at round-off the kinks of the tabulated ν(B²) can make Newton cycle between two
        # quadratic models; a step that small no longer changes any reported figure
        stalled = not progressed and relative_step <= settings.stall_step_tolerance
        converged = residual <= settings.tolerance or relative_step <= settings.step_tolerance or stalled
    return NewtonResult(
        psi_free=state.psi_free,
        b2=state.b2,
        nu=state.nu,
        energy=state.energy,
        iterations=iterations,
        residual=residual,
        converged=converged,
        tangent=tangent,
    )


def forcing(residual: float, tolerance: float) -> float:
    """Relative tolerance of the linear solve of a Newton step from relative residual `residual`.

    A tenth of the residual (quadratic convergence; far from the solution, where
    Newton's model is poor anyway, at most 0.1), but never below what lands the
    step's linear residual a decade under `tolerance`: solving the last step
    further only overshoots the convergence test.
    """
    return min(0.1, max(0.1 * residual, 0.1 * tolerance / max(residual, 1e-300)))


def _line_search(problem, state, step: np.ndarray, load: np.ndarray):
    """Backtrack until the energy falls (Armijo) or, at round-off, the residual does.

    Returns the new state and whether it made progress. Round-off is the
    worst-case error of the energy's sum over the cells, n·ε·(|Π| + |W|): near
    the solution it exceeds the energy change of a good Newton step. Shorter
    steps than `ROUNDOFF_TRIALS` halvings into round-off no longer change the
    energy, so the search gives up there.
    """
    slope = float(np.dot(state.gradient, step))
    grad_norm = np.linalg.norm(state.gradient)
    noise = len(state.b2) * np.finfo(float).eps * max(abs(state.objective) + abs(state.energy), 1e-300)
    alpha = 1.0
    in_roundoff = 0
    for _ in range(30):
        trial = problem.state(state.psi_free + alpha * step, load)
        if trial.objective < state.objective and trial.objective <= state.objective + 1e-4 * alpha * slope:
            return trial, True
        at_roundoff = abs(trial.objective - state.objective) <= noise
        if at_roundoff and np.linalg.norm(trial.gradient) < 0.9 * grad_norm:
            return trial, True
        in_roundoff = in_roundoff + 1 if at_roundoff else 0
        if in_roundoff == ROUNDOFF_TRIALS:
            break
        alpha *= 0.5
    return state, False


def flux_linkages(load_per_amp: Sequence[np.ndarray], psi_free: np.ndarray) -> np.ndarray:
    """λ_k = f_kᵀψ for each coil's load vector per ampere (Wb-turn)."""
    return np.array([float(np.dot(f, psi_free)) for f in load_per_amp])


def incremental_inductance(load_per_amp: Sequence[np.ndarray], tangent: Tangent) -> np.ndarray:
    """∂λ_j/∂I_k = f_jᵀ·J⁻¹·f_k from the converged Jacobian (H)."""
    return inductance_and_slopes(load_per_amp, tangent)[0]


def inductance_and_slopes(load_per_amp: Sequence[np.ndarray], tangent: Tangent) -> tuple[np.ndarray, np.ndarray]:
    """(∂λ_j/∂I_k in H, ∂ψ/∂I_k = J⁻¹·f_k as (n_free, n_coils) in Wb/A) from the converged Jacobian.

    With x_k ≈ J⁻¹f_k, the symmetric form f_jᵀx_k + x_jᵀf_k − x_jᵀJx_k is off by
    e_jᵀJe_k (e = J⁻¹f − x): second order in the solve's error, so a solve to a
    relative residual of `INDUCTANCE_RTOL` gives the inductances to round-off.
    """
    loads = np.asfortranarray(np.column_stack(load_per_amp))
    x = tangent.solve(loads, rtol=INDUCTANCE_RTOL)
    cross = loads.T @ x
    quadratic = x.T @ (tangent.matrix @ x)
    return cross + cross.T - 0.5 * (quadratic + quadratic.T), x
