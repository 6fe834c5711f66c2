"""The strut's and the quarter car's figures of a design point, as flat columns (`system_columns`).

Columns (names from `mrvalve.evaluation.figures`, units in display units):

- ``strut.static_pressure`` (bar): the static load over the piston area;
- ``strut.lock.blocking_dp`` (bar): the smaller of the two valves' yield ΔP in the lock setting;
- ``strut.lock.blocking_force`` (N): the compression force at which the locked strut starts to leak,
  A_p·(P_s + ΔP_yield) + seal friction. Below it both valves hold (Bingham yield), so the strut is rigid
  on the tyre: the handling figure;
- ``ride.<road>.<case>.{wb_rms, wk_rms, acc_rms}`` (m/s²), ``.{travel_rms, travel_max}`` (mm) and
  ``.tyre_load_rms`` (N, the dynamic tyre load) for every road and case of the ``ride:`` section. A
  run that bottoms the strut out gives None.

The valve map is tabulated once per design (every setting the cases use, and lock) and shared by all
cases; skyhook's valve lag is computed once when a case needs it.
"""

from __future__ import annotations

from collections.abc import Mapping

from ..base.errors import MrvalveError
from ..base.units import BAR, MM
from ..design.model import Design
from ..evaluation.figures import RIDE_QUANTITIES, ride_column, strut_column
from ..evaluation.gap import gap_annulus
from ..evaluation.spec import EvalSpec
from ..hydraulics.annulus import Annulus
from ..tables.table import Table
from .control import Skyhook, valve_lag
from .quarter_car import DEFAULT_OUTPUT_RATE, quarter_car_for, ride_figures
from .ridespec import RideCase, RideSpec
from .settings import Setting, named_setting, operating_currents
from .spec import StrutSpec, SystemSpec
from .strut import Strut, strut_force_law, strut_valve_map
from .valve_flow import ValveMap

LOCK = "lock"


def system_columns(design: Design, table: Table, evaluation: EvalSpec, system: SystemSpec | None,
                   ride: RideSpec | None, output_rate: float = DEFAULT_OUTPUT_RATE,
                   annulus: Annulus | None = None) -> dict[str, float | None]:
    """The strut's and the ride's figures of a design (see the module docstring); {} without a `system`
    (a config with neither a ``strut:`` nor a ``ride:`` section: `spec.has_system`).

    The quarter car runs at the ride section's tolerance (`ride.tolerance`) and `output_rate` (Hz); the valve's
    ΔP is the `evaluation` spec's in the gap `annulus` (m, default the spec's).
    """
    if system is None:
        return {}
    annulus = gap_annulus(design, evaluation.hydraulics.extra_length) if annulus is None else annulus
    names = (*(ride.settings if ride else ()), LOCK)
    settings = {n: named_setting(design, system.strut, n) for n in dict.fromkeys(names)}
    vmap = strut_valve_map(design, table, system.strut, list(settings.values()), evaluation, annulus)
    out = strut_figures(system.strut, vmap, settings[LOCK])
    if ride is not None:
        out.update(ride_columns(design, table, evaluation, system, ride, vmap, settings, output_rate, annulus))
    return out


def strut_figures(spec: StrutSpec, vmap: ValveMap, lock: Setting) -> dict[str, float]:
    """``strut.static_pressure`` (bar), ``strut.lock.blocking_dp`` (bar) and ``strut.lock.blocking_force`` (N)."""
    blocking = min(Strut(spec, vmap, lock).yield_pressures())
    force = spec.piston_area * (spec.static_pressure + blocking) + spec.friction
    return {strut_column("static_pressure"): spec.static_pressure / BAR,
            strut_column("blocking_dp", LOCK): blocking / BAR,
            strut_column("blocking_force", LOCK): force}


def ride_columns(design: Design, table: Table, evaluation: EvalSpec, system: SystemSpec, ride: RideSpec,
                 vmap: ValveMap, settings: Mapping[str, Setting], output_rate: float = DEFAULT_OUTPUT_RATE,
                 annulus: Annulus | None = None) -> dict[str, float | None]:
    """``ride.<road>.<case>.<quantity>`` of every road and case, on the shared valve map `vmap`."""
    skyhook = any(c.gain is not None for c in ride.cases)
    lag = valve_lag(design, table, system.strut.damping_coil, evaluation, annulus=annulus) if skyhook else 0.0
    i_d, _ = operating_currents(design, system.strut)
    out: dict[str, float | None] = {}
    for road_case in ride.roads:
        road = road_case.build()
        for case in ride.cases:
            strut = Strut(system.strut, vmap, settings[case.setting])
            control = _control(case, strut, ride.delay, lag, i_d)
            try:
                run = quarter_car_for(strut_force_law(strut), system.vehicle, road, control,
                                      tolerance=ride.tolerance, output_rate=output_rate)
                values = _values(ride_figures(run, ride.settle))
            except MrvalveError:  # the strut bottomed out (or did not converge): no figures for this case
                values = dict.fromkeys(RIDE_QUANTITIES)
            out.update({ride_column(road_case.name, case.name, q): v for q, v in values.items()})
    return out


def _control(case: RideCase, strut: Strut, delay: float, lag: float, max_current: float) -> Skyhook | None:
    return None if case.gain is None else Skyhook(case.gain, strut.setting, delay, lag, max_current)


def _values(f) -> dict[str, float]:
    """A run's `RideFigures` in display units (m/s², mm, N)."""
    return {"wb_rms": f.wb_rms, "wk_rms": f.wk_rms, "acc_rms": f.acc_rms, "travel_rms": f.travel_rms / MM,
            "travel_max": f.travel_max / MM, "tyre_load_rms": f.tyre_load_rms, "stop_contacts": f.stop_contacts,
            "stop_time": f.stop_time, "stop_force_max": f.stop_force_max, "lift_off_time": f.lift_off_time}
