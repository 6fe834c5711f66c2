"""Newton–Raphson for the nonlinear discrete magnetostatic energy.

The discrete problem is the minimum of the convex energy
Π(ψ) = Σ_c V_c·w_c(B²_c) − Fᵀψ, so Newton's step uses the exact Hessian and
a backtracking line search on Π guarantees progress from any start (zero or
a neighbouring solution). Sparse direct solves (SuperLU) throughout.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..materials import Material
from .discretise import CellSystem, assemble, expand, scatter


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
    """Newton's exact Jacobian (the energy's Hessian) at `state`."""
    coef = 2.0 * state.dnu / system.volume
    blocks = state.nu[:, None, None] * system.G
    nonlinear = coef != 0
    if np.any(nonlinear):
        g = state.gp[nonlinear]
        blocks[nonlinear] += coef[nonlinear, None, None] * g[:, :, None] * g[:, None, :]
    return assemble(system, blocks).tocsc()


def factorise(matrix: sp.csc_matrix) -> spla.SuperLU:
    return spla.splu(matrix, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})


@dataclass
class Tangent:
    """Solves with the exact Jacobian J: by conjugate gradients preconditioned with
    the latest sparse LU factorisation while that converges fast, else by a fresh LU.

    Newton's Jacobians change little between late iterations and between
    neighbouring current points, so an older factorisation is an excellent
    preconditioner and most steps cost a few sparse products instead of a
    factorisation. J is symmetric positive definite (the energy is convex).
    """

    matrix: sp.csc_matrix
    lu: spla.SuperLU | None = None
    max_cg: int = 12
    factorisations: int = 0

    def solve(self, rhs: np.ndarray, rtol: float) -> np.ndarray:
        if self.lu is not None:
            precond = spla.LinearOperator(self.matrix.shape, matvec=self.lu.solve, dtype=float)
            x, info = spla.cg(self.matrix, rhs, rtol=rtol, atol=0.0, maxiter=self.max_cg, M=precond)
            if info == 0:
                return x
        self.lu = factorise(self.matrix)
        self.factorisations += 1
        return self.lu.solve(rhs)

    def update(self, matrix: sp.csc_matrix) -> None:
        self.matrix = matrix


def solve_newton(
    system: CellSystem,
    cells: MaterialCells,
    load: np.ndarray,
    settings: NewtonSettings,
    start: np.ndarray | None = None,
    preconditioner: spla.SuperLU | None = None,
) -> NewtonResult:
    """Minimise the discrete energy for the free-node load vector `load` (A·m).

    `start` warm-starts ψ; `preconditioner` is a factorisation from a nearby
    solve (e.g. the neighbouring table point) to reuse.
    """
    groups = cells.groups()
    if not np.any(load):  # no current: the field is zero, whatever the start
        start = None
    psi = np.zeros(len(system.free)) if start is None else np.asarray(start, dtype=float).copy()
    state = EnergyState(system, groups, psi, load)
    scale = max(float(np.linalg.norm(load)), 1e-300)
    residual = float(np.linalg.norm(state.gradient)) / scale
    iterations = 0
    tangent = Tangent(jacobian(system, state), preconditioner)
    converged = residual <= settings.tolerance
    while not converged and iterations < settings.max_iterations:
        # inexact Newton: linear tolerance tightens with the residual (quadratic convergence)
        step = -tangent.solve(state.gradient, rtol=min(1e-2, 0.1 * residual))
        state, progressed = _line_search(system, groups, state, step, load)
        iterations += 1
        residual = float(np.linalg.norm(state.gradient)) / scale
        tangent.update(jacobian(system, state))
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


def _line_search(system, groups, state: EnergyState, step: np.ndarray, load: np.ndarray) -> tuple[EnergyState, bool]:
    """Backtrack until the energy falls (Armijo) or, at round-off, the residual does.

    Returns the new state and whether it made progress.
    """
    slope = float(np.dot(state.gradient, step))
    grad_norm = np.linalg.norm(state.gradient)
    noise = 1e-13 * max(abs(state.objective), abs(state.energy), 1e-300)
    alpha = 1.0
    for _ in range(30):
        trial = EnergyState(system, groups, state.psi_free + alpha * step, load)
        if trial.objective < state.objective and trial.objective <= state.objective + 1e-4 * alpha * slope:
            return trial, True
        at_roundoff = abs(trial.objective - state.objective) <= noise
        if at_roundoff and np.linalg.norm(trial.gradient) < 0.9 * grad_norm:
            return trial, True
        alpha *= 0.5
    return state, False


def flux_linkages(load_per_amp: Sequence[np.ndarray], psi_free: np.ndarray) -> np.ndarray:
    """λ_k = f_kᵀψ for each coil's load vector per ampere (Wb-turn)."""
    return np.array([float(np.dot(f, psi_free)) for f in load_per_amp])


def incremental_inductance(load_per_amp: Sequence[np.ndarray], tangent: Tangent) -> np.ndarray:
    """∂λ_j/∂I_k = f_jᵀ·J⁻¹·f_k from the converged Jacobian (H)."""
    sens = [tangent.solve(f, rtol=1e-10) for f in load_per_amp]
    return np.array([[float(np.dot(fj, sk)) for sk in sens] for fj in load_per_amp])
