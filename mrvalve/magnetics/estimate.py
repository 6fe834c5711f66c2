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

from dataclasses import dataclass

import numpy as np

from .fd import WarmStart
from .fe import FeModel, model_on_mesh
from .mesh import split_uniformly
from .p2 import shape_values
from .solution import FieldSolution

ASSUMED_ORDER = 2.0
_RICHARDSON = 2.0**ASSUMED_ORDER / (2.0**ASSUMED_ORDER - 1.0)


@dataclass(frozen=True)
class DiscretisationError:
    """Estimated relative discretisation errors (answer − converged, as fractions of the answer).

    `probe_mean[k]` for probe k's mean |H|, `segments[k][j]` for its j-th active
    segment, `flux_linkage[c]` for coil c. Zero where the figure itself is zero.
    """

    probe_mean: tuple[float, ...]
    segments: tuple[tuple[float, ...], ...]
    flux_linkage: tuple[float, ...]

    @property
    def worst(self) -> float:
        """The largest relative error of any figure (magnitude)."""
        values = [*self.probe_mean, *(v for seg in self.segments for v in seg), *self.flux_linkage]
        return max((abs(v) for v in values), default=0.0)


def refined_model(model: FeModel) -> FeModel:
    """The model on the mesh split uniformly into four."""
    return model_on_mesh(model.geometry, dict(zip((m.name for m in model.materials), model.materials, strict=True)),
                         split_uniformly(model.mesh), model.newton)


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
    fine_solution = fine.solve(solution.currents, _carrier(solution, warm))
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


def _carrier(solution: FieldSolution, warm: WarmStart) -> FieldSolution:
    from dataclasses import replace

    return replace(solution, state=warm)
