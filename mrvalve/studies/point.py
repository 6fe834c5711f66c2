"""One design point of a sweep or optimisation: config dict → table (cached) → evaluation → flat row.

This is the unit of work the parallel runners distribute: a plain function of
plain data (a config dict and a cache folder), so it pickles to any joblib or
Dask worker. A design that cannot be built (a coil that does not fit, a
negative wall) is returned as an infeasible row with the reason, not raised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import MrvalveError
from ..evaluation.evaluate import evaluate
from ..evaluation.figures import figure_columns
from ..io.config import design_from_dict
from ..io.keypath import set_key
from ..solve import point_solver
from ..tables.build import build_table
from ..tables.store import cached_table


@dataclass(frozen=True)
class PointResult:
    """The outcome of one design point: its parameters, flat figures, feasibility and score."""

    params: dict[str, Any]
    figures: dict[str, float | None] = field(default_factory=dict)
    feasible: bool = False
    score: float = -math.inf
    error: str | None = None  # why the design could not be built or evaluated
    magnetics_hash: str | None = None
    table_cached: bool = False

    def row(self) -> dict[str, Any]:
        """One flat table row: parameters, figures, feasible, score, error."""
        return {**self.params, **self.figures, "feasible": self.feasible, "score": self.score,
                "error": self.error or ""}


def with_params(raw: dict, params: dict[str, Any]) -> dict:
    """The config with every key path in `params` set."""
    for path, value in params.items():
        raw = set_key(raw, path, value)
    return raw


def evaluate_point(raw: dict, params: dict[str, Any], cache_dir: str | Path | None = None) -> PointResult:
    """Build, tabulate (or reuse a cached table), evaluate and score one design.

    `raw` is the base config; `params` maps key paths to this point's values.
    Tables are cached under ``cache_dir/tables/<magnetics hash>/``, so points
    that share geometry, coils, materials and current grid are solved once.
    """
    try:
        design = design_from_dict(with_params(raw, params), source="<sweep point>")
    except MrvalveError as exc:
        return PointResult(params=params, error=str(exc).replace("<sweep point>: ", ""))
    except (TypeError, ValueError) as exc:  # a swept value of the wrong shape, e.g. a mapping for a number
        return PointResult(params=params, error=f"cannot build the design from {params}: {exc}")
    try:
        table, cached = cached_table(design, cache_dir, lambda: build_table(design, point_solver(design)))
        evaluation = evaluate(design, table)
    except MrvalveError as exc:
        return PointResult(params=params, error=str(exc), magnetics_hash=design.magnetics_hash)
    return PointResult(
        params=params,
        figures=figure_columns(evaluation),
        feasible=bool(evaluation.feasible),
        score=float(evaluation.score),
        magnetics_hash=design.magnetics_hash,
        table_cached=cached,
    )
