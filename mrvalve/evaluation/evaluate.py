"""Design evaluation: pressure drop, blocking, dynamic range and switching response from a lookup table.

Everything is read from the valve's `Table` (no field solve here): the gap
|H| profile at each coil state feeds the pressure-drop model, and the coils'
coupled, saturating flux linkages feed the step response (the configured step model, `stepmodel`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..base.errors import MrvalveWarning
from ..design.model import Design
from ..hydraulics.annulus import Annulus, PressureDrop
from ..hydraulics.limits import field_saturation_flow
from ..magnetics.operating_point import wire_current_doubt
from ..tables.table import Table
from .gap import gap_annulus, model_options, pressure_drop_for
from .requirements import RequirementResult, check_requirements, score
from .spec import CoilState, EvalSpec, given_or_parsed
from .stepmodel import CoilStep, StepModel, named_step_model
from .stepstore import StepStore


@dataclass(frozen=True)
class StateResult:
    """ΔP(Q) and gap field at one coil state."""

    state: CoilState
    flows: np.ndarray  # m³/s
    dp: PressureDrop  # Pa, per flow
    gap_h_active: float  # A/m, mean over the active segments
    gap_h_mean: float  # A/m, mean along the whole probe
    power: float  # W, Σ I²R
    blocking_dp: float  # Pa at the blocking flow
    blocking_field_dp: float  # Pa, its field-induced part, integrated along the |H| profile
    field_dp_uniform: float  # Pa, the same with one mean |H| over the whole probe
    saturation_flow: float  # m³/s, see hydraulics.field_saturation_flow


@dataclass(frozen=True)
class Evaluation:
    valve: str
    annulus: Annulus
    states: tuple[StateResult, ...]
    steps: tuple[CoilStep, ...]
    requirements: tuple[RequirementResult, ...]
    feasible: bool
    score: float

    def state(self, name: str) -> StateResult:
        for s in self.states:
            if s.state.name == name:
                return s
        raise KeyError(name)

    def step(self, name: str) -> CoilStep:
        for s in self.steps:
            if s.name == name:
                return s
        raise KeyError(name)


def evaluate(design: Design, table: Table, spec: EvalSpec | None = None, response: str | StepModel | None = None,
             store: StepStore | None = None, annulus: Annulus | None = None) -> Evaluation:
    """Evaluate a design from its lookup table against its configured requirements.

    `response` is the step model (`stepmodel.step_model`), or its name: ``lumped``
    integrates the coils' λ(i) from the table; ``transient`` runs the eddy-current
    solver for each supply step instead, so solid-steel eddy currents are in. None
    takes the config's ``response`` section (default lumped). `spec` defaults to the
    config's (`eval_spec`), `annulus` (m) to the spec's gap. `store` keeps the lumped
    steps of several coils for the next design with the same table and circuits.
    """
    spec = given_or_parsed(design, spec)
    model = named_step_model(response, spec.response) if response is None or isinstance(response, str) else response
    _warn_wire_currents(design, spec.states)
    annulus = gap_annulus(design, spec.hydraulics.extra_length) if annulus is None else annulus
    probe = design.geometry.probes[0].name
    states = tuple(_state(design, table, spec, annulus, probe, s) for s in spec.states)
    steps = model.steps(design, table, spec, annulus, probe, store)
    results = check_requirements(design, spec, states, steps)
    return Evaluation(
        valve=design.name,
        annulus=annulus,
        states=states,
        steps=steps,
        requirements=results,
        feasible=all(r.passed for r in results),
        score=score(results),
    )


def _warn_wire_currents(design: Design, states) -> None:
    """Warn (once per coil) when a state drives a coil at a current density no wire survives.

    A table read from disk was solved elsewhere, so its own solve-time check has not spoken here.
    """
    for k, coil in enumerate(design.geometry.coils):
        message = wire_current_doubt(coil, max(abs(s.currents[k]) for s in states)) if states else None
        if message:
            warnings.warn(f"{design.source}: {message}", MrvalveWarning, stacklevel=3)


def _state(design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str, state: CoilState):
    z, h = table.profile(probe, state.currents)
    flows = spec.hydraulics.flows
    dp = pressure_drop_for(spec, annulus, flows, z, h)
    blocking = pressure_drop_for(spec, annulus, spec.hydraulics.blocking_flow, z, h)
    mean_h = table.interpolate(f"{probe}.mean_H", state.currents)  # the probe's length-weighted mean |H|
    uniform = pressure_drop_for(spec, annulus, spec.hydraulics.blocking_flow, z, np.full_like(h, mean_h))
    actives = [n for n in table.quantities if n.startswith(f"{probe}.active_H[")]
    active = np.mean([table.interpolate(n, state.currents) for n in actives]) if actives else float("nan")
    power = sum(i**2 * c.resistance for i, c in zip(state.currents, design.geometry.coils, strict=True))
    return StateResult(
        state=state,
        flows=flows,
        dp=dp,
        gap_h_active=float(active),
        gap_h_mean=mean_h,
        power=float(power),
        blocking_dp=float(blocking.total[0]),
        blocking_field_dp=float(blocking.field[0]),
        field_dp_uniform=float(uniform.field[0]),
        saturation_flow=float(field_saturation_flow(spec.hydraulics.model, annulus, z, h, spec.fluid.yield_stress,
                                                    spec.fluid.viscosity_law, **model_options(spec))),
    )
