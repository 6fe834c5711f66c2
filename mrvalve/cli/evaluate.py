"""`evaluate` (ΔP, blocking, responses and the requirements) and `transient` (eddy-current steps)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ..base.errors import MrvalveError
from ..io.outputs import writable_file, writable_folder, write_or_rescue
from .common import (
    CONFIG,
    JSON,
    Command,
    app,
    figure,
    guarded,
    load_design,
    note,
    parse_pairs,
    print_json,
    table_for,
)


@app.command(cls=Command)
def transient(
    config: Annotated[Path, CONFIG],
    step: Annotated[list[str], typer.Option("--step", metavar="COIL=VOLTS", help="a coil switched on at t = 0; "
                                                                                "repeatable")],
    duration: Annotated[float, typer.Option(metavar="SECONDS", help="length of the run (s)")] = 0.5,
    steps: Annotated[int, typer.Option(metavar="N", help="time steps (geometric, from 1 µs)")] = 120,
    switch_off: Annotated[bool, typer.Option("--switch-off", help="then switch off through the flyback "
                                                                   "diodes for as long again")] = False,
    as_json: Annotated[bool, JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FILE", help="current, gap |H| and field ΔP against time "
                                                                   "(.png unless another extension is given)")] = None,
    csv: Annotated[Path | None, typer.Option(metavar="FILE", help="the time series as CSV")] = None,
) -> None:
    """Voltage-driven coils with eddy currents in the solid steel (implicit BDF2 time stepping)."""
    from ..evaluation.report import transient_summary, transient_text
    from ..evaluation.spec import response_spec
    from ..evaluation.transient import simulate_step, steel_conductivity
    from ..io.csvtable import write_csv_table
    from ..magnetics.transient import SwitchOff
    from ..plots.transient import plot_transient

    with guarded():
        plot = figure(plot, "--plot")
        csv = None if csv is None else writable_file(csv, "--csv")
        design = load_design(config)
        voltages = parse_pairs(step, "--step", "COIL=VOLTS, e.g. --step small=12")
        for name, volts in voltages.items():
            if not math.isfinite(volts):
                raise MrvalveError(f"--step {name}={volts:g}: the voltage must be a finite number of volts")
        if not (math.isfinite(duration) and duration > 0):
            raise MrvalveError(f"--duration: must be a finite number of seconds > 0, got {duration:g}")
        off = SwitchOff(mode="diode") if switch_off else None
        overrides = steel_conductivity(design, response_spec(design).steel_conductivity)
        result = simulate_step(design, voltages, duration, steps=steps, switch_off=off, conductivity=overrides)
        data = transient_summary(result, voltages)
        if as_json:
            print_json(data)
        else:
            typer.echo(transient_text(result, data, duration))
        if csv is not None:
            written = write_or_rescue(csv, lambda p: write_csv_table(p, *result.table()), "--csv")
            note(f"time series written to {written}", as_json)
        if plot is not None:
            note(f"plot written to {write_or_rescue(plot, lambda p: plot_transient(result, p), '--plot')}", as_json)


@app.command(cls=Command)
def evaluate(
    config: Annotated[Path, CONFIG],
    table: Annotated[Path | None, typer.Option(metavar="FOLDER", help="lookup table folder (default: "
                                                                      "results/<valve name>, built when absent "
                                                                      "or stale)")] = None,
    foreign_table: Annotated[bool, typer.Option("--foreign-table", help="use --table even though it was built "
                                                                        "from another geometry, coils or "
                                                                        "materials")] = False,
    as_json: Annotated[bool, JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FOLDER", help="folder for ΔP–Q, step-response and τy–H "
                                                                     "plots")] = None,
    response: Annotated[str | None, typer.Option(metavar="MODEL", help="step response: lumped (λ(i) from the "
                                                                       "table) or transient (eddy currents in "
                                                                       "the steel); default: the config's "
                                                                       "response.model")] = None,
) -> None:
    """Pressure drop, blocking, dynamic range and switching response, scored against the requirements."""
    from ..case import load_case
    from ..evaluation.evaluate import evaluate as run_evaluation
    from ..evaluation.report import evaluation_summary, evaluation_text
    from ..plots.evaluation import evaluation_plots

    with guarded():
        if plot is not None:
            writable_folder(plot, "--plot")
        case = load_case(config, system=False, response=response)
        design, spec = case.design, case.evaluation
        lookup = table_for(design, table, foreign_table)
        result = run_evaluation(design, lookup, spec, case.response, annulus=case.annulus)
        data = evaluation_summary(result)
        if as_json:
            print_json(data, allow_nan=False, default=str)
        else:
            typer.echo(evaluation_text(data))
        if plot is not None:
            written = write_or_rescue(plot, lambda f: evaluation_plots(result, spec, f), "--plot")
            note("plots: " + ", ".join(str(p) for p in written), as_json)
