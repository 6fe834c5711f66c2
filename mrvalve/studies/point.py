"""One design point of a sweep or optimisation: config dict → table (cached) → evaluation → flat row.

This is the unit of work the parallel runners distribute: a plain function of
plain data (a config dict and a cache folder), so it pickles to any joblib or
Dask worker. A design that cannot be built (a coil that does not fit, a
negative wall) is returned as an infeasible row with the reason, not raised.

Every evaluation runs with BLAS and OpenMP on one thread (`single_threaded`),
in this process as in joblib's or Dask's workers: the result of a design is
then the same bit for bit wherever it runs. A mistake every point shares (a
wrong ``tables:`` or evaluation setting) is found before a run starts by
`check_shared_settings`.

A config with a ``strut:`` or ``ride:`` section also gets the strut's and the quarter car's
figures (`mrvalve.system.figures.system_columns`: ``strut.lock.blocking_force``,
``ride.<road>.<case>.wb_rms``, …) in its row, computed on the same table; without those
sections the row is the evaluator's alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..base.errors import ConfigError, MrvalveError
from ..base.threads import one_thread
from ..case import Case, case_of
from ..design.model import Design
from ..design.parser import design_from_dict
from ..design.solve import point_solver
from ..evaluation.evaluate import Evaluation, evaluate
from ..evaluation.figures import figure_columns
from ..evaluation.scoring import merged, scored_parts, scored_spec
from ..evaluation.spec import EvalSpec
from ..evaluation.stepstore import StepStore
from ..io.keypath import set_key
from ..system.figures import system_columns
from ..system.ridespec import check_ride
from ..tables.build import build_table
from ..tables.key import table_key
from ..tables.store import cached_table
from ..tables.table import Table

POINT_SOURCE = "<sweep point>"


@dataclass(frozen=True)
class PointResult:
    """The outcome of one design point: its parameters, flat figures, feasibility and score."""

    params: dict[str, Any]
    figures: dict[str, float | None] = field(default_factory=dict)
    feasible: bool = False
    score: float = -math.inf
    error: str | None = None  # why the design could not be built or evaluated
    magnetics_hash: str | None = None
    table_cached: bool = False  # the table came from the cache
    table_built: bool = False  # the table was built (and cached) by this point

    def row(self) -> dict[str, Any]:
        """One flat table row: parameters, figures, feasible, score, error."""
        return {**self.params, **self.figures, "feasible": self.feasible, "score": self.score,
                "error": self.error or ""}


def with_params(raw: dict, params: dict[str, Any]) -> dict:
    """The config with every key path in `params` set."""
    for path, value in params.items():
        raw = set_key(raw, path, value)
    return raw


@contextmanager
def single_threaded() -> Iterator[None]:
    """BLAS and OpenMP on one thread: the same floating-point result in this process and in any worker."""
    with one_thread():
        yield


def tabulate_and_evaluate(case: Case, cache_dir: str | Path | None) -> tuple[Evaluation, bool]:
    """(the evaluation, whether the table came from the cache): the one place a design is tabulated and evaluated."""
    design = case.design
    with single_threaded():
        table, cached = cached_table(design, cache_dir, lambda: build_table(design, point_solver(design), case.axes))
        return _evaluate(case, table), cached


def _evaluate(case: Case, table: Table, spec: EvalSpec | None = None, store: StepStore | None = None) -> Evaluation:
    """`evaluate` of the case on `table`, under `spec` (default the case's own)."""
    return evaluate(case.design, table, case.evaluation if spec is None else spec, case.response, store,
                    case.annulus)


def evaluate_point(raw: dict, params: dict[str, Any], cache_dir: str | Path | None = None,
                   scored: bool = False) -> PointResult:
    """Build, tabulate (or reuse a cached table), evaluate and score one design.

    `raw` is the base config; `params` maps key paths to this point's values.
    Tables are cached under ``cache_dir/tables/<magnetics hash>/``, so points
    that share geometry, coils, materials and current grid are solved once.
    `scored` computes only what the score reads (`evaluation.scoring`): the
    requirements' states and steps on the table nodes they read, no system
    figures. The score is the full evaluation's to the solver's tolerance; the
    figures are those of the requirements only.
    """
    design = build_point(raw, params)
    if isinstance(design, str):
        return PointResult(params=params, error=design)
    try:
        with single_threaded():
            case = case_of(design, system=False if scored else None)
            spec = scored_spec(case.evaluation) if scored else None
            parts = [(None, None)] if spec is None else _scored_parts(case, spec)
            tables = _part_tables(case, cache_dir, parts)
    except MrvalveError as exc:
        return PointResult(params=params, error=str(exc), magnetics_hash=design.magnetics_hash)
    cached = all(c for _, c in tables)
    try:
        with single_threaded():
            evaluation = _evaluation(case, spec, parts, [table for table, _ in tables], cache_dir)
            system = {} if scored else system_columns(design, tables[0][0], case.evaluation, case.system, case.ride,
                                                            annulus=case.annulus)
            figures = {**figure_columns(evaluation), **system}
    except MrvalveError as exc:
        return PointResult(params=params, error=str(exc), magnetics_hash=design.magnetics_hash,
                           table_cached=cached, table_built=not cached)
    return PointResult(
        params=params,
        figures=figures,
        feasible=bool(evaluation.feasible),
        score=float(evaluation.score),
        magnetics_hash=design.magnetics_hash,
        table_cached=cached,
        table_built=not cached,
    )


def _scored_parts(case: Case, spec: EvalSpec) -> list[tuple[EvalSpec, tuple[np.ndarray, ...]]]:
    """(spec, table sub-grid in A) of each share of what the design's score reads (`scoring.scored_parts`)."""
    coils = case.design.geometry.coils
    steady = {c.name: c.supply_voltage / (c.resistance + c.source_resistance) for c in coils if c.supply_voltage}
    parts = scored_parts(spec, tuple(c.name for c in coils), case.axes, steady)
    return [(part.spec, part.axes) for part in parts] or [(None, None)]  # no requirement reads the table: one whole


def _evaluation(case: Case, spec: EvalSpec | None, parts: list, tables: list[Table],
                cache_dir: str | Path | None) -> Evaluation:
    """The design's evaluation: on its one whole table, or merged from its scored parts' tables.

    With a cache folder, coupled step responses are kept in its ``steps/`` (`evaluation.stepstore`).
    """
    if parts[0][0] is None:
        return _evaluate(case, tables[0], store=None if cache_dir is None else StepStore(Path(cache_dir) / "steps"))
    evaluations = [_evaluate(case, table, part) for (part, _), table in zip(parts, tables, strict=True)]
    return merged(case.design, spec, evaluations)


def _part_tables(case: Case, cache_dir: str | Path | None,
                 parts: list[tuple[EvalSpec | None, tuple[np.ndarray, ...] | None]]) -> list[tuple[Table, bool]]:
    """(table, whether it came from the cache) on each part's sub-grid (None: the case's whole grid).

    One discretisation serves every part, and each part's first solve warm-starts from the previous part's
    last solution. A sub-grid's table is cached under its own key (magnetics hash and currents).
    """
    design = case.design
    solve = point_solver(design)
    last: list = [None]

    def warm(currents, previous):
        solution = solve(currents, previous if previous is not None else last[0])
        last[0] = solution
        return solution

    out = []
    for _, axes in parts:
        key = table_key(axes=axes, magnetics=design.magnetics_hash)
        grid = case.axes if axes is None else axes
        out.append(cached_table(design, cache_dir, lambda grid=grid: build_table(design, warm, grid), key))
    return out


def build_point(raw: dict, params: dict[str, Any]) -> Design | str:
    """The design of one point, or why it cannot be built."""
    try:
        return design_from_dict(with_params(raw, params), source=POINT_SOURCE)
    except MrvalveError as exc:
        return str(exc).replace(f"{POINT_SOURCE}: ", "")
    except (TypeError, ValueError) as exc:  # a swept value of the wrong shape, e.g. a mapping for a number
        return f"cannot build the design from {params}: {exc}"


# -- mistakes every point shares ----------------------------------------------------------------
def check_shared_settings(configs: Iterable[dict], varied: Sequence[str], where: Callable[[str], str],
                          every_point: bool = False) -> None:
    """Raise, located in the config file, a mistake that every point of a run would share.

    `configs` are complete point configs, tried in order; the first that builds
    has its table grid (``tables:``) and evaluation settings validated. A
    `ConfigError` there whose key no varied key path touches is the same for
    every point, so it is raised as ``ConfigError(key, message, where(key))``.
    When no config builds, the first one's error is raised the same way if
    `configs` are all the points (`every_point`) or no varied key touches it.
    `varied` are the key paths that differ between points.
    """
    first: ConfigError | None = None
    for raw in configs:
        try:
            design = design_from_dict(raw, source=POINT_SOURCE)
        except ConfigError as exc:
            first = first or exc
            continue
        except (MrvalveError, TypeError, ValueError):
            continue
        try:
            _check_ride(case_of(design))
        except ConfigError as exc:
            if not _touched(exc.key, varied):
                raise ConfigError(exc.key, exc.message, where(exc.key)) from None
        return
    if first is not None and (every_point or not _touched(first.key, varied)):
        raise ConfigError(first.key, f"{first.message} (no design point can be built)", where(first.key))


def _check_ride(case: Case) -> None:
    """Build the ride's roads once (the case has validated its sections)."""
    if case.ride is not None:
        check_ride(case.ride)


def _touched(key: str, varied: Sequence[str]) -> bool:
    """Whether any varied key path is `key`, lies inside it, or contains it."""
    return any(related(key, path) or related(path, key) for path in varied)


def related(key: str, path: str) -> bool:
    """Whether `key` is `path` or one of its ancestors (``coils[0]`` of ``coils[0].turns``)."""
    return path == key or path.startswith(f"{key}.") or path.startswith(f"{key}[")
