"""One magnetostatic solve of a design: the Python entry point behind `mrvalve solve`.

`solve_design` checks the point it solves with `mrvalve.magnetics.operating_point`: an absurd wire
current density or a steel far past its B–H data raises a `MrvalveWarning`, at most once per coil and
per steel material. `point_solver` does the same only when asked (`check=True`): a table's grid reaches
beyond the operating currents on purpose (reverse reach, headroom), so its corner points are not
operating points; the evaluator checks the states it scores instead.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

from .design import Design, with_currents
from .errors import MrvalveError, MrvalveWarning
from .magnetics.operating_point import doubts
from .magnetics.settings import BACKENDS
from .magnetics.solution import FieldSolution


def point_solver(design: Design, backend: str | None = None, check: bool = False):
    """A function (currents in A, previous solution or None) → FieldSolution for `design`.

    `backend` None takes the config's (solver.backend, fe by default). The fe
    and fd models are discretised once and warm-start from the previous
    solution; femm solves each point afresh. With `check`, doubtful points
    warn (module doc).
    """
    solve = _backend_solver(design, backend)
    if not check:
        return solve
    warned: set[str] = set()

    def checked(currents, previous=None) -> FieldSolution:
        solution = solve(currents, previous)
        _warn_doubts(design, solution, warned)
        return solution

    return checked


def _backend_solver(design: Design, backend: str | None):
    """The backend's own (currents, previous) → FieldSolution function, unchecked."""
    backend = backend or design.settings.backend
    if backend not in BACKENDS:
        raise MrvalveError(f"unknown backend {backend!r}; available: {', '.join(BACKENDS)}")
    if backend == "femm":
        from .magnetics.femm import find_femm, solve_femm

        install = find_femm()  # fails here, before any work, when no FEMM is found

        def femm_point(currents, previous=None):
            amps = tuple(float(i) for i in currents)
            return solve_femm(design.geometry, design.materials, amps, grid=design.settings.grid, install=install)

        return femm_point
    if backend == "fd":
        from .magnetics.fd import prepare

        return prepare(design.geometry, design.materials, design.settings).solve
    from .magnetics.fe import prepare_fe

    return prepare_fe(design.geometry, design.materials, design.settings).solve


def _warn_doubts(design: Design, solution: FieldSolution, warned: set[str]) -> None:
    """Warn once per coil / steel material (keys in `warned`, updated) about a doubtful solved point."""
    for key, message in doubts(design.geometry, design.materials, solution).items():
        if key not in warned:
            warned.add(key)
            warnings.warn(f"{design.source}: {message}", MrvalveWarning, stacklevel=3)


def solve_design(
    design: Design, currents: Mapping[str, float] | None = None, backend: str | None = None
) -> FieldSolution:
    """Solve `design` at its operating currents, with per-coil overrides (A)."""
    return point_solver(design, backend, check=True)(with_currents(design, currents or {}), None)
