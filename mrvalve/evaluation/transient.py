"""The eddy-current solver applied to a design: its gap pressure and steel conductivity from the config.

`magnetics.transient` solves fields and circuits only; this module hands it the
evaluator's pressure model (`gap.gap_pressure`) and the configured σ, and turns
its result into the evaluator's `StepResponse`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from ..design import Design
from ..magnetics.fd import FdSettings
from ..magnetics.transient import TransientModel, TransientResult, transient_model
from .gap import gap_pressure, has_gap_fluid
from .response import StepResponse
from .spec import EvalSpec, eval_spec


def eddy_current_model(design: Design, spec: EvalSpec | None = None,
                       conductivity: Mapping[str, float] | None = None,
                       settings: FdSettings | None = None) -> TransientModel:
    """The transient model of `design` with its gap pressure at the response flow.

    σ (S/m) per region is `conductivity` when given, else the config's
    ``response.steel_conductivity_MS_m`` for every steel region, else each material's.
    `settings` default to the design's.
    """
    fluid = has_gap_fluid(design)  # without one the config needs no evaluator sections
    if spec is None and (fluid or conductivity is None):
        spec = eval_spec(design)
    sigma = steel_conductivity(design, spec.response.steel_conductivity) if conductivity is None else conductivity
    return transient_model(design.geometry, design.materials, settings or design.settings, sigma, name=design.name,
                           gap_pressure=gap_pressure(design, spec) if fluid else None,
                           response_flow=spec.hydraulics.response_flow if fluid else math.nan)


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
