"""One magnetostatic solve of a design: the Python entry point behind `mrvalve solve`."""

from __future__ import annotations

from collections.abc import Mapping

from .design import Design, with_currents
from .errors import MrvalveError
from .magnetics.fd import prepare
from .magnetics.solution import FieldSolution

BACKENDS = ("fd", "femm")


def point_solver(design: Design, backend: str = "fd"):
    """A function (currents in A, previous solution or None) → FieldSolution for `design`.

    The fd model is discretised once and warm-starts from the previous
    solution; other backends solve each point afresh.
    """
    if backend not in BACKENDS:
        raise MrvalveError(f"unknown backend {backend!r}; available: {', '.join(BACKENDS)}")
    if backend == "femm":
        from .magnetics.femm import find_femm, solve_femm

        install = find_femm()  # fails here, before any work, when no FEMM is found

        def femm_point(currents, previous=None):
            amps = tuple(float(i) for i in currents)
            return solve_femm(design.geometry, design.materials, amps, grid=design.settings.grid, install=install)

        return femm_point
    return prepare(design.geometry, design.materials, design.settings).solve


def solve_design(
    design: Design, currents: Mapping[str, float] | None = None, backend: str = "fd"
) -> FieldSolution:
    """Solve `design` at its operating currents, with per-coil overrides (A)."""
    return point_solver(design, backend)(with_currents(design, currents or {}), None)
