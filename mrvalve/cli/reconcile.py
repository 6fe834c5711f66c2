"""`reconcile`: model against rig data, the missing effect named and added."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ..base.errors import MrvalveError
from ..io.outputs import writable_folder, write_or_rescue
from .common import (
    Command,
    app,
    guarded,
    load_design,
    print_json,
)
from .console import status

MAX_STEP_VOLTS = 1000.0  # V: a valve coil is driven at tens of volts; a step above this is likely in mV


@app.command(cls=Command)
def reconcile(
    config: Annotated[Path, typer.Argument(metavar="CONFIG", help="valve config (YAML): the model to reconcile")],
    data: Annotated[list[Path], typer.Argument(metavar="DATA...", help="measured CSV files (ΔP–flow, current "
                                                                       "step, gap field, pressure step; units in "
                                                                       "the column names)")],
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object instead of the report")] = False,
    out: Annotated[Path | None, typer.Option(metavar="FOLDER", help="output folder (default "
                                                                    "results/reconcile/<valve name>)")] = None,
    max_effects: Annotated[int | None, typer.Option(metavar="N", help="name at most this many effects (default: "
                                                                      "the config's reconcile.max_effects, else "
                                                                      "3)")] = None,
    effects: Annotated[str | None, typer.Option(metavar="IDS", help="comma-separated candidate effect ids or "
                                                                    "families (default: all)")] = None,
    plot: Annotated[bool, typer.Option(help="write before/after figures")] = True,
    time_budget: Annotated[float | None, typer.Option(metavar="SECONDS", help="stop the search after this wall "
                                                                              "time with the best verdict so far "
                                                                              "(default: the config's "
                                                                              "reconcile.time_budget_s, else "
                                                                              "none)")] = None,
) -> None:
    """Find where model and measurements disagree, name the missing effect, add it and show the gap shrink."""
    from ..io.files import folder_lock
    from ..reconcile.fit import reconcile_settings, run_reconcile
    from ..reconcile.measured import read_measurements
    from ..reconcile.report import summary

    with guarded("interrupted; the lookup tables built so far are kept in the output folder's tables/"):
        if max_effects is not None and max_effects < 1:
            raise MrvalveError(f"--max-effects: must be a whole number >= 1, got {max_effects}")
        if time_budget is not None and not (time_budget > 0 and time_budget < float("inf")):
            raise MrvalveError(f"--time-budget: must be a finite number of seconds > 0, got {time_budget:g}")
        design = load_design(config)
        folder = writable_folder(out if out is not None else Path("results") / "reconcile" / design.name, "--out")
        measurements = read_measurements(data, [c.name for c in design.geometry.coils])
        _check_step_voltages(measurements)
        candidates = [e.strip() for e in effects.split(",") if e.strip()] if effects else None
        settings = reconcile_settings(design, max_effects, candidates, time_budget)
        with folder_lock(folder, config), status("reconcile", "fitting the baseline") as stage:
            result = run_reconcile(design, measurements, settings, cache_dir=folder, progress=stage)
            info = summary(result)
            if plot and result.stopped:  # the budget is spent: the figures' model runs would overshoot it
                plot = False
                info["notes"].append("no figures: the time budget was spent")
            written = write_or_rescue(folder, lambda f: _reconcile_files(result, info, data, f, plot, cache=folder),
                                      "--out")
    if as_json:
        info["written"] = [str(p) for p in written]
        print_json(info, allow_nan=False)
    else:
        from ..reconcile.report import report_text

        typer.echo(report_text(info))
        typer.echo(f"updated config: {written[0]}\nreport: {written[1]}")
        if plot:
            typer.echo(f"plots: {written[0].parent / 'plots'}")


def _check_step_voltages(measurements) -> None:
    """Refuse a step whose voltage looks like mV typed as V, naming its file and where the voltage came from."""
    for m in measurements:
        for coil, volts in (getattr(m, "voltages", None) or {}).items():
            if abs(volts) > MAX_STEP_VOLTS:
                sidecar = Path(m.path).with_suffix(".yaml")
                source = (f"voltage_V in its sidecar {sidecar}" if sidecar.is_file() else f"its V_{coil} column")
                raise MrvalveError(f"{m.path}: the step's voltage on coil {coil!r} is {volts:g} V, over the "
                                   f"{MAX_STEP_VOLTS:g} V a valve coil is driven at; it looks like mV "
                                   f"({volts / 1e3:g} V?): check {source}")


def _reconcile_files(result, info: dict, data: list[Path], folder: Path, plot: bool, cache: Path) -> list[Path]:
    """Write the reconciled config, the report, its JSON and (optionally) the figures into `folder`.

    `cache` is the folder whose tables/ the run built (the figures reuse them).
    """
    from ..io.files import atomic_write_text
    from ..reconcile.report import reconciled_config, report_text, write_config

    folder.mkdir(parents=True, exist_ok=True)
    written = [write_config(reconciled_config(result, [str(p) for p in data]),
                            folder / f"{result.valve}_reconciled.yaml"),
               atomic_write_text(folder / "report.md", report_text(info)),
               atomic_write_text(folder / "reconcile.json", json.dumps(info, indent=1))]
    if plot:
        from ..plots.reconcile import reconcile_plots

        written += reconcile_plots(result, folder / "plots", cache)
    return written
