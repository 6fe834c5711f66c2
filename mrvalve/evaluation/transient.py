"""The eddy-current solver applied to a design: its gap pressure and steel conductivity from the config.

`magnetics.transient` solves fields and circuits only; this module hands it the
evaluator's pressure model (`gap.gap_pressure`) and the configured σ, and turns
its result into the evaluator's `StepResponse`. `reduced_supply_step` is the
same step through the fitted eddy-current network of `eddy_reduced`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..base.errors import MrvalveError
from ..design.model import Design
from ..hydraulics.annulus import Annulus
from ..magnetics.settings import SolverSettings
from ..magnetics.transient import TransientModel, TransientResult, transient_model
from ..tables.table import Table
from .eddy_reduced import FitStore, ReducedStep, level_times, reduced_step
from .gap import field_dp_along, gap_pressure, has_gap_fluid, lagged_field_dp
from .response import StepResponse, time_constant
from .spec import EvalSpec, given_or_parsed


def eddy_current_model(design: Design, spec: EvalSpec | None = None,
                       conductivity: Mapping[str, float] | None = None,
                       settings: SolverSettings | None = None) -> TransientModel:
    """The transient model of `design` with its gap pressure at the response flow.

    σ (S/m) per region is `conductivity` when given, else the config's
    ``response.steel_conductivity_MS_m`` for every steel region, else each material's.
    `settings` default to the design's.
    """
    fluid = has_gap_fluid(design)  # without one the config needs no evaluator sections
    if fluid or conductivity is None:
        spec = given_or_parsed(design, spec)
    sigma = steel_conductivity(design, spec.response.steel_conductivity) if conductivity is None else conductivity
    return transient_model(design.geometry, design.materials, settings or design.settings, sigma, name=design.name,
                           gap_pressure=gap_pressure(design, spec) if fluid else None,
                           response_flow=spec.hydraulics.response_flow if fluid else math.nan)


def reduced_eddy_model(design: Design, spec: EvalSpec) -> TransientModel:
    """The transient model a reduced evaluation runs on: `eddy_current_model` on the grid of
    ``response.reduced_grid_mm`` (h_max) when the config gives one, else on the design's."""
    h_max = spec.response.reduced_grid
    if h_max is None:
        return eddy_current_model(design, spec)
    settings = replace(design.settings, grid=replace(design.settings.grid, h_max=h_max))
    return eddy_current_model(design, spec, settings=settings)


def steel_conductivity(design: Design, sigma: float | None) -> dict[str, float]:
    """σ overrides (S/m) by region: `sigma` for every steel region, none when `sigma` is None."""
    if sigma is None:
        return {}
    return {r.name: sigma for r in design.geometry.regions if design.materials[r.material].kind == "steel"}


def simulate_step(
    design: Design,
    voltages: Mapping[str, float],
    duration: float,
    *,
    conductivity: Mapping[str, float] | None = None,
    **step_options: Any,
) -> TransientResult:
    """Discretise `design` (`eddy_current_model`, σ overrides `conductivity` by region) and step it.

    Voltages in V, `duration` in s; `step_options` are `TransientModel.step`'s
    (currents, flow, steps, switch_off, idle, keep_fields, …). Build the model
    once with `eddy_current_model` to run several steps on it.
    """
    model = eddy_current_model(design, conductivity=conductivity or {})
    return model.step(voltages, duration, **step_options)


def transient_step_response(result: TransientResult) -> StepResponse:
    """The coil currents of a transient run as the evaluator's `StepResponse`."""
    return StepResponse(result.t, result.currents, result.coil_names, result.driven, result.steady_currents)


@dataclass(frozen=True)
class ReducedSupplyStep:
    """One coil's supply step through the reduced eddy-current model (`eddy_reduced`), arrays on `response.t`."""

    response: StepResponse  # currents (A); idle coils open, at 0 A
    gap_h: np.ndarray  # A/m, active-segment mean: the table's steady value × the fitted progress
    field_dp: np.ndarray | None  # Pa at the response flow through the configured lags (None unless asked)
    steady_field_dp: float  # Pa, quasi-static at the steady currents (nan unless asked)
    quasi_static_pressure_times: tuple[float, float]  # s, (t63, t95) of the quasi-static ΔP
    l_over_r: float  # s, the table's secant λ/i at the steady current over the loop resistance
    times: dict[str, tuple[float, float]]  # "current", "field" → (t63, t95) in s


def reduced_supply_step(design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str,
                        model: TransientModel, store: FitStore, voltages: Mapping[str, float], duration: float,
                        pressure: bool = True) -> ReducedSupplyStep | None:
    """A supply step (V) of one coil through the fitted network; None where the solver must run instead.

    The gap |H| profile for the pressure (`pressure`) is the table's at the
    current whose static active-segment |H| equals the reduced field at that
    instant (the field's lag behind the current, read through the table); a
    table whose axis for the coil does not span 0 … its steady current (a
    score's sub-grid) cannot give it, so such a step returns None too.
    """
    step = reduced_step(store, model, design, voltages, duration)
    if step is None:
        return None
    names = table.coil_names
    coil = next(iter(voltages))
    k = names.index(coil)
    pressure = pressure and has_gap_fluid(design)
    axis = table.axes[k]
    if pressure and (len(axis) < 2 or axis[0] > 0.0 or axis[-1] < step.steady_current * (1 - 1e-9)):
        return None
    currents = np.zeros((len(step.t), len(names)))
    currents[:, k] = step.current
    steady = np.zeros(len(names))
    steady[k] = step.steady_current
    resp = StepResponse(step.t, currents, names, (coil,), steady)
    h_end = _active_h(table, probe, steady)
    times = {"current": level_times(step.t, step.current / step.steady_current),
             "field": level_times(step.t, step.progress)}
    c = design.geometry.coils[k]
    sub = table.slice({n: 0.0 for n in names if n != coil})
    l_over_r = time_constant(sub, coil, step.steady_current, c.resistance, c.source_resistance)
    field_dp, steady_dp, quasi = None, math.nan, (math.nan, math.nan)
    if pressure:
        lagged = StepResponse(step.t, _field_currents(table, probe, k, step), names, (coil,), steady)
        flow = spec.hydraulics.response_flow
        qs = field_dp_along(table, lagged, spec, annulus, probe, flow)
        steady_dp = float(qs[-1])
        quasi = level_times(step.t, (qs - qs[0]) / (steady_dp - qs[0])) if steady_dp != qs[0] else quasi
        field_dp = lagged_field_dp(spec, annulus, table, probe, flow, step.t, qs, steady)
    return ReducedSupplyStep(resp, h_end * step.progress, field_dp, steady_dp, quasi, l_over_r, times)


def _active_h(table: Table, probe: str, currents: np.ndarray) -> float:
    """The table's mean |H| over the active segments (A/m) at coil currents (A)."""
    names = [n for n in table.quantities if n.startswith(f"{probe}.active_H[")] or [f"{probe}.mean_H"]
    return float(np.mean([table.interpolate(n, list(currents)) for n in names]))


def _field_currents(table: Table, probe: str, k: int, step: ReducedStep, samples: int = 201) -> np.ndarray:
    """(n_t, N) currents whose static field is the reduced field at each instant: coil k's only."""
    i_end = step.steady_current
    grid = np.linspace(0.0, i_end, samples)
    h = np.array([_active_h(table, probe, np.eye(len(table.coil_names))[k] * i) for i in grid])
    if np.any(np.diff(h) <= 0):
        raise MrvalveError(f"the table's gap field does not rise with coil {table.coil_names[k]!r}'s current")
    out = np.zeros((len(step.t), len(table.coil_names)))
    out[:, k] = np.interp(np.clip(step.progress, 0.0, 1.0) * h[-1], h, grid)
    return out
