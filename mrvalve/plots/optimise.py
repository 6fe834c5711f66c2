"""Figures of an optimisation run: convergence.png and, for several objectives, pareto.png.

`mrvalve optimise` draws them after `run_optimisation` returns, into the
run's folder. Scores are relative margins; objectives are in config units.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from ..evaluation.figures import parse_column
from ..studies.optimise.result import METHOD_NAMES, OptimisationResult
from .figure import finish_figure, pyplot


def write_optimisation_figures(result: OptimisationResult, out_dir: str | Path) -> OptimisationResult:
    """Draw convergence.png (and pareto.png for several objectives) into `out_dir`.

    Returns the result with the figures' paths added to `files`.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {"convergence": convergence_plot(result, out / "convergence.png")}
    if len(result.objectives) > 1:
        files["pareto"] = pareto_plot(result, out / "pareto.png")
    return dataclasses.replace(result, files={**result.files, **{k: str(v) for k, v in files.items()}})


def convergence_plot(result: OptimisationResult, path: str | Path) -> Path:
    """Each evaluation's score (feasible / infeasible) and the best score so far, against evaluations."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for feasible, colour, label in ((True, "tab:green", "feasible"), (False, "0.6", "infeasible")):
        pts = [(k, max(r.score, -1.0)) for k, r in enumerate(result.evaluations, 1)
               if r.error is None and math.isfinite(r.score) and r.feasible == feasible]
        if pts:
            ax.scatter(*zip(*pts, strict=True), s=10, color=colour, label=label)
    best = [(k, s) for k, s in result.history if math.isfinite(s)]
    if best:
        ax.step(*zip(*best, strict=True), where="post", color="tab:blue", label="best so far")
    ax.axhline(0.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("score (smallest margin; ≤ −1 at −1)")
    ax.set_title(f"{METHOD_NAMES[result.method]}, {result.coils} coil(s): "
                 f"{'feasible' if result.feasible else 'infeasible'}")
    ax.legend(loc="lower right")
    return finish_figure(plt, fig, (), path)


def pareto_plot(result: OptimisationResult, path: str | Path) -> Path:
    """The first two objectives (config units) of every feasible evaluation, with the Pareto set marked."""
    plt = pyplot()
    a, b = result.objectives[:2]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    pts = [(r.figures.get(a.column, r.score), r.figures.get(b.column, r.score)) for r in result.evaluations
           if r.feasible and r.error is None]
    pts = [(x, y) for x, y in pts if x is not None and y is not None]
    if pts:
        ax.scatter(*zip(*pts, strict=True), s=10, color="0.6", label="feasible designs")
    front = sorted((m.objectives[a.column], m.objectives[b.column]) for m in result.pareto)
    if front:
        ax.plot(*zip(*front, strict=True), "o-", color="tab:red", label="Pareto set")
    ax.set_xlabel(f"{parse_column(a.column).label} ({a.sense})")
    ax.set_ylabel(f"{parse_column(b.column).label} ({b.sense})")
    ax.legend()
    return finish_figure(plt, fig, (), path)  # no grid, as these figures always were
