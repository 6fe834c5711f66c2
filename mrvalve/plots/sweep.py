"""The trade-off plot of a sweep: two figures of every design, a third as colour, the Pareto front joined.

The default is the dual-coil valve's dilemma: how fast the small coil
responds (x, lower is better) against how hard all coils block (y, higher is
better), coloured by the off-state pressure drop at the largest flow.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..base.errors import MrvalveError
from ..evaluation.figures import is_figure, parse_column
from ..studies.sweep import SweepResult, pareto_front
from .figure import finish_figure, pyplot

DEFAULT_X = "step_small.current_t95_ms"
DEFAULT_Y = "all.blocking_dp_bar"
DEFAULT_COLOR = "off.dp_max_flow_bar"
_MAX_LABELS = 12  # front points labelled with their parameters


def sweep_plot(
    result_or_df: SweepResult | pd.DataFrame,
    path: str | Path,
    x: str = DEFAULT_X,
    y: str = DEFAULT_Y,
    color: str | None = DEFAULT_COLOR,
    senses: tuple[str, str] = ("min", "max"),
    among: str = "feasible",
    parameters: list[str] | None = None,
) -> Path:
    """Draw column `y` against column `x` for every evaluated design and write a PNG to `path`.

    Feasible designs are coloured by `color`, infeasible ones grey; designs
    that could not be built have no figures and are only counted. The Pareto
    front of (x, y) with `senses` (each "min" or "max"; see `sweep.pareto_front`
    for `among`) is circled and joined, and its points are labelled with the
    values of `parameters` (by default the sweep's parameters that vary).
    """
    df, params = _frame(result_or_df, parameters)
    _check_columns(df, [x, y] + ([color] if color else []))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9.5, 6.5))
    shown = df[np.isfinite(df[x].to_numpy(float)) & np.isfinite(df[y].to_numpy(float))]
    _scatter(fig, ax, shown, x, y, color)
    front, note = _front(df, x, y, senses, among)
    if len(front):
        ax.plot(front[x], front[y], "-", color="tab:red", linewidth=1.4, zorder=3)
        ax.scatter(front[x], front[y], s=120, facecolors="none", edgecolors="tab:red", linewidths=1.6,
                   zorder=4, label=f"Pareto front{note} ({len(front)})")
        if len(front) <= _MAX_LABELS:
            _label_points(ax, front, x, y, _varying(df, params))
    failed = int((df["error"] != "").sum())
    ax.set_title(f"{len(df)} designs: {int(shown['feasible'].sum())} feasible, "
                 f"{int((~shown['feasible']).sum())} infeasible (grey), {failed} not buildable (not shown)")
    ax.set_xlabel(axis_label(x))
    ax.set_ylabel(axis_label(y))
    arrows = {"min": ("←", "↓"), "max": ("→", "↑")}
    ax.text(0.99, 0.01, f"better: {arrows[senses[0]][0]} {arrows[senses[1]][1]}", transform=ax.transAxes,
            ha="right", va="bottom", fontsize=9, color="0.35")
    ax.margins(0.08)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=9)
    return finish_figure(plt, fig, (), path)


def _frame(result_or_df, parameters):
    if isinstance(result_or_df, SweepResult):
        return result_or_df.rows, list(parameters or result_or_df.parameters)
    if isinstance(result_or_df, pd.DataFrame):
        return result_or_df, list(parameters or [])
    raise MrvalveError(f"sweep_plot needs a SweepResult or a DataFrame, got {type(result_or_df).__name__}")


def _check_columns(df: pd.DataFrame, columns: list[str]) -> None:
    for name in ("feasible", "error", *columns):
        if name not in df.columns:
            figures = [c for c in df.columns if is_figure(c)]
            raise MrvalveError(f"the sweep table has no column {name!r}; figures: {', '.join(figures[:30])}")


def _scatter(fig, ax, shown: pd.DataFrame, x: str, y: str, color: str | None) -> None:
    bad, good = shown[~shown["feasible"]], shown[shown["feasible"]]
    ax.scatter(bad[x], bad[y], s=22, color="0.72", zorder=1, label=f"infeasible ({len(bad)})")
    if color is None or good.empty:
        ax.scatter(good[x], good[y], s=36, color="tab:blue", edgecolors="k", linewidths=0.3, zorder=2,
                   label=f"feasible ({len(good)})")
        return
    points = ax.scatter(good[x], good[y], c=good[color], cmap="viridis", s=36, edgecolors="k", linewidths=0.3,
                        zorder=2, label=f"feasible ({len(good)})")
    fig.colorbar(points, ax=ax, label=axis_label(color))


def _front(df: pd.DataFrame, x: str, y: str, senses: tuple[str, str], among: str) -> tuple[pd.DataFrame, str]:
    """The front's rows sorted by x; of all buildable designs when none is feasible (the note says so)."""
    mask = pareto_front(df, {x: senses[0], y: senses[1]}, among)
    note = ""
    if not mask.any() and among == "feasible":
        mask, note = pareto_front(df, {x: senses[0], y: senses[1]}, "buildable"), " of infeasible designs"
    return df[mask].sort_values(x, kind="mergesort"), note


def _varying(df: pd.DataFrame, params: list[str]) -> list[str]:
    return [p for p in params if p in df.columns and df[p].nunique(dropna=False) > 1]


def _label_points(ax, front: pd.DataFrame, x: str, y: str, params: list[str]) -> None:
    """Each front point's parameter values (or its id when the parameters are not known)."""
    short = {p: re.split(r"\.", p)[-1] for p in params}
    if len(set(short.values())) < len(short):
        short = {p: p for p in params}
    middle = 0.5 * (front[x].min() + front[x].max())
    for _, row in front.iterrows():
        text = ", ".join(f"{short[p]} {_fmt(row[p])}" for p in params) if params else str(row["id"])
        right = len(front) > 1 and row[x] > middle  # labels point inwards, away from the frame
        ax.annotate(text, (row[x], row[y]), xytext=(-7 if right else 7, 6), textcoords="offset points",
                    ha="right" if right else "left", fontsize=7.5, color="tab:red")


def _fmt(value) -> str:
    return f"{value:.4g}" if isinstance(value, float | np.floating) else str(value)


def axis_label(column: str) -> str:
    """A readable axis label for a sweep column (``all.blocking_dp_bar`` → ``all coils on: blocking ΔP (bar)``)."""
    return parse_column(column).label
