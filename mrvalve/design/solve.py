"""One magnetostatic solve of a design: the Python entry point behind `mrvalve solve`.

`solve_design` checks the point it solves with `mrvalve.magnetics.operating_point`: an absurd wire
current density or a steel far past its B–H data raises a `MrvalveWarning`, at most once per coil and
per steel material. `point_solver` does the same only when asked (`check=True`): a table's grid reaches
beyond the operating currents on purpose (reverse reach, headroom), so its corner points are not
operating points; the evaluator checks the states it scores instead.

The fe backend's model is meshed once per design (`fe_model`); with `solver.tolerance` set, the mesh is
first refined where the error estimator points until every estimated error at the operating currents
is below it. `solve_design(..., estimate=True)` and `estimate_at` attach the estimated discretisation
error of each probe mean and flux linkage (`magnetics.estimate`).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

from ..base.errors import ConfigError, MrvalveError, MrvalveWarning
from ..magnetics.operating_point import doubts
from ..magnetics.settings import BACKENDS
from ..magnetics.solution import DiscretisationError, FieldSolution
from .model import Design, with_currents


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
        from ..magnetics.femm import find_femm, solve_femm

        install = find_femm()  # fails here, before any work, when no FEMM is found

        def femm_point(currents, previous=None):
            amps = tuple(float(i) for i in currents)
            return solve_femm(design.geometry, design.materials, amps, grid=design.settings.grid, install=install)

        return femm_point
    with _sized(design):
        if backend == "fd":
            from ..magnetics.fd import prepare

            return prepare(design.geometry, design.materials, design.settings).solve
        return fe_model(design).solve


SIZE_LIMITS = ("solver.max_elements", "solver.max_cells")


@contextmanager
def _sized(design: Design) -> Iterator[None]:
    """A mesh or grid refused for its size, located in the config: at the limit's key when the config sets
    it, else at the geometry's largest dimension (a slip such as 2701 mm for 2.701 is the usual cause)."""
    try:
        yield
    except ConfigError as exc:
        if exc.key not in SIZE_LIMITS or exc.where:
            raise
        from .parser import oversize_key

        raise _at(design, *oversize_key(design, exc.key, exc.message)) from None


def _at(design: Design, key: str, message: str) -> ConfigError:
    """ConfigError at `key`, with its file:line when the design's source is a readable config file."""
    from ..io.yamlsource import load_yaml

    where = design.source
    try:
        if Path(design.source).is_file():
            where = load_yaml(design.source).source.where(key)
    except ConfigError:
        pass
    return ConfigError(key, message, where)


def fe_model(design: Design):
    """The design's `FeModel`: its default mesh, or one refined to `solver.tolerance` at the operating currents."""
    from ..magnetics.estimate import adapt
    from ..magnetics.fe import prepare_fe

    with _sized(design):
        model = prepare_fe(design.geometry, design.materials, design.settings)
    if design.settings.tolerance is None:
        return model
    currents = [c.operating_current if c.operating_current is not None else 1.0 for c in design.geometry.coils]
    return adapt(model, currents, design.settings.tolerance)[0]


def estimate_at(design: Design, currents) -> DiscretisationError:
    """The fe backend's estimated discretisation error at `currents` (A, coil order), whatever the config's backend."""
    from ..magnetics.estimate import estimate_error

    model = fe_model(design)
    return estimate_error(model, model.solve(currents))[0]


def _warn_doubts(design: Design, solution: FieldSolution, warned: set[str]) -> None:
    """Warn once per coil / steel material (keys in `warned`, updated) about a doubtful solved point."""
    for key, message in doubts(design.geometry, design.materials, solution).items():
        if key not in warned:
            warned.add(key)
            warnings.warn(f"{design.source}: {message}", MrvalveWarning, stacklevel=3)


def solve_design(
    design: Design, currents: Mapping[str, float] | None = None, backend: str | None = None,
    estimate: bool = False,
) -> FieldSolution:
    """Solve `design` at its operating currents, with per-coil overrides (A).

    With `estimate` (fe backend), the solution carries its estimated discretisation error
    (one more solve on the nested mesh of half the element size, about 5-10x the solve's time).
    """
    amps = with_currents(design, currents or {})
    if (backend or design.settings.backend) != "fe" or not estimate:
        return point_solver(design, backend, check=True)(amps, None)
    from ..magnetics.estimate import estimate_error

    model = fe_model(design)
    solution = model.solve(amps)
    _warn_doubts(design, solution, set())
    error, _fine = estimate_error(model, solution)
    return replace(solution, error=error)
