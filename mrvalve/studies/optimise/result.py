"""The outcome of an optimisation run, and the pure functions that summarise its evaluations.

Figures are in config units: mm, ms, kA/m, bar, W. The score is the smallest
relative requirement margin (+0.05 = 5 % headroom).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from ...evaluation.figures import parse_column, requirement_column, requirement_margins
from ..point import PointResult
from .spec import Constraint, Objective

CONVERGED_WITHIN = 0.01  # margin: "converged" once the best score is this close to the final best
METHOD_NAMES = {"differential_evolution": "differential evolution (scipy)", "nsga2": "NSGA-II (pymoo)"}


@dataclass(frozen=True)
class ParetoMember:
    """A feasible design no other feasible design beats in every objective."""

    evaluation: int  # 1-based index into the history
    params: dict[str, Any]
    objectives: dict[str, float]  # column → value (config units)
    result: PointResult


@dataclass(frozen=True)
class OptimisationResult:
    """The outcome of `run_optimisation` (all figures in config units: mm, ms, kA/m, bar, W)."""

    config: str
    coils: int
    method: str  # differential_evolution | nsga2
    seed: int
    budget: int
    best_params: dict[str, Any]
    best: PointResult  # with every figure (a scored search's best is evaluated in full again)
    feasible: bool
    binding: str | None  # the requirement with the smallest margin at the best design
    binding_margin: float | None
    requirements: tuple[dict[str, Any], ...]  # the best design's requirements table
    history: tuple[tuple[int, float], ...]  # (evaluation, best score so far)
    evaluations: tuple[PointResult, ...]  # every evaluation, in order
    objectives: tuple[Objective, ...]  # as optimised (columns renamed for the coil count)
    pareto: tuple[ParetoMember, ...]  # multi-objective runs only
    n_evaluations: int
    wall_time: float  # s
    converged_at: int | None  # first evaluation whose best-so-far score is within 0.01 of the final best
    first_feasible_at: int | None
    out_dir: str
    files: dict[str, str] = field(default_factory=dict)  # name → path of each file written
    scored: bool = False  # the search evaluated designs on what the score reads (`point.evaluate_point`)
    search_score: float | None = None  # the best design's score as the search saw it (= best.score unless scored)


def with_constraints(result: PointResult, constraints: Sequence[Constraint]) -> PointResult:
    """`result` with the constraints as further requirements: ``req<k>.constraint.value``/``.margin``
    columns after the evaluator's, the score the smallest of all margins, feasible only if all are met."""
    if not constraints or result.error is not None:
        return result
    previous = requirement_margins(result.figures)
    first = 1 + max((k for k, _ in previous), default=-1)
    figures = dict(result.figures)
    margins = []
    for j, c in enumerate(constraints):
        value = result.figures.get(c.column)
        margins.append(c.margin(value))
        figures[requirement_column(first + j, "constraint", "value")] = value
        figures[requirement_column(first + j, "constraint", "margin")] = margins[-1]
    score = min([result.score, *margins]) if previous else min(margins)
    return replace(result, figures=figures, score=float(score),
                   feasible=bool(result.feasible and all(m >= 0 for m in margins)))


def constraint_rows(result: PointResult, constraints: Sequence[Constraint]) -> list[dict[str, Any]]:
    """The constraints of a design as requirement-table rows (kind, key, description, value, bound, unit, …)."""
    rows = []
    for c in constraints:
        value = result.figures.get(c.column)
        margin = c.margin(value)
        rows.append({"kind": "constraint", "key": c.key, "description": c.description,
                     "value": math.nan if value is None else float(value), "bound": c.bound,
                     "unit": parse_column(c.column).unit, "margin": margin, "passed": bool(margin >= 0)})
    return rows


def objective_values(result: PointResult, objectives: Sequence[Objective]) -> list[float] | None:
    """The objective columns of one design (config units), or None when it was not evaluated."""
    if result.error is not None:
        return None
    out = []
    for obj in objectives:
        value = result.score if obj.column == "score" else result.figures.get(obj.column)
        if value is None or not math.isfinite(value):
            return None
        out.append(float(value))
    return out


def best_so_far(results: Sequence[PointResult]) -> tuple[tuple[int, float], ...]:
    """(evaluation, highest score up to it) for every evaluation (unbuildable designs count as −inf)."""
    best, out = -math.inf, []
    for k, r in enumerate(results, start=1):
        if r.error is None and not math.isnan(r.score):
            best = max(best, r.score)
        out.append((k, best))
    return tuple(out)


def pareto_set(results: Sequence[PointResult], objectives: Sequence[Objective]) -> tuple[ParetoMember, ...]:
    """The feasible, mutually non-dominated evaluations (the first of identical designs)."""
    candidates, seen = [], set()
    for k, r in enumerate(results, start=1):
        values = objective_values(r, objectives) if r.feasible else None
        key = json.dumps(r.params, sort_keys=True, default=str)
        if values is None or key in seen:
            continue
        seen.add(key)
        candidates.append((k, r, [v if o.sense == "min" else -v for v, o in zip(values, objectives, strict=True)]))
    out = []
    for k, r, f in candidates:
        if not any(dominates(g, f) for _, _, g in candidates):
            shown = {o.column: (v if o.sense == "min" else -v) for o, v in zip(objectives, f, strict=True)}
            out.append(ParetoMember(k, r.params, shown, r))
    return tuple(out)


def dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    """Whether objective vector `a` dominates `b` (all minimised): no worse anywhere, better somewhere."""
    return all(x <= y for x, y in zip(a, b, strict=True)) and any(x < y for x, y in zip(a, b, strict=True))


def converged(history: Sequence[tuple[int, float]]) -> int | None:
    """The first evaluation whose best score so far is within `CONVERGED_WITHIN` of the final best (None if none)."""
    final = history[-1][1] if history else -math.inf
    if not math.isfinite(final):
        return None
    return next(k for k, best in history if best >= final - CONVERGED_WITHIN)
