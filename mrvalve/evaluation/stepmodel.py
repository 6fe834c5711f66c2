"""The step-response models: how a supply step's currents, gap field and field ΔP are computed.

`step_model(response_spec)` picks one, once, from the config's ``response`` section:

- `LumpedSteps` integrates the coils' coupled, saturating λ(i) from the lookup table (no eddy currents);
- `TransientSteps` runs the eddy-current solver (magnetics/transient.py) for each step;
- `ReducedSteps` runs a one-coil step through the fitted eddy-current network (eddy_reduced.py) and the
  rest through the solver.

Callers dispatch on the model's methods and attributes instead of on the ``response.model`` string.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar, Protocol

import numpy as np

from ..base.errors import MrvalveError
from ..base.risetime import LEVELS, first_crossing
from ..design.model import Design
from ..hydraulics.annulus import Annulus
from ..tables.table import Table
from .eddy_reduced import FitStore
from .gap import idle_sliced, lagged_field_dp, step_field_dp, supply_step
from .response import StepResponse, along, time_constant
from .spec import RESPONSE_MODELS, EvalSpec, ResponseSpec
from .stepstore import StepStore
from .transient import (
    ReducedSupplyStep,
    eddy_current_model,
    reduced_eddy_model,
    reduced_supply_step,
    transient_step_response,
)

TRANSIENT_DURATION = 2.0  # s, long enough for the large coil's eddy-current tail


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


class StepModel(Protocol):
    """A step-response model: the supply steps of an evaluation and the valve's switching lag."""

    name: ClassVar[str]  # the config's response.model: lumped | transient
    label: ClassVar[str]  # what a report calls it
    eddy_currents: ClassVar[bool]  # True when it runs the eddy-current solver (needs steel conductivities)
    steady_only: ClassVar[bool]  # True when a step reads the lookup table only at its steady currents

    def steps(self, design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str,
              store: StepStore | None = None) -> tuple[CoilStep, ...]:
        """The supply steps `spec.steps` names (each coil alone, then all, by default)."""
        ...

    def pressure_lag(self, design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str,
                     coil: str) -> float:
        """s: 63 % time of the field-induced ΔP after a supply step on `coil` alone."""
        ...


@dataclass(frozen=True)
class LumpedSteps:
    """The coils' λ(i) from the table, integrated: no eddy currents. `store` keeps the steps for reuse."""

    name: ClassVar[str] = "lumped"
    label: ClassVar[str] = "lumped λ(i) from the table"
    eddy_currents: ClassVar[bool] = False
    steady_only: ClassVar[bool] = False

    def steps(self, design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str,
              store: StepStore | None = None) -> tuple[CoilStep, ...]:
        """The lumped supply steps (`_steps`)."""
        return _steps(design, table, spec, annulus, probe, store)

    def pressure_lag(self, design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str,
                     coil: str) -> float:
        """s: 63 % time of the lumped step's field ΔP at the response flow."""
        c = next(c for c in design.geometry.coils if c.name == coil)
        sub, resp = supply_step(design, table, {coil: c.supply_voltage})
        return float(resp.times(step_field_dp(spec, annulus, sub, probe, spec.hydraulics.response_flow, resp))[0])


@dataclass(frozen=True)
class TransientSteps:
    """Every supply step through the eddy-current solver (`store` is not used)."""

    name: ClassVar[str] = "transient"
    label: ClassVar[str] = "eddy-current solver"
    eddy_currents: ClassVar[bool] = True
    steady_only: ClassVar[bool] = True

    def steps(self, design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str,
              store: StepStore | None = None) -> tuple[CoilStep, ...]:
        """The eddy-current supply steps (`_transient_steps`)."""
        return _transient_steps(design, table, spec, annulus, probe, network=False)

    def pressure_lag(self, design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str,
                     coil: str) -> float:
        """s: 63 % time of the eddy-current solver's field ΔP at the response flow, through the configured lags."""
        c = next(c for c in design.geometry.coils if c.name == coil)
        flow = spec.hydraulics.response_flow
        tr = eddy_current_model(design, spec).step({coil: c.supply_voltage}, TRANSIENT_DURATION, flow=flow,
                                                   idle="diode")
        if spec.fluid.chain_time <= 0.0 and spec.hydraulics.compliance <= 0.0:
            return float(tr.times["pressure"][0])
        dp = lagged_field_dp(spec, annulus, table, probe, flow, tr.t, tr.field_dp, tr.steady_currents)
        return float(first_crossing(tr.t, (dp - dp[0]) / (tr.steady_field_dp - dp[0]), LEVELS[0]))


@dataclass(frozen=True)
class ReducedSteps(TransientSteps):
    """One-coil steps through the fitted eddy-current network, the others through the solver; the
    switching lag through the solver (as `TransientSteps`)."""

    label: ClassVar[str] = "fitted eddy-current network (one coil), solver (several)"

    def steps(self, design: Design, table: Table, spec: EvalSpec, annulus: Annulus, probe: str,
              store: StepStore | None = None) -> tuple[CoilStep, ...]:
        """The reduced supply steps (`_transient_steps` with the fitted network)."""
        return _transient_steps(design, table, spec, annulus, probe, network=True)


def step_model(response: ResponseSpec) -> StepModel:
    """The step model of a validated ``response`` section: lumped, transient, or transient with ``reduced``."""
    if response.model == LumpedSteps.name:
        return LumpedSteps()
    if response.model == TransientSteps.name:
        return ReducedSteps() if response.reduced else TransientSteps()
    raise MrvalveError(f"unknown response model {response.model!r}; choose {' or '.join(RESPONSE_MODELS)}")


def named_step_model(name: str | None, response: ResponseSpec) -> StepModel:
    """The step model a command line's ``--response`` name (lumped | transient) picks over the config's
    `response` (None: the config's own); transient keeps the config's ``reduced``."""
    if name is None:
        return step_model(response)
    if name not in RESPONSE_MODELS:
        raise MrvalveError(f"unknown response model {name!r}; choose {' or '.join(RESPONSE_MODELS)}")
    return step_model(replace(response, model=name))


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
                     probe: str, network: bool) -> tuple[CoilStep, ...]:
    """Supply steps through the eddy-current solver; idle coils sit behind their flyback diodes.

    With `network` (``response.reduced``) a one-coil step runs through the fitted eddy-current
    network instead (`transient.reduced_supply_step`; its idle coils stay open),
    a step of several coils, or one the network does not represent, through the
    solver still; all of them on ``response.reduced_grid_mm`` when given.
    """
    model = reduced_eddy_model(design, spec) if network else eddy_current_model(design, spec)
    store = FitStore() if network else None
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


