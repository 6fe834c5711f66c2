"""The `mrvalve` command line: parse the arguments, check the outputs can be written, call the API, print.

Every number comes from the library; this module only moves it to the screen
and to files. Ordinary faults (bad input, an unwritable destination) end in
one ``error: …`` line and exit code 2; Ctrl-C ends in one line and code 130.
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperCommand

from .base.errors import MrvalveError, MrvalveWarning
from .base.version import __version__
from .console import progress as _progress
from .console import status as _status
from .io.outputs import figure_path, writable_file, writable_folder, write_or_rescue

_HELP = ("Design tools for the magnetics of magneto-rheological valves: solve a valve, tabulate it over its coil "
         "currents, evaluate pressure drop and response, sweep, optimise, reconcile with rig data.")
app = typer.Typer(add_completion=False, no_args_is_help=True, help=_HELP, rich_markup_mode=None,
                  pretty_exceptions_enable=False)  # plain help and errors: no rich import at start-up



class _Command(TyperCommand):
    """A command whose usage line reads `CONFIG`, not typer's `{CONFIG}`, for a required argument."""

    def collect_usage_pieces(self, ctx) -> list[str]:
        return [p[1:-1] if p.startswith("{") and p.endswith("}") else p for p in super().collect_usage_pieces(ctx)]


_CONFIG = typer.Argument(metavar="CONFIG", help="valve config (YAML, lengths in mm)", show_default=False)
_CURRENT = typer.Option("--current", "-c", metavar="COIL=AMPS", help="a coil current, overrides the config; repeatable")
_JSON = typer.Option("--json", help="print one JSON object instead of text (file notes go to stderr)")
_JOBS = typer.Option(metavar="N", help="local worker processes (-1: every core)")
_CLUSTER = typer.Option(metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
_STRICT = typer.Option("--strict", help="end in exit code 2 when any warning was printed (results still printed)")


def load_design(path: Path):
    """The validated design of a config file (the parser, and numpy/shapely with it, load on first use)."""
    from .design.parser import load_design as load

    return load(path)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"mrvalve {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="print the version and exit")] = False,
) -> None:
    warnings.showwarning = _show_warning


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Print the toolkit's own warnings as one `warning: …` line on stderr; others as Python would."""
    if issubclass(category, MrvalveWarning):
        typer.echo(f"warning: {message}", err=True)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def _fail(exc: MrvalveError) -> None:
    typer.echo(f"error: {exc}", err=True)
    raise typer.Exit(code=2)


@contextmanager
def _guarded(interrupted: str = "interrupted") -> Iterator[None]:
    """Ordinary faults as one `error:` line (exit 2); Ctrl-C as one line naming what is kept (exit 130)."""
    try:
        yield
    except MrvalveError as exc:
        _fail(exc)
    except KeyboardInterrupt:
        typer.echo(interrupted, err=True)
        raise typer.Exit(code=130) from None


@contextmanager
def _warnings_seen() -> Iterator[list[str]]:
    """The toolkit's warnings printed as they come (one line each), and listed for `--strict`."""
    seen: list[str] = []

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        if issubclass(category, MrvalveWarning):
            seen.append(str(message))
        _show_warning(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("default", MrvalveWarning)  # each distinct warning once; a fresh registry per run
        warnings.showwarning = show
        yield seen


def _warn(lines: list[str]) -> None:
    for line in lines:
        warnings.warn(line, MrvalveWarning, stacklevel=2)


def _strict_exit(strict: bool, seen: list[str]) -> None:
    """Under `--strict`, a run that warned ends in exit 2 (after its results, which are kept)."""
    if strict and seen:
        n = len(seen)
        typer.echo(f"error: --strict: {n} warning{'' if n == 1 else 's'} above; the results are printed but "
                   "not to be trusted", err=True)
        raise typer.Exit(code=2)


def _note(message: str, as_json: bool) -> None:
    """A line about written files: on stdout, or on stderr when stdout carries JSON."""
    typer.echo(message, err=as_json)


def _figure(path: Path | None, option: str) -> Path | None:
    """The figure file `path` names (``.png`` added when it has no extension), checked writable now."""
    return None if path is None else writable_file(figure_path(path, option), option)


def _print_json(data: Any, **options: Any) -> None:
    json.dump(data, sys.stdout, **options)
    sys.stdout.write("\n")


def _parse_pairs(items: list[str], option: str, hint: str) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            if not sep or not name:
                raise ValueError
            out[name.strip()] = float(value)
        except ValueError:
            raise MrvalveError(f"{option} {item!r}: expected {hint}") from None
    return out


def _parse_currents(items: list[str]) -> dict[str, float]:
    return _parse_pairs(items, "--current", "COIL=AMPS, e.g. --current small=0.6")


@app.command(cls=_Command)
def solve(
    config: Annotated[Path, _CONFIG],
    current: Annotated[list[str] | None, _CURRENT] = None,
    backend: Annotated[str | None, typer.Option(metavar="NAME", help="field solver: fe (built-in P2, the default), "
                                                                     "fd (tensor grid) or femm (FEMM 4.2 / xfemm); "
                                                                     "default: the config's solver.backend")] = None,
    as_json: Annotated[bool, _JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FILE", help="write the |B| field map with flux lines "
                                                                   "(.png unless another extension is given)")] = None,
) -> None:
    """Solve the valve's nonlinear axisymmetric magnetostatics and report gap field, coils and saturation."""
    from .design.solve import solve_design
    from .magnetics.report import summary, summary_text
    from .plots.field import field_map

    with _guarded():
        plot = _figure(plot, "--plot")
        design = load_design(config)
        solution = solve_design(design, _parse_currents(current or []), backend, estimate=True)
        if plot is not None and solution.field is None:
            raise MrvalveError(f"--plot needs a field map, which the {backend} backend does not return; "
                               "use --backend fe")
        data = summary(design.geometry, solution)
        if as_json:
            _print_json(data)
        else:
            typer.echo(summary_text(data))
        if plot is not None:
            written = write_or_rescue(plot, lambda p: field_map(design.geometry, solution, p), "--plot")
            _note(f"field map written to {written}", as_json)


@app.command(cls=_Command)
def tables(
    config: Annotated[Path, _CONFIG],
    out: Annotated[Path | None, typer.Option(metavar="FOLDER", help="table folder (default results/<valve "
                                                                    "name>)")] = None,
    check: Annotated[bool, typer.Option("--check", help="rebuild and compare with the committed table")] = False,
    backend: Annotated[str | None, typer.Option(metavar="NAME", help="field solver: fe (built-in P2), fd or femm; "
                                                                     "default: the config's solver.backend")] = None,
    cold: Annotated[bool, typer.Option("--cold", help="solve every point from zero (no warm starts)")] = False,
) -> None:
    """Tabulate gap field and coil flux linkage / inductance over the grid of coil currents."""
    from .design.solve import point_solver
    from .tables.build import build_table, error_line, with_error_estimate
    from .tables.store import check_table, load_table, save_table, table_folder
    from .tables.table import CHECK_RTOL

    with _guarded():
        design = load_design(config)
        folder = table_folder(design, out)
        if check:
            load_table(folder)  # the committed table must be there before the rebuild starts
        else:
            writable_folder(folder, "--out")
        solver = point_solver(design, backend)
        with _progress("solving table points") as advance:
            table = build_table(design, solver, warm=not cold, progress=advance, backend=backend)
        if check:
            diffs = check_table(design, folder, table)
            if diffs:
                typer.echo(f"table drift in {folder} (tolerance {CHECK_RTOL:g} of each quantity's range):", err=True)
                for line in diffs:
                    typer.echo(f"  {line}", err=True)
                raise typer.Exit(code=1)
            typer.echo(f"{folder}: {table.shape} table matches the committed one (tolerance {CHECK_RTOL:g})")
            return
        table = with_error_estimate(design, table, backend)
        folder = write_or_rescue(folder, lambda f: save_table(table, f), "--out")
    shape = " × ".join(f"{n} {len(a)}" for n, a in zip(table.coil_names, table.axes, strict=True))
    typer.echo(f"{folder}: table of {shape} current points written (table.csv, profile_*.csv, table.json, meta.yaml)")
    if "discretisation_error" in table.meta:
        typer.echo(error_line(table.meta["discretisation_error"]))


@app.command(cls=_Command)
def sweep(
    config: Annotated[Path, typer.Argument(metavar="CONFIG", help="valve config with a sweep: section (YAML)")],
    jobs: Annotated[int, _JOBS] = 1,
    cluster: Annotated[str | None, _CLUSTER] = None,
    out: Annotated[Path | None, typer.Option(metavar="FOLDER", help="output folder (default "
                                                                    "results/sweeps/<config name>)")] = None,
    resume: Annotated[bool, typer.Option("--resume", help="keep finished points of an interrupted run")] = False,
    plot: Annotated[bool, typer.Option("--plot", help="draw the trade-off with the Pareto front")] = False,
) -> None:
    """Evaluate a grid or sample of designs in parallel; each finished point is saved at once."""
    from .plots.sweep import sweep_plot
    from .studies.sweep import run_sweep

    folder = out if out is not None else Path("results") / "sweeps" / config.stem
    with _guarded(f"interrupted; the finished points are kept in {folder}: rerun with --resume to go on"):
        writable_folder(folder, "--out")
        with _progress("sweep points") as advance:
            result = run_sweep(config, folder, jobs=jobs, cluster=cluster, resume=resume, progress=advance)
        if plot:
            typer.echo(f"trade-off plot: {sweep_plot(result, folder / 'tradeoff.png')}")
    typer.echo(result.summary())


@app.command(cls=_Command)
def optimise(
    config: Annotated[Path, typer.Argument(metavar="CONFIG", help="valve config with an optimise: section "
                                                                  "(YAML)")],
    coils: Annotated[int, typer.Option(metavar="N", help="number of independently driven coils")] = 2,
    budget: Annotated[int | None, typer.Option(metavar="N", help="total design evaluations (default 400, "
                                                                 "the library's DEFAULT_BUDGET)")] = None,
    seed: Annotated[int, typer.Option(metavar="N", help="random seed (same seed, same result)")] = 0,
    jobs: Annotated[int, _JOBS] = 1,
    cluster: Annotated[str | None, _CLUSTER] = None,
    out: Annotated[Path | None, typer.Option(metavar="FOLDER", help="output folder (default "
                                                                    "results/optimise/<name>_<N>coil)")] = None,
    all_figures: Annotated[bool, typer.Option("--all-figures", help="evaluate every figure of every design "
                                              "(history.csv); by default a search on the score computes only "
                                              "what the requirements read")] = False,
) -> None:
    """Search the design variables for N coils under the config's requirements; write the best config."""
    from .io.files import folder_lock
    from .plots.optimise import write_optimisation_figures
    from .studies.optimise import run_optimisation, summary_text

    folder = out if out is not None else Path("results") / "optimise" / f"{config.stem}_{coils}coil"
    with _guarded("interrupted; nothing of this run is kept (the optimiser has no --resume)"):
        writable_folder(folder, "--out")
        with _progress("evaluations") as advance:
            result = run_optimisation(config, coils, folder, budget=budget, seed=seed, jobs=jobs, cluster=cluster,
                                      progress=advance, all_figures=all_figures)
        with folder_lock(folder, config):
            result = write_optimisation_figures(result, folder)
    typer.echo(summary_text(result))


@app.command(cls=_Command)
def transient(
    config: Annotated[Path, _CONFIG],
    step: Annotated[list[str], typer.Option("--step", metavar="COIL=VOLTS", help="a coil switched on at t = 0; "
                                                                                "repeatable")],
    duration: Annotated[float, typer.Option(metavar="SECONDS", help="length of the run (s)")] = 0.5,
    steps: Annotated[int, typer.Option(metavar="N", help="time steps (geometric, from 1 µs)")] = 120,
    switch_off: Annotated[bool, typer.Option("--switch-off", help="then switch off through the flyback "
                                                                   "diodes for as long again")] = False,
    as_json: Annotated[bool, _JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FILE", help="current, gap |H| and field ΔP against time "
                                                                   "(.png unless another extension is given)")] = None,
    csv: Annotated[Path | None, typer.Option(metavar="FILE", help="the time series as CSV")] = None,
) -> None:
    """Voltage-driven coils with eddy currents in the solid steel (implicit BDF2 time stepping)."""
    from .evaluation.spec import response_spec
    from .evaluation.transient import simulate_step, steel_conductivity
    from .io.csvtable import write_csv_table
    from .magnetics.transient import SwitchOff
    from .plots.transient import plot_transient

    with _guarded():
        plot = _figure(plot, "--plot")
        csv = None if csv is None else writable_file(csv, "--csv")
        design = load_design(config)
        voltages = _parse_pairs(step, "--step", "COIL=VOLTS, e.g. --step small=12")
        for name, volts in voltages.items():
            if not math.isfinite(volts):
                raise MrvalveError(f"--step {name}={volts:g}: the voltage must be a finite number of volts")
        if not (math.isfinite(duration) and duration > 0):
            raise MrvalveError(f"--duration: must be a finite number of seconds > 0, got {duration:g}")
        off = SwitchOff(mode="diode") if switch_off else None
        overrides = steel_conductivity(design, response_spec(design).steel_conductivity)
        result = simulate_step(design, voltages, duration, steps=steps, switch_off=off, conductivity=overrides)
        data = _transient_summary(result, voltages)
        if as_json:
            _print_json(data)
        else:
            typer.echo(_transient_text(result, data, duration))
        if csv is not None:
            written = write_or_rescue(csv, lambda p: write_csv_table(p, *result.table()), "--csv")
            _note(f"time series written to {written}", as_json)
        if plot is not None:
            _note(f"plot written to {write_or_rescue(plot, lambda p: plot_transient(result, p), '--plot')}", as_json)


def _ms(value: float) -> float | None:
    """Seconds to ms; nan (a level not reached in the run) to None."""
    return None if value != value else value * 1e3


def _transient_summary(result, voltages: dict[str, float]) -> dict[str, Any]:
    return {
        "valve": result.valve,
        "voltages_V": voltages,
        "times_ms": {k: [_ms(v) for v in pair] for k, pair in result.times.items()},
        "off_times_ms": {k: [_ms(v) for v in pair] for k, pair in result.off_times.items()},
        "L_over_R_ms": {k: v * 1e3 for k, v in result.l_over_r.items()},
        "steady_currents_A": dict(zip(result.coil_names, map(float, result.steady_currents), strict=True)),
        "steady_gap_H_kApm": result.steady_gap_h / 1e3,
        "energy_imbalance": result.energy.imbalance,
        "steps": result.steps,
        "newton_iterations": result.newton_iterations,
        "wall_time_s": result.wall_time,
    }


def _transient_text(result, data: dict[str, Any], duration: float) -> str:
    drives = ", ".join(f"{k} at {v:g} V" for k, v in data["voltages_V"].items())
    lines = [f"{result.valve}: switch-on of {drives}, {result.steps} steps in {result.wall_time:.1f} s"]
    missed = False
    for key, (t63, t95) in data["times_ms"].items():
        fmt = [("—*" if v is None else f"{v:.2f}") for v in (t63, t95)]
        missed |= None in (t63, t95)
        lines.append(f"  {key:<16} t63 {fmt[0]:>9} ms   t95 {fmt[1]:>9} ms")
    if missed:
        lines.append(f"  * not reached within the {duration * 1e3:g} ms run; give a longer --duration")
    lines += [f"  static L/R of {coil}: {lr:.2f} ms" for coil, lr in data["L_over_R_ms"].items()]
    lines.append(f"  energy balance: {data['energy_imbalance']:.1e} of the source energy")
    return "\n".join(lines)


@app.command("femm-lua", cls=_Command)
def femm_lua(
    config: Annotated[Path, _CONFIG],
    output: Annotated[Path, typer.Option("--output", "-o", metavar="FILE", help="Lua script to write")] = Path(
        "valve.lua"),
    current: Annotated[list[str] | None, _CURRENT] = None,
) -> None:
    """Write the complete FEMM 4.2 Lua script of the valve, to run by hand: femm.exe -lua-script=valve.lua."""
    from .design.model import with_currents
    from .magnetics.femm import render_lua

    with _guarded():
        writable_file(output, "--output")
        design = load_design(config)
        amps = with_currents(design, _parse_currents(current or []))
        results = output.resolve().with_name(output.stem + "_results.txt")
        script = render_lua(design.geometry, design.materials, amps, str(results), grid=design.settings.grid)
        write_or_rescue(output, lambda p: p.write_text(script, encoding="utf-8"), "--output")
    typer.echo(f"{output}: FEMM script written; it writes its results to {results}")


@app.command(cls=_Command)
def evaluate(
    config: Annotated[Path, _CONFIG],
    table: Annotated[Path | None, typer.Option(metavar="FOLDER", help="lookup table folder (default: "
                                                                      "results/<valve name>, built when absent "
                                                                      "or stale)")] = None,
    foreign_table: Annotated[bool, typer.Option("--foreign-table", help="use --table even though it was built "
                                                                        "from another geometry, coils or "
                                                                        "materials")] = False,
    as_json: Annotated[bool, _JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FOLDER", help="folder for ΔP–Q, step-response and τy–H "
                                                                     "plots")] = None,
    response: Annotated[str | None, typer.Option(metavar="MODEL", help="step response: lumped (λ(i) from the "
                                                                       "table) or transient (eddy currents in "
                                                                       "the steel); default: the config's "
                                                                       "response.model")] = None,
) -> None:
    """Pressure drop, blocking, dynamic range and switching response, scored against the requirements."""
    from .case import load_case
    from .evaluation.evaluate import evaluate as run_evaluation
    from .evaluation.report import evaluation_summary, evaluation_text
    from .plots.evaluation import evaluation_plots

    with _guarded():
        if plot is not None:
            writable_folder(plot, "--plot")
        case = load_case(config, system=False, response=response)
        design, spec = case.design, case.evaluation
        lookup = _table_for(design, table, foreign_table)
        result = run_evaluation(design, lookup, spec, case.response, annulus=case.annulus)
        data = evaluation_summary(result)
        if as_json:
            _print_json(data, allow_nan=False, default=str)
        else:
            typer.echo(evaluation_text(data))
        if plot is not None:
            written = write_or_rescue(plot, lambda f: evaluation_plots(result, spec, f), "--plot")
            _note("plots: " + ", ".join(str(p) for p in written), as_json)


def _table_for(design, folder: Path | None, foreign: bool):
    """The design's lookup table: the given folder, else results/<name> when current, else built now."""
    from .design.solve import point_solver
    from .tables.build import build_table
    from .tables.store import is_own_table, load_table, matching_table, table_folder

    if folder is not None:
        return matching_table(load_table(folder), design, folder, foreign_ok=foreign)
    default = table_folder(design, None)
    if (default / "table.json").exists():
        table = load_table(default)
        if is_own_table(table, design):
            return table
    with _progress("building the lookup table") as advance:
        return build_table(design, point_solver(design), progress=advance)


@app.command(cls=_Command)
def strut(
    config: Annotated[Path, typer.Argument(metavar="CONFIG", help="valve config with strut: and vehicle: "
                                                                  "sections (YAML), e.g. configs/system/mr4s4.yaml")],
    setting: Annotated[list[str] | None, typer.Option("--setting", metavar="NAME", help="a setting of the thesis' "
                                                      "Table 6.1 (soft_0 … lock); repeatable; default all 14")] = None,
    velocity: Annotated[list[float] | None, typer.Option("--velocity", metavar="MM_S", help="triangle speed; "
                                                         "repeatable; default 10, 50, 100, 200 mm/s")] = None,
    amplitude: Annotated[float, typer.Option(metavar="MM", help="triangle amplitude about the static position "
                                                                "(at least 10 travel steps, 1 mm)")] = 40.0,
    as_json: Annotated[bool, _JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FOLDER", help="folder for the F–x, F–v and accumulator "
                                                                     "plots")] = None,
    strict: Annotated[bool, _STRICT] = False,
) -> None:
    """Characterise the MR4S4 strut (two valves, two accumulators) with triangular strokes, as thesis §6.4–6.5."""
    from .base.units import MM
    from .plots.system import strut_plots
    from .system.report import strut_summary, strut_text, strut_warnings
    from .system.strut import strut_characterisation

    with _guarded(), _warnings_seen() as seen:
        if plot is not None:
            writable_folder(plot, "--plot")
        step = _strut_step(strut_characterisation)
        _check_strut_options(velocity or [], amplitude, step)
        case = _system_case(config)
        design, spec = case.design, case.system.strut
        speeds = tuple(v * MM for v in velocity) if velocity else (0.01, 0.05, 0.1, 0.2)
        char = strut_characterisation(design, _table_for(design, None, False), case.system, case.evaluation,
                                      setting or None, speeds, amplitude * MM)
        _warn(strut_warnings(char, spec))
        data = strut_summary(char, spec)
        if as_json:
            _print_json(data)
        else:
            typer.echo(strut_text(data))
        if plot is not None:
            written = write_or_rescue(plot, lambda f: strut_plots(char, f), "--plot")
            _note("plots: " + ", ".join(str(p) for p in written), as_json)
    _strict_exit(strict, seen)


DEFAULT_TRIANGLE_STEP = 1e-4  # m: the triangles' travel step when `strut_characterisation` names none


def _strut_step(characterise) -> float:
    """m: the travel step of the strut's triangles (`strut_characterisation`'s default `step`)."""
    import inspect

    step = inspect.signature(characterise).parameters.get("step")
    default = None if step is None else step.default
    return float(default) if isinstance(default, int | float) and default > 0 else DEFAULT_TRIANGLE_STEP


MIN_TRIANGLE_STEPS = 10  # a triangle's amplitude spans at least this many travel steps


def _check_strut_options(velocities: list[float], amplitude: float, step: float) -> None:
    """Finite, positive speeds (mm/s); an amplitude (mm) of at least `MIN_TRIANGLE_STEPS` travel steps (m)."""

    for v in velocities:
        if not (math.isfinite(v) and v > 0):
            raise MrvalveError(f"--velocity {v:g}: must be a finite number > 0 mm/s")
    low = MIN_TRIANGLE_STEPS * step * 1e3
    if not (math.isfinite(amplitude) and amplitude > 0):
        raise MrvalveError(f"--amplitude {amplitude:g}: must be a finite number > 0 mm")
    if amplitude < low:
        raise MrvalveError(f"--amplitude {amplitude:g}: must be at least {low:g} mm, {MIN_TRIANGLE_STEPS} of the "
                           f"triangle's {step * 1e3:g} mm steps of travel, for the force at x = 0 to be sampled")


def _system_case(config: Path):
    """The config's case with its strut and vehicle specs: a note for each section defaults stand in for, a
    warning for each implausible static figure."""
    from .case import load_case
    from .system.spec import implausible

    case = load_case(config, system=True, ride=False)  # a mistake first: the note is for a run that goes ahead
    design, system = case.design, case.system
    missing = system.defaults
    if missing:
        stand_in = {"strut": "the reconstructed MR4S4 strut", "vehicle": "the thesis' quarter car (§7.1)"}
        typer.echo(f"note: {design.source} has no {' or '.join(m + ':' for m in missing)} section; the defaults "
                   f"stand in: {', '.join(stand_in[m] for m in missing)}", err=True)
    _warn(implausible(system, str(design.source)))
    return case


LONG_RIDE_S = 120.0  # s of road above which each case's start is reported


@app.command(cls=_Command)
def ride(
    config: Annotated[Path, typer.Argument(metavar="CONFIG", help="valve config with strut: and vehicle: "
                                                                  "sections (YAML), e.g. configs/system/mr4s4.yaml")],
    road: Annotated[str, typer.Option(metavar="ROAD", help="step, sine, corrugation, an ISO 8608 class A…H, or a "
                                                           "CSV profile (t_s or x_m, z_mm, …)")],
    speed: Annotated[float | None, typer.Option(metavar="KMH", help="vehicle speed (default: the road's, 30 "
                                                                    "km/h; not for sine or a time profile)")] = None,
    duration: Annotated[float | None, typer.Option(metavar="SECONDS", help="length of the road (sine: of the "
                                                                           "sweep; CSV: its first seconds); at "
                                                                           "most 3600 s: memory)")] = None,
    seed: Annotated[int, typer.Option(metavar="N", help="random road seed (ISO 8608 roads), >= 0")] = 0,
    setting: Annotated[list[str] | None, typer.Option("--setting", metavar="NAME", help="a passive setting of "
                                                      "Table 6.1; repeatable; default soft_0")] = None,
    skyhook: Annotated[float | None, typer.Option(metavar="GAIN", help="skyhook gain c_sky (N·s/m) driving the "
                                                                       "damping coils, on the first setting")] = None,
    delay: Annotated[float | None, typer.Option(metavar="MS", help="first-order control delay of the skyhook "
                                                                   "controller (needs --skyhook; default 0)")] = None,
    tolerance: Annotated[float, typer.Option(metavar="TOL", help="the integrator's local error bound per step "
                                                                  "(each figure is quoted with its difference "
                                                                  "to a run at ten times it)")] = 1e-3,
    as_json: Annotated[bool, _JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FOLDER", help="folder for time, frequency-response and "
                                                                     "spectrum plots")] = None,
    strict: Annotated[bool, _STRICT] = False,
) -> None:
    """The quarter car on the MR4S4 strut over a road: weighted ride comfort (Wb, Wk), travel, tyre load."""
    from .system.quarter_car import ride_case, ride_with_error
    from .system.report import ride_summary, ride_text, ride_warnings
    from .system.ridespec import too_long
    from .system.roads import named_road

    with _guarded(), _warnings_seen() as seen:
        if plot is not None:
            writable_folder(plot, "--plot")
        _check_ride_options(speed, duration, skyhook, delay, tolerance)
        valve = _system_case(config)
        design, system = valve.design, valve.system
        profile = named_road(road, None if speed is None else speed / 3.6, duration, seed)
        if too_long(profile.duration):
            raise MrvalveError(f"--road {road}: the profile's {too_long(profile.duration)}, or give --duration")
        table = _table_for(design, None, False)
        names = setting or ["soft_0"]
        runs = [(name, name, None) for name in names]
        if skyhook is not None:
            runs.append((f"skyhook {skyhook:g} on {names[0]}", names[0], skyhook))
        cases, figures, errors = {}, {}, {}
        with _ride_status(profile.duration, len(runs)) as stage:
            for k, (case, name, gain) in enumerate(runs, 1):
                stage(f"case {k} of {len(runs)} ({case}) over {profile.duration:g} s of road")
                law, vehicle, control = ride_case(design, table, system, valve.evaluation, name, gain,
                                                  (delay or 0.0) * 1e-3)
                cases[case], figures[case], errors[case] = ride_with_error(law, vehicle, profile, control, tolerance)
        for case, run in cases.items():
            _warn(ride_warnings(case, run, system.strut, figures[case], errors[case]))
        rows = [ride_summary(case, run, figures[case], errors[case]) for case, run in cases.items()]
        if as_json:
            _print_json({"road": profile.name, "cases": rows})
        else:
            typer.echo(ride_text(rows))
        if plot is not None:
            bounce = system.vehicle.locked_frequency
            written = write_or_rescue(plot, lambda f: _ride_plots(cases, figures, f, bounce), "--plot")
            _note("plots: " + ", ".join(str(p) for p in written), as_json)
    _strict_exit(strict, seen)


def _check_ride_options(speed: float | None, duration: float | None, skyhook: float | None,
                        delay: float | None, tolerance: float = 1e-3) -> None:
    """The ride options the road and the controller do not check themselves, before any work."""
    if not (math.isfinite(tolerance) and 0 < tolerance <= 0.1):
        raise MrvalveError(f"--tolerance: must lie in (0, 0.1] (a local error bound per step), got {tolerance:g}")

    from .system.ridespec import too_long

    if speed is not None and not (math.isfinite(speed) and speed > 0):
        raise MrvalveError(f"--speed: must be a finite number > 0 km/h, got {speed:g}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise MrvalveError(f"--duration: must be a finite number > 0 s, got {duration:g}")
    if duration is not None and too_long(duration):
        raise MrvalveError(f"--duration: {too_long(duration)}")
    if skyhook is not None and not (math.isfinite(skyhook) and skyhook >= 0):
        raise MrvalveError(f"--skyhook: the gain must be a finite number >= 0 N·s/m, got {skyhook:g}")
    if delay is not None and skyhook is None:
        raise MrvalveError("--delay: is the skyhook controller's delay; give --skyhook GAIN with it, or drop it")
    if delay is not None and not (math.isfinite(delay) and delay >= 0):
        raise MrvalveError(f"--delay: must be a finite number >= 0 ms, got {delay:g}")


@contextmanager
def _ride_status(duration: float, cases: int) -> Iterator[Any]:
    """A status line per ride case when the road is long (`LONG_RIDE_S`); silent otherwise."""
    if duration <= LONG_RIDE_S:
        yield lambda stage: None
        return
    with _status("ride", f"{cases} case{'' if cases == 1 else 's'} over {duration:g} s of road") as stage:
        yield stage


def _ride_plots(cases: dict, figures: dict, folder: Path, locked_frequency: float) -> list[Path]:
    """Each case's time, transmissibility and spectrum plots, and the comparison when there are several."""
    from .plots.system import ride_comparison_plot, ride_plots

    written = []
    for case, run in cases.items():
        written += ride_plots(run, folder, figures[case], locked_frequency, name=case.replace(" ", "_"))
    if len(cases) > 1:
        written.append(ride_comparison_plot(cases, folder / "ride_comparison.png", figures))
    return written


@app.command(cls=_Command)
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
    from .io.files import folder_lock
    from .reconcile.fit import reconcile_settings, run_reconcile
    from .reconcile.measured import read_measurements
    from .reconcile.report import summary

    with _guarded("interrupted; the lookup tables built so far are kept in the output folder's tables/"):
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
        with folder_lock(folder, config), _status("reconcile", "fitting the baseline") as stage:
            result = run_reconcile(design, measurements, settings, cache_dir=folder, progress=stage)
            info = summary(result)
            if plot and result.stopped:  # the budget is spent: the figures' model runs would overshoot it
                plot = False
                info["notes"].append("no figures: the time budget was spent")
            written = write_or_rescue(folder, lambda f: _reconcile_files(result, info, data, f, plot, cache=folder),
                                      "--out")
    if as_json:
        info["written"] = [str(p) for p in written]
        _print_json(info, allow_nan=False)
    else:
        from .reconcile.report import report_text

        typer.echo(report_text(info))
        typer.echo(f"updated config: {written[0]}\nreport: {written[1]}")
        if plot:
            typer.echo(f"plots: {written[0].parent / 'plots'}")


MAX_STEP_VOLTS = 1000.0  # V: a valve coil is driven at tens of volts; a step above this is likely in mV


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
    from .io.files import atomic_write_text
    from .reconcile.report import reconciled_config, report_text, write_config

    folder.mkdir(parents=True, exist_ok=True)
    written = [write_config(reconciled_config(result, [str(p) for p in data]),
                            folder / f"{result.valve}_reconciled.yaml"),
               atomic_write_text(folder / "report.md", report_text(info)),
               atomic_write_text(folder / "reconcile.json", json.dumps(info, indent=1))]
    if plot:
        from .plots.reconcile import reconcile_plots

        written += reconcile_plots(result, folder / "plots", cache)
    return written
