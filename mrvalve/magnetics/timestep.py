"""One implicit time step of the eddy-current model: each coil's circuit during a phase (`Drive`), and
Newton on the step's convex merit function Φ(ψ) with its linear solver, re-solving while flyback diodes
change state (`implicit_step`). The time stepping around it is `transient.py`'s."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..base.errors import MrvalveError
from .fd import FdModel
from .newton import EnergyState, NewtonSettings, factorise, jacobian

DIODE_PASSES = 4  # re-solves of one step while diodes change state
REFRESH_CG = 8  # CG iterations above which the preconditioner's LU is made afresh at the next solve (see
# LinearSolver); one factorisation costs ~20 back-substitutions


class StepMatrices(Protocol):
    """What a step needs of the transient model (`transient.TransientModel`)."""

    fd: FdModel
    loads: np.ndarray  # (n_free, n_coils) coil load vectors per ampere
    mass: sp.csc_matrix  # (n_free, n_free) eddy-current mass matrix, S


@dataclass(frozen=True)
class Drive:
    """One coil's circuit during a phase."""

    kind: str  # "voltage" (emf through a loop resistance), "current" (prescribed), "diode", "open"
    value: float  # V for "voltage", A for "current", else 0
    resistance: float  # Ω, whole loop: winding + external
    external: float  # Ω, the part outside the winding (source resistance, R_off)
    polarity: float  # +1 / −1: the current direction a diode passes

    @property
    def steady(self) -> float:
        """The current this drive settles to (A)."""
        if self.kind == "voltage":
            return self.value / self.resistance
        return self.value if self.kind == "current" else 0.0



# -- one implicit step: Newton on the convex merit function -----------------------------------------
@dataclass(frozen=True)
class _StepProblem:
    """ψ̇ = α·ψ + β on this step; the coils with a circuit equation and their emf / conductance."""

    alpha: float  # 1/s
    beta: np.ndarray  # (n_free,) Wb/s
    circuit: np.ndarray  # coil indices
    emf: np.ndarray  # V
    conductance: np.ndarray  # 1/Ω, of the whole loop
    load: np.ndarray  # (n_free,) the constant part b of the gradient


def _problem(model: StepMatrices, drives: Sequence[Drive], blocked: np.ndarray, alpha: float,
             beta: np.ndarray) -> _StepProblem:
    circuit = np.array([k for k, d in enumerate(drives)
                        if d.kind == "voltage" or (d.kind == "diode" and not blocked[k])], dtype=int)
    emf = np.array([drives[k].value for k in circuit])
    conductance = np.array([1.0 / drives[k].resistance for k in circuit])
    fc = model.loads[:, circuit]
    prescribed = np.array([d.value if d.kind == "current" else 0.0 for d in drives])
    load = fc @ (conductance * (emf - fc.T @ beta)) - model.mass @ beta + model.loads @ prescribed
    return _StepProblem(alpha, beta, circuit, emf, conductance, load)


class _Point:
    """Φ, ∇Φ and the static state at one ψ of a step problem."""

    def __init__(self, model: StepMatrices, problem: _StepProblem, psi: np.ndarray, groups):
        self.base = EnergyState(model.fd.system, groups, psi, problem.load)
        self.psi = psi
        lam = model.loads[:, problem.circuit].T @ psi
        m_psi = model.mass @ psi
        quadratic = 0.5 * problem.alpha * (float(psi @ m_psi) + float(lam @ (problem.conductance * lam)))
        self.objective = self.base.objective + quadratic
        self.size = abs(self.base.objective) + self.base.energy + quadratic  # round-off scale of Φ
        circuit_term = model.loads[:, problem.circuit] @ (problem.conductance * lam)
        self.gradient = self.base.gradient + problem.alpha * (m_psi + circuit_term)


class LinearSolver:
    """Solves with a step's Jacobian J = K + α·F_c·G_c·F_cᵀ, K = H + α·M (symmetric positive definite).

    Conjugate gradients preconditioned with the Woodbury inverse of the LU of
    an earlier K: the Jacobians of neighbouring steps and iterations differ
    little, so most solves cost a few LU back-substitutions. When CG stalls,
    K is factorised afresh (then the preconditioner is J⁻¹ itself); after a
    solve that needed more than `refresh_cg` iterations the next one factorises
    afresh too, since the LU's staleness only grows along the run (CG climbs
    from 3 to 15 iterations before it stalls; refreshing at 8 makes a dual-coil
    step run ~17 % cheaper). One instance lives for one run.
    """

    def __init__(self, max_cg: int = 15, refresh_cg: int | None = None):
        self.max_cg = max_cg
        self.refresh_cg = REFRESH_CG if refresh_cg is None else refresh_cg
        self.lu = None
        self.circuit: tuple[int, ...] | None = None
        self.x = np.zeros((0, 0))  # lu⁻¹·F_c
        self.factorisations = 0

    def solve(self, model: StepMatrices, problem: _StepProblem, stiffness: sp.csc_matrix, rhs: np.ndarray,
              rtol: float) -> np.ndarray:
        fc = model.loads[:, problem.circuit]
        coupling = problem.alpha * problem.conductance

        def apply_jacobian(v: np.ndarray) -> np.ndarray:
            return stiffness @ v + fc @ (coupling * (fc.T @ v))

        n = len(rhs)
        if self.lu is not None:
            precond = spla.LinearOperator((n, n), matvec=lambda v: self._inverse(fc, problem, v), dtype=float)
            operator = spla.LinearOperator((n, n), matvec=apply_jacobian, dtype=float)
            count = [0]
            x, info = spla.cg(operator, rhs, rtol=rtol, atol=0.0, maxiter=self.max_cg, M=precond,
                              callback=lambda _: count.__setitem__(0, count[0] + 1))
            if info == 0:
                if count[0] > self.refresh_cg:  # the LU has gone stale: the next solve factorises afresh
                    self.lu = None
                return x
        self.lu = factorise(stiffness)
        self.factorisations += 1
        self.circuit = None
        return self._inverse(fc, problem, rhs)

    def _inverse(self, fc: np.ndarray, problem: _StepProblem, v: np.ndarray) -> np.ndarray:
        """(K_lu + α·F_c·G_c·F_cᵀ)⁻¹·v by Woodbury: the Schur complement on the circuit currents."""
        y = self.lu.solve(v)
        if not len(problem.circuit):
            return y
        if self.circuit != tuple(problem.circuit):
            self.x, self.circuit = self.lu.solve(fc), tuple(problem.circuit)
        schur = np.diag(1.0 / (problem.alpha * problem.conductance)) + fc.T @ self.x
        return y - self.x @ np.linalg.solve(schur, fc.T @ y)


def _newton_direction(model: StepMatrices, problem: _StepProblem, point: _Point, linear: LinearSolver,
                      rtol: float) -> np.ndarray:
    """−J⁻¹∇Φ with J = H + α·M + α·F_c·R_c⁻¹·F_cᵀ, H the exact static Hessian at the point."""
    stiffness = (jacobian(model.fd.system, point.base) + problem.alpha * model.mass).tocsc()
    return -linear.solve(model, problem, stiffness, point.gradient, rtol)


def _line_search(model: StepMatrices, problem: _StepProblem, point: _Point, step: np.ndarray,
                 groups) -> tuple[_Point, bool]:
    """Backtrack until Φ falls (Armijo) or, at round-off, the gradient does."""
    slope = float(point.gradient @ step)
    grad_norm = float(np.linalg.norm(point.gradient))
    noise = 1e-13 * max(point.size, 1e-300)
    a = 1.0
    for _ in range(30):
        trial = _Point(model, problem, point.psi + a * step, groups)
        if trial.objective < point.objective and trial.objective <= point.objective + 1e-4 * a * slope:
            return trial, True
        if abs(trial.objective - point.objective) <= noise and np.linalg.norm(trial.gradient) < 0.9 * grad_norm:
            return trial, True
        a *= 0.5
    return point, False


def _newton(model: StepMatrices, problem: _StepProblem, start: np.ndarray, settings: NewtonSettings,
            groups, linear: LinearSolver) -> tuple[_Point, int]:
    """Minimise Φ from `start`; returns the converged point and the Newton iterations."""
    scale = float(np.linalg.norm(problem.load))
    if scale == 0.0:  # no source and no history: the field is zero
        return _Point(model, problem, np.zeros_like(start), groups), 0
    point = _Point(model, problem, start.copy(), groups)
    for iteration in range(settings.max_iterations + 1):
        residual = float(np.linalg.norm(point.gradient)) / scale
        if residual <= settings.tolerance:
            return point, iteration
        if iteration == settings.max_iterations:
            break
        # inexact Newton: the linear tolerance tightens with the residual
        step = _newton_direction(model, problem, point, linear, min(1e-2, 0.1 * residual))
        point, progressed = _line_search(model, problem, point, step, groups)
        relative = float(np.linalg.norm(step)) / max(float(np.linalg.norm(point.psi)), 1e-300)
        if relative <= settings.step_tolerance or (not progressed and relative <= settings.stall_step_tolerance):
            return point, iteration + 1
    raise MrvalveError(
        f"a transient step did not converge in {settings.max_iterations} Newton iterations (relative residual "
        f"{np.linalg.norm(point.gradient) / scale:.2e}); use smaller steps or raise the iteration limit"
    )


def implicit_step(model: StepMatrices, drives: Sequence[Drive], blocked: np.ndarray, alpha: float,
                   beta: np.ndarray, start: np.ndarray, settings: NewtonSettings, groups, linear: LinearSolver):
    """Solve one step, re-solving while flyback diodes change state.

    Returns (point, currents (A), ψ̇ (Wb/s), blocked diodes, Newton iterations).
    """
    iterations = 0
    for _ in range(DIODE_PASSES):
        problem = _problem(model, drives, blocked, alpha, beta)
        point, its = _newton(model, problem, start, settings, groups, linear)
        iterations += its
        psi_dot = alpha * point.psi + beta
        lam_dot = model.loads.T @ psi_dot
        currents = np.array([d.value if d.kind == "current" else 0.0 for d in drives])
        currents[problem.circuit] = problem.conductance * (problem.emf - lam_dot[problem.circuit])
        now = diode_states(drives, blocked, currents, lam_dot)
        if np.array_equal(now, blocked):
            break
        blocked, start = now, point.psi
    return point, currents, psi_dot, blocked, iterations


def diode_states(drives: Sequence[Drive], blocked: np.ndarray, currents: np.ndarray,
                  lam_dot: np.ndarray) -> np.ndarray:
    """Which diodes block: a conducting one whose current reversed, a blocking one not forward-biased."""
    out = blocked.copy()
    for k, d in enumerate(drives):
        if d.kind == "diode":
            # blocked: the emf −dλ/dt would drive current backwards; conducting: the current reversed
            out[k] = d.polarity * lam_dot[k] >= 0.0 if blocked[k] else d.polarity * currents[k] < 0.0
    return out
