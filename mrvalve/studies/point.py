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
from ..evaluation.report import evaluation_summary
from ..io.config import design_from_dict
from ..io.keypath import set_key
from ..solve import point_solver
from ..tables.table import build_table, load_table, save_table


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
        table, cached = _table(design, cache_dir)
        data = evaluation_summary(evaluate(design, table))
    except MrvalveError as exc:
        return PointResult(params=params, error=str(exc), magnetics_hash=design.magnetics_hash)
    return PointResult(
        params=params,
        figures=flatten_figures(data),
        feasible=bool(data["feasible"]),
        score=float(data["score"]),
        magnetics_hash=design.magnetics_hash,
        table_cached=cached,
    )


def _table(design, cache_dir):
    if cache_dir is None:
        return build_table(design, point_solver(design)), False
    folder = Path(cache_dir) / "tables" / design.magnetics_hash[:20]
    if (folder / "table.json").exists():
        return load_table(folder), True
    table = build_table(design, point_solver(design))
    save_table(table, folder)
    return table, False


def flatten_figures(data: dict[str, Any]) -> dict[str, float | None]:
    """The evaluator's scalar figures as flat columns (config units: bar, kA/m, W, ms, L/s)."""
    out: dict[str, float | None] = {}
    for name, s in data["states"].items():
        out[f"{name}.gap_H_kApm"] = s["gap_H_active_kApm"]
        out[f"{name}.blocking_dp_bar"] = s["blocking_dp_bar"]
        out[f"{name}.dp_max_flow_bar"] = s["dp_bar"][-1]
        out[f"{name}.power_W"] = s["power_W"]
        out[f"{name}.field_saturation_flow_lps"] = s["field_saturation_flow_lps"]
    for name, r in data["responses"].items():
        for key, value in r.items():
            if key != "voltages_V":
                out[f"step_{name}.{key}"] = value
    for k, r in enumerate(data["requirements"]):
        out[f"req{k}.{r['kind']}.value"] = r["value"]
        out[f"req{k}.{r['kind']}.margin"] = r["margin"]
    out["gap_mm"] = data["annulus"]["gap_mm"]
    return out
