"""Design evaluation: pressure drop, blocking, dynamic range and switching response from a lookup table.

Everything is read from the valve's `Table` (no field solve here): the gap
|H| profile at each coil state feeds the pressure-drop model, and the coils'
coupled, saturating flux linkages feed the step response.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import MrvalveError, MrvalveWarning
from ..hydraulics.annulus import Annulus, PressureDrop
from ..hydraulics.limits import field_saturation_flow
from ..magnetics.operating_point import wire_current_doubt
from ..risetime import LEVELS, first_crossing
from ..tables.table import Table
from .eddy_reduced import FitStore
from .gap import (
    gap_annulus,
    idle_sliced,
    lagged_field_dp,
    model_options,
    pressure_drop_for,
    step_field_dp,
    supply_step,
)
from .requirements import RequirementResult, check_requirements, score
from .response import StepResponse, along, time_constant
from .spec import CoilState, EvalSpec, eval_spec
from .stepstore import StepStore
from .transient import (
    ReducedSupplyStep,
    eddy_current_model,
    reduced_eddy_model,
    reduced_supply_step,
    transient_step_response,
)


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
class CoilStep:
    """Voltage step on one coil (or all): current, gap field and field-induced ΔP against time."""

    name: str  # coil name or "all"
    voltages: dict[str, float]  # V, the stepped supplies
    response: StepResponse
    gap_h: np.ndarray | None  # A/m along the response (None when the spec's signals leave the field out)
    field_dp: np.ndarray | None  # Pa along the response at the response flow, through the configured pressure
    # lags (None when the spec's signals leave the pressure out)
    l_over_r: float  # s, secant L/(R+Rs) at the final current
    times: dict[str, tuple[float, float]]  # signal → (t63, t95), s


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


RESPONSE_MODELS = ("lumped", "transient")
TRANSIENT_DURATION = 2.0  # s, long enough for the large coil's eddy-current tail


def evaluate(design: Design, table: Table, spec: EvalSpec | None = None, response: str | None = None,
             store: StepStore | None = None) -> Evaluation:
    """Evaluate a design from its lookup table against its configured requirements.

    `response` ``lumped`` integrates the coils' λ(i) from the table;
    ``transient`` runs the eddy-current solver (magnetics/transient.py) for
    each supply step instead, so solid-steel eddy currents are in. None takes
    the config's ``response.model`` (default lumped). `store` keeps the lumped
    steps of several coils for the next design with the same table and circuits.
    """
    spec = eval_spec(design) if spec is None else spec
    response = spec.response.model if response is None else response
    if response not in RESPONSE_MODELS:
        raise MrvalveError(f"unknown response model {response!r}; choose {' or '.join(RESPONSE_MODELS)}")
    _warn_wire_currents(design, spec.states)
    annulus = gap_annulus(design, spec.hydraulics.extra_length)
    probe = design.geometry.probes[0].name
    states = tuple(_state(design, table, spec, annulus, probe, s) for s in spec.states)
    lumped = response == "lumped"
    steps = (_steps(design, table, spec, annulus, probe, store) if lumped
             else _transient_steps(design, table, spec, annulus, probe))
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


def _steps(design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str,
           store: StepStore | None = None) -> tuple[CoilStep, ...]:
    """Supply steps on each coil alone and on all together.

    A coil that is not switched on stays open-circuit (its driver's switch is
    off and the flyback diode blocks an induced current of the other sign), so
    it carries no current and the step runs on the table sliced at 0 A for it.
    """
    coils = design.geometry.coils
    resistance = {c.name: c.resistance for c in coils}
    source = {c.name: c.source_resistance for c in coils}
    out = []
    for name, voltages in _drives(design, spec.steps):
        sub, resp = _supply_step(design, table, voltages, store)
        gap_h = _active_field(sub, resp, probe) if "field" in spec.signals else None
        field_dp = (step_field_dp(spec, annulus, sub, probe, spec.hydraulics.response_flow, resp)
                    if "pressure" in spec.signals else None)
        times = {"current": _times_of_driven(resp)} if "current" in spec.signals else {}
        times |= {signal: resp.times(values) for signal, values in (("field", gap_h), ("pressure", field_dp))
                  if values is not None}
        if name in resistance:
            final = float(resp.currents[-1, resp.coil_names.index(name)])
            l_over_r = time_constant(sub, name, final, resistance[name], source[name])
        else:
            l_over_r = float("nan")
        out.append(CoilStep(name, voltages, resp, gap_h, field_dp, l_over_r, times))
    return tuple(out)


def _supply_step(design: Design, table: Table, voltages: dict[str, float],
                 store: StepStore | None) -> tuple[Table, StepResponse]:
    """`gap.supply_step`, through `store` when there is one."""
    if store is None:
        return supply_step(design, table, voltages)
    return (idle_sliced(design, table, voltages),
            store.response(design, table, voltages, lambda: supply_step(design, table, voltages)[1]))


def _drives(design: Design, steps: tuple[str, ...] | None = None) -> list[tuple[str, dict[str, float]]]:
    """Each coil's supply step alone, then all of them together; only those named in `steps` unless it is None."""
    drives = [(c.name, {c.name: c.supply_voltage}) for c in design.geometry.coils if c.supply_voltage]
    if len(drives) > 1:
        drives.append(("all", {name: v for _, d in drives for name, v in d.items()}))
    return drives if steps is None else [(name, v) for name, v in drives if name in steps]


def _transient_steps(design: Design, table: Table, spec: EvalSpec, annulus: Annulus,
                     probe: str) -> tuple[CoilStep, ...]:
    """Supply steps through the eddy-current solver; idle coils sit behind their flyback diodes.

    With ``response.reduced`` a one-coil step runs through the fitted eddy-current
    network instead (`transient.reduced_supply_step`; its idle coils stay open),
    a step of several coils, or one the network does not represent, through the
    solver still; all of them on ``response.reduced_grid_mm`` when given.
    """
    reduced_mode = spec.response.reduced
    model = reduced_eddy_model(design, spec) if reduced_mode else eddy_current_model(design, spec)
    store = FitStore() if reduced_mode else None
    out = []
    for name, voltages in _drives(design, spec.steps):
        reduced = None if store is None else reduced_supply_step(
            design, table, spec, annulus, probe, model, store, voltages, TRANSIENT_DURATION,
            pressure="pressure" in spec.signals)
        if reduced is not None:
            out.append(_reduced_coil_step(name, voltages, reduced, spec))
            continue
        tr = model.step(voltages, TRANSIENT_DURATION, flow=spec.hydraulics.response_flow, idle="diode")
        field_dp = lagged_field_dp(spec, annulus, table, probe, spec.hydraulics.response_flow, tr.t, tr.field_dp,
                                   tr.steady_currents)
        currents = [tr.times[f"current.{c}"] for c in tr.driven]
        times = {
            "current": (max(t[0] for t in currents), max(t[1] for t in currents)),
            "field": tr.times["field"],
            "pressure": _pressure_times(tr.t, field_dp, tr.steady_field_dp, tr.times["pressure"], spec),
        }
        out.append(CoilStep(name, voltages, transient_step_response(tr), tr.gap_h_active, field_dp,
                            tr.l_over_r.get(name, float("nan")), times))
    return tuple(out)


def _reduced_coil_step(name: str, voltages: dict[str, float], reduced: ReducedSupplyStep,
                       spec: EvalSpec) -> CoilStep:
    """The evaluator's `CoilStep` of a reduced supply step."""
    times = dict(reduced.times)
    if reduced.field_dp is not None:
        times["pressure"] = _pressure_times(reduced.response.t, reduced.field_dp, reduced.steady_field_dp,
                                            reduced.quasi_static_pressure_times, spec)
    return CoilStep(name, voltages, reduced.response, reduced.gap_h, reduced.field_dp, reduced.l_over_r, times)


def _pressure_times(t: np.ndarray, field_dp: np.ndarray, steady: float, quasi_static: tuple[float, float],
                    spec: EvalSpec) -> tuple[float, float]:
    """(t63, t95) of the gauge's field ΔP towards its steady value `steady` (Pa)."""
    if spec.fluid.chain_time <= 0.0 and spec.hydraulics.compliance <= 0.0:
        return quasi_static
    span = steady - field_dp[0]
    if span == 0 or not np.isfinite(span):
        return (float("nan"), float("nan"))
    progress = (field_dp - field_dp[0]) / span
    return tuple(first_crossing(t, progress, level) for level in LEVELS[:2])


def _times_of_driven(resp: StepResponse) -> tuple[float, float]:
    """63/95 % times of the slowest driven coil's current."""
    worst = (0.0, 0.0)
    for name in resp.driven:
        t = resp.times(resp.currents[:, resp.coil_names.index(name)])
        worst = (max(worst[0], t[0]), max(worst[1], t[1]))
    return worst


def _active_field(table: Table, resp: StepResponse, probe: str) -> np.ndarray:
    names = [n for n in table.quantities if n.startswith(f"{probe}.active_H[")] or [f"{probe}.mean_H"]
    return np.mean([along(table, resp, n) for n in names], axis=0)


