"""The suspension: `strut` (its characterisation) and `ride` (the quarter car over roads)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from ..base.errors import MrvalveError
from ..io.outputs import writable_folder, write_or_rescue
from .common import (
    JSON,
    STRICT,
    Command,
    app,
    guarded,
    note,
    print_json,
    strict_exit,
    table_for,
    warn,
    warnings_seen,
)
from .console import status

DEFAULT_TRIANGLE_STEP = 1e-4  # m: the triangles' travel step when `strut_characterisation` names none
MIN_TRIANGLE_STEPS = 10  # a triangle's amplitude spans at least this many travel steps
LONG_RIDE_S = 120.0  # s of road above which each case's start is reported


@app.command(cls=Command)
def strut(
    config: Annotated[Path, typer.Argument(metavar="CONFIG", help="valve config with strut: and vehicle: "
                                                                  "sections (YAML), e.g. configs/system/mr4s4.yaml")],
    setting: Annotated[list[str] | None, typer.Option("--setting", metavar="NAME", help="a setting of the thesis' "
                                                      "Table 6.1 (soft_0 … lock); repeatable; default all 14")] = None,
    velocity: Annotated[list[float] | None, typer.Option("--velocity", metavar="MM_S", help="triangle speed; "
                                                         "repeatable; default 10, 50, 100, 200 mm/s")] = None,
    amplitude: Annotated[float, typer.Option(metavar="MM", help="triangle amplitude about the static position "
                                                                "(at least 10 travel steps, 1 mm)")] = 40.0,
    as_json: Annotated[bool, JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FOLDER", help="folder for the F–x, F–v and accumulator "
                                                                     "plots")] = None,
    strict: Annotated[bool, STRICT] = False,
) -> None:
    """Characterise the MR4S4 strut (two valves, two accumulators) with triangular strokes, as thesis §6.4–6.5."""
    from ..base.units import MM
    from ..plots.system import strut_plots
    from ..system.report import strut_summary, strut_text, strut_warnings
    from ..system.strut import strut_characterisation

    with guarded(), warnings_seen() as seen:
        if plot is not None:
            writable_folder(plot, "--plot")
        step = _strut_step(strut_characterisation)
        _check_strut_options(velocity or [], amplitude, step)
        case = _system_case(config)
        design, spec = case.design, case.system.strut
        speeds = tuple(v * MM for v in velocity) if velocity else (0.01, 0.05, 0.1, 0.2)
        char = strut_characterisation(design, table_for(design, None, False), case.system, case.evaluation,
                                      setting or None, speeds, amplitude * MM)
        warn(strut_warnings(char, spec))
        data = strut_summary(char, spec)
        if as_json:
            print_json(data)
        else:
            typer.echo(strut_text(data))
        if plot is not None:
            written = write_or_rescue(plot, lambda f: strut_plots(char, f), "--plot")
            note("plots: " + ", ".join(str(p) for p in written), as_json)
    strict_exit(strict, seen)


def _strut_step(characterise) -> float:
    """m: the travel step of the strut's triangles (`strut_characterisation`'s default `step`)."""
    import inspect

    step = inspect.signature(characterise).parameters.get("step")
    default = None if step is None else step.default
    return float(default) if isinstance(default, int | float) and default > 0 else DEFAULT_TRIANGLE_STEP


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
    from ..case import load_case
    from ..system.spec import implausible

    case = load_case(config, system=True, ride=False)  # a mistake first: the note is for a run that goes ahead
    design, system = case.design, case.system
    missing = system.defaults
    if missing:
        stand_in = {"strut": "the reconstructed MR4S4 strut", "vehicle": "the thesis' quarter car (§7.1)"}
        typer.echo(f"note: {design.source} has no {' or '.join(m + ':' for m in missing)} section; the defaults "
                   f"stand in: {', '.join(stand_in[m] for m in missing)}", err=True)
    warn(implausible(system, str(design.source)))
    return case


@app.command(cls=Command)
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
    as_json: Annotated[bool, JSON] = False,
    plot: Annotated[Path | None, typer.Option(metavar="FOLDER", help="folder for time, frequency-response and "
                                                                     "spectrum plots")] = None,
    strict: Annotated[bool, STRICT] = False,
) -> None:
    """The quarter car on the MR4S4 strut over a road: weighted ride comfort (Wb, Wk), travel, tyre load."""
    from ..system.quarter_car import ride_case, ride_with_error
    from ..system.report import ride_summary, ride_text, ride_warnings
    from ..system.ridespec import too_long
    from ..system.roads import named_road

    with guarded(), warnings_seen() as seen:
        if plot is not None:
            writable_folder(plot, "--plot")
        _check_ride_options(speed, duration, skyhook, delay, tolerance)
        valve = _system_case(config)
        design, system = valve.design, valve.system
        profile = named_road(road, None if speed is None else speed / 3.6, duration, seed)
        if too_long(profile.duration):
            raise MrvalveError(f"--road {road}: the profile's {too_long(profile.duration)}, or give --duration")
        table = table_for(design, None, False)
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
            warn(ride_warnings(case, run, system.strut, figures[case], errors[case]))
        rows = [ride_summary(case, run, figures[case], errors[case]) for case, run in cases.items()]
        if as_json:
            print_json({"road": profile.name, "cases": rows})
        else:
            typer.echo(ride_text(rows))
        if plot is not None:
            bounce = system.vehicle.locked_frequency
            written = write_or_rescue(plot, lambda f: _ride_plots(cases, figures, f, bounce), "--plot")
            note("plots: " + ", ".join(str(p) for p in written), as_json)
    strict_exit(strict, seen)


def _check_ride_options(speed: float | None, duration: float | None, skyhook: float | None,
                        delay: float | None, tolerance: float = 1e-3) -> None:
    """The ride options the road and the controller do not check themselves, before any work."""
    if not (math.isfinite(tolerance) and 0 < tolerance <= 0.1):
        raise MrvalveError(f"--tolerance: must lie in (0, 0.1] (a local error bound per step), got {tolerance:g}")

    from ..system.ridespec import too_long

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
    with status("ride", f"{cases} case{'' if cases == 1 else 's'} over {duration:g} s of road") as stage:
        yield stage


def _ride_plots(cases: dict, figures: dict, folder: Path, locked_frequency: float) -> list[Path]:
    """Each case's time, transmissibility and spectrum plots, and the comparison when there are several."""
    from ..plots.system import ride_comparison_plot, ride_plots

    written = []
    for case, run in cases.items():
        written += ride_plots(run, folder, figures[case], locked_frequency, name=case.replace(" ", "_"))
    if len(cases) > 1:
        written.append(ride_comparison_plot(cases, folder / "ride_comparison.png", figures))
    return written
