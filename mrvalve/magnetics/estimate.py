"""Discretisation error of a P2 solution, estimated on the nested mesh of half the element size.

The solution is solved again on its mesh split uniformly into four
(`mesh.split_uniformly`), warm-started from its own field, which the finer P2
space holds exactly. For a figure Q converging as h^p, Richardson's estimate
of the coarse answer's error is (Q_h − Q_h/2)·2^p/(2^p − 1). `ASSUMED_ORDER`
is p = 2, the order the convergence study observes for the gap means and λ
(tests/magnetics/test_fe_convergence.py); if the true order lies between 1.3
and 4 the estimate is within a factor 1.4 of the error.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .fd import WarmStart
from .fe import FeModel, model_on_mesh
from .mesh import split_uniformly
from .p2 import shape_values
from .solution import DiscretisationError, FieldSolution

ASSUMED_ORDER = 2.0
_RICHARDSON = 2.0**ASSUMED_ORDER / (2.0**ASSUMED_ORDER - 1.0)


def refined_model(model: FeModel) -> FeModel:
    """The model on the mesh split uniformly into four."""
    return model_on_mesh(model.geometry, _materials(model), split_uniformly(model.mesh), model.newton)


def prolong(coarse: FeModel, fine: FeModel, a_coarse: np.ndarray) -> np.ndarray:
    """Free-node A of `fine` (split from `coarse`) that is the coarse P2 field exactly."""
    parent = np.arange(len(fine.mesh.triangles)) // 4
    child = np.arange(len(fine.mesh.triangles)) % 4
    corner_bary = np.array([[[1, 0, 0], [.5, .5, 0], [.5, 0, .5]], [[.5, .5, 0], [0, 1, 0], [0, .5, .5]],
                            [[.5, 0, .5], [0, .5, .5], [0, 0, 1]], [[.5, .5, 0], [0, .5, .5], [.5, 0, .5]]])
    kids = corner_bary[child]  # (nf, 3, 3): each child corner in its parent's barycentrics
    mids = 0.5 * (kids[:, [0, 1, 2]] + kids[:, [1, 2, 0]])  # child edge midpoints 01, 12, 20
    values = np.einsum("fmi,fi->fm", shape_values(mids), a_coarse[coarse.system.p2.elements[parent]])
    full = np.zeros(len(fine.system.p2.nodes))
    full[: len(fine.mesh.vertices)] = a_coarse  # fine vertices are the coarse P2 nodes
    full[fine.system.p2.elements[:, 3:]] = values
    return full[fine.system.free]


def estimate_error(model: FeModel, solution: FieldSolution, fine: FeModel | None = None
                   ) -> tuple[DiscretisationError, FieldSolution]:
    """(the estimated errors of `solution`, the solution on the refined mesh) — the refined model may be given."""
    fine = fine or refined_model(model)
    a = model.system.expand(solution.state.psi_free)
    start = prolong(model, fine, a)
    warm = WarmStart(start, None)
    fine_solution = fine.solve(solution.currents, replace(solution, state=warm))
    return compare(solution, fine_solution), fine_solution


def compare(coarse: FieldSolution, fine: FieldSolution) -> DiscretisationError:
    """Richardson's estimates of `coarse`'s relative errors from the same figures on the nested finer mesh."""
    probe, segments = [], []
    for pc, pf in zip(coarse.probes, fine.probes, strict=True):
        probe.append(_relative(pc.mean_h, pf.mean_h))
        segments.append(tuple(_relative(sc.mean_h, sf.mean_h) for sc, sf in zip(pc.segments, pf.segments,
                                                                               strict=True)))
    lam = tuple(_relative(c, f) for c, f in zip(coarse.flux_linkage, fine.flux_linkage, strict=True))
    return DiscretisationError(tuple(probe), tuple(segments), lam)


def _relative(coarse: float, fine: float) -> float:
    return 0.0 if coarse == 0.0 else float(_RICHARDSON * (coarse - fine) / coarse)


def indicators(coarse: FeModel, fine: FeModel, a_coarse: np.ndarray, a_fine: np.ndarray, nu: np.ndarray
               ) -> np.ndarray:
    """Per coarse triangle, ∫ν|B_h/2 − B_h|² dV over its four children (J), from full nodal A of both.

    `nu` is the fine solution's reluctivity at its quadrature points (nt_fine, nq).
    """
    fine_sys = fine.system
    prolonged = fine_sys.expand(prolong(coarse, fine, a_coarse))[fine_sys.p2.elements]
    diff = a_fine[fine_sys.p2.elements] - prolonged
    db = np.matmul(fine_sys.D, diff[:, None, :, None])[..., 0]
    eta = np.sum(fine_sys.weight * nu * np.einsum("eqk,eqk->eq", db, db), axis=1)
    return eta.reshape(-1, 4).sum(axis=1)


def adapt(model: FeModel, currents, tolerance: float, max_rounds: int = 6, fraction: float = 0.5
          ) -> tuple[FeModel, FieldSolution]:
    """Refine `model`'s mesh where the estimator points until every estimated error is below `tolerance`.

    Each round solves at `currents` (A), estimates on the nested finer mesh,
    and halves the element size on the triangles that carry `fraction` of the
    indicated error energy (Dörfler marking). Returns the last model and its
    solution, which carries its estimate.
    """
    from .mesh import refine_where

    solution = model.solve(currents)
    for _ in range(max_rounds + 1):
        fine = refined_model(model)
        error, fine_solution = estimate_error(model, solution, fine)
        solution = _with_error(solution, error)
        if error.worst <= tolerance:
            break
        nu = _reluctivity(fine, fine_solution)
        eta = indicators(model, fine, model.system.expand(solution.state.psi_free),
                         fine.system.expand(fine_solution.state.psi_free), nu)
        order = np.argsort(eta)[::-1]
        marked = order[: int(np.searchsorted(np.cumsum(eta[order]), fraction * eta.sum())) + 1]
        area = model.mesh.areas
        max_area = np.full(len(area), np.inf)
        max_area[marked] = area[marked] / 4.0
        mesh = refine_where(model.mesh, np.where(np.isinf(max_area), 2.0 * area.max(), max_area), _MIN_ANGLE)
        model = model_on_mesh(model.geometry, _materials(model), mesh, model.newton)
        solution = model.solve(currents)
    return model, solution


_MIN_ANGLE = 28.0


def _materials(model: FeModel) -> dict:
    return dict(zip((m.name for m in model.materials), model.materials, strict=True))


def _reluctivity(model: FeModel, solution: FieldSolution) -> np.ndarray:
    from .fe import FeEnergy

    state = FeEnergy(model).state(solution.state.psi_free, np.zeros(len(model.system.free)))
    return state.nu


def _with_error(solution: FieldSolution, error: DiscretisationError) -> FieldSolution:
    return replace(solution, error=error)


def nested_solutions(model: FeModel, currents, levels: int = 2) -> list[FieldSolution]:
    """Solutions on `model`'s mesh and on `levels` nested refinements of it (each split into four),
    each warm-started from the coarser field: the series of a convergence study."""
    solution = model.solve(currents)
    out = [solution]
    for _ in range(levels):
        fine = refined_model(model)
        start = prolong(model, fine, model.system.expand(solution.state.psi_free))
        solution = fine.solve(currents, replace(solution, state=WarmStart(start, None)))
        out.append(solution)
        model = fine
    return out
