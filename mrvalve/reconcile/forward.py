"""The model's prediction of each measurement, from a config.

This is the evaluator's physics run at the measured conditions: the
lookup table gives the gap field and the coils' λ(i); the pressure model,
the step response (lumped, or the eddy-current solver when the config says
so) and the pressure lags (hydraulics.dynamics) turn them into what a rig
records. Tables are cached by the parts of the config the field depends on,
so fitting a hydraulic or circuit effect never re-solves the field.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from functools import singledispatch
from pathlib import Path

import numpy as np

from ..design import MAGNETIC_SECTIONS, Design, config_hash
from ..errors import MrvalveError
from ..evaluation.gap import (
    gap_annulus,
    lagged_field_dp,
    pressure_drop_for,
    profile_field_dp,
    step_field_dp,
    supply_step,
)
from ..evaluation.spec import EvalSpec, eval_spec
from ..hydraulics.annulus import Annulus
from ..io.config import design_from_dict
from ..solve import point_solver
from ..tables import Table, build_table, cached_table
from ..tables.grid import REVERSE_REACH
from .measured import CurrentStep, FieldCurve, FlowCurve, Measurement, PressureStep, Static, Step

TRANSIENT_STEPS = 40  # time steps of an eddy-current run (geometric from 1 µs): t63 within 1 % of 90 steps
CURRENT_MARGIN = 1.3  # table reach beyond the largest measured or steady current
POSITIVE_POINTS = 13  # table points from 0 A to the reach, per coil (step responses within ~0.6 %)
NEGATIVE_POINTS = 2  # below 0 A for valves with several coils (induced currents)


def field_hash(raw: dict) -> str:
    """Hash of what the static field depends on: the magnetic sections without coil temperatures, supplies
    and material conductivities."""
    magnetic = copy.deepcopy({k: raw[k] for k in MAGNETIC_SECTIONS if k in raw})
    for coil in magnetic.get("coils", []):
        coil.pop("temperature_C", None)
        coil.pop("supply", None)
    for spec in (magnetic.get("materials") or {}).values():
        if isinstance(spec, dict):
            spec.pop("conductivity", None)
    return config_hash(magnetic)


@dataclass(frozen=True)
class Context:
    """One config, built: design, evaluator spec, table, gap probe name and gap annulus."""

    design: Design
    spec: EvalSpec
    table: Table
    probe: str
    annulus: Annulus


class Forward:
    """Predictions of `measurements` (in SI, the data's quantity) for any config derived from one valve."""

    def __init__(self, base: Design, measurements: Sequence[Measurement], cache_dir: str | Path | None = None):
        self.base = base
        self.measurements = tuple(measurements)
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self.axes = table_axes(base, self.measurements)
        self._tables: dict[str, Table] = {}
        self._transients: dict[tuple, object] = {}

    def context(self, raw: dict) -> Context:
        """`raw` (a config derived from the base valve) built, with its table (cached by `field_hash`)."""
        design = design_from_dict(raw, self.base.source)
        spec = eval_spec(design)
        probe = design.geometry.probes[0].name
        return Context(design, spec, self.table(design), probe,
                       gap_annulus(design, spec.hydraulics.extra_length, probe))

    def table(self, design: Design) -> Table:
        """The lookup table of `design` on `axes`, built once per `field_hash` (and kept in `cache_dir`)."""
        key = field_hash(design.raw)
        if key not in self._tables:
            self._tables[key], _ = cached_table(design, self.cache_dir,
                                                lambda: build_table(design, point_solver(design), self.axes), key)
        return self._tables[key]

    def predict(self, raw: dict, which: Sequence[int] | None = None) -> dict[int, np.ndarray]:
        """Model values at each measurement's points (Pa, A or A/m), by measurement index.

        Steps with the same supply voltages and length share one simulation.
        """
        ctx = self.context(raw)
        which = range(len(self.measurements)) if which is None else which
        steps: dict[tuple, float | None] = {}  # step key → flow of its shared run (the first pressure step's)
        for k in which:
            wants = _shared_run(self.measurements[k])
            if wants is not None:
                key, flow = wants
                if key not in steps or (flow is not None and steps[key] is None):
                    steps[key] = flow
        runs = {key: self._step(ctx, dict(key[0]), key[1], flow) for key, flow in steps.items()}
        return {k: _predicted(self.measurements[k], self, ctx, runs) for k in which}

    def _step(self, ctx: Context, voltages: dict[str, float], duration: float, flow: float | None) -> Run:
        """(t s, currents (n, N) A, total ΔP Pa at `flow` or None, flow m³/s) after the supply step."""
        if ctx.spec.response.model == "transient":
            return (*self._transient_step(ctx, voltages, duration, flow), flow)
        return (*_lumped_step(ctx, voltages, duration, flow), flow)

    def _transient_step(self, ctx: Context, voltages, duration, flow):
        """The eddy-current run, cached by what it depends on; the pressure is worked out from its gap profiles."""
        from ..evaluation.transient import eddy_current_model

        coils = ctx.design.geometry.coils
        key = (field_hash(ctx.design.raw), config_hash(ctx.design.raw.get("materials") or {}),
               ctx.spec.response.steel_conductivity, tuple(sorted(voltages.items())), duration,
               tuple((c.resistance, c.source_resistance) for c in coils))
        if key not in self._transients:
            model = eddy_current_model(ctx.design, ctx.spec)
            run = model.step(voltages, duration * (1 + 1e-9), flow=ctx.spec.hydraulics.response_flow,
                             steps=TRANSIENT_STEPS, idle="diode")
            if len(self._transients) > 64:
                self._transients.clear()
            self._transients[key] = run
        tr = self._transients[key]
        if flow is None:
            return tr.t, tr.currents, None
        quasi_static = profile_field_dp(ctx.spec, ctx.annulus, flow, tr.gap_z, tr.gap_profile)
        field = lagged_field_dp(ctx.spec, ctx.annulus, ctx.table, ctx.probe, flow, tr.t, quasi_static,
                                tr.steady_currents)
        return tr.t, tr.currents, _off_state(ctx, flow) + field


Run = tuple[np.ndarray, np.ndarray, np.ndarray | None, float | None]  # see Forward._step


def _step_key(m: Step) -> tuple:
    """What a step's simulation depends on besides the config: the voltages (V) and the duration (s)."""
    return tuple(sorted(m.voltages.items())), float(m.t[-1])


@singledispatch
def _shared_run(m: Measurement) -> tuple[tuple, float | None] | None:
    """(step key, flow m³/s or None) of the step simulation `m` reads; None for a static measurement."""
    return None


@_shared_run.register
def _(m: CurrentStep) -> tuple[tuple, float | None]:
    return _step_key(m), None


@_shared_run.register
def _(m: PressureStep) -> tuple[tuple, float | None]:
    return _step_key(m), m.flow


@singledispatch
def _predicted(m: Measurement, forward: Forward, ctx: Context, runs: dict[tuple, Run]) -> np.ndarray:
    """The model's values at `m`'s points (its SI unit), from `runs` (by step key) for steps."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@_predicted.register
def _(m: FlowCurve, forward: Forward, ctx: Context, runs: dict[tuple, Run]) -> np.ndarray:
    return _flow_curve(ctx, m)


@_predicted.register
def _(m: FieldCurve, forward: Forward, ctx: Context, runs: dict[tuple, Run]) -> np.ndarray:
    return np.array([gap_field(ctx.table, ctx.probe, i) for i in m.currents])


@_predicted.register
def _(m: CurrentStep, forward: Forward, ctx: Context, runs: dict[tuple, Run]) -> np.ndarray:
    t, currents, _, _ = runs[_step_key(m)]
    return np.interp(m.t, t, currents[:, ctx.table.coil_names.index(m.coil)])


@_predicted.register
def _(m: PressureStep, forward: Forward, ctx: Context, runs: dict[tuple, Run]) -> np.ndarray:
    t, _, dp, flow = runs[_step_key(m)]
    if flow != m.flow:  # another flow than the shared run's: its own run
        t, _, dp, _ = forward._step(ctx, m.voltages, float(m.t[-1]), m.flow)
    return np.interp(m.t, t, dp)


def _lumped_step(ctx: Context, voltages: dict[str, float], duration: float, flow: float | None):
    """(t s, currents (n, N) A, total ΔP Pa at `flow` or None) of the lumped step response on the table."""
    sub, resp = supply_step(ctx.design, ctx.table, voltages, duration * (1 + 1e-9))
    currents = np.zeros((len(resp.t), len(ctx.design.geometry.coils)))
    for j, name in enumerate(sub.coil_names):
        currents[:, ctx.table.coil_names.index(name)] = resp.currents[:, j]
    if flow is None:
        return resp.t, currents, None
    return resp.t, currents, _off_state(ctx, flow) + step_field_dp(ctx.spec, ctx.annulus, sub, ctx.probe, flow, resp)


def _off_state(ctx: Context, flow: float) -> float:
    """ΔP (Pa) at `flow` with no field: viscous part plus offset."""
    z, h = ctx.table.profile(ctx.probe, [0.0] * len(ctx.table.coil_names))
    drop = pressure_drop_for(ctx.spec, ctx.annulus, flow, z, np.zeros_like(h))
    return float(drop.total[0] - drop.field[0])


def _flow_curve(ctx: Context, m: FlowCurve) -> np.ndarray:
    """Total ΔP (Pa) at each row's flow and coil currents, one pressure-model call per current setting."""
    out = np.empty(len(m.flow))
    settings, index = np.unique(m.currents, axis=0, return_inverse=True)
    for k, currents in enumerate(settings):
        rows = np.nonzero(index.ravel() == k)[0]
        z, h = ctx.table.profile(ctx.probe, _inside(ctx.table, currents))
        out[rows] = pressure_drop_for(ctx.spec, ctx.annulus, m.flow[rows], z, h).total
    return out


def gap_field(table: Table, probe: str, currents) -> float:
    """Mean gap |H| (A/m) over the active segments (the probe mean without them) at the currents (A)."""
    names = [n for n in table.quantities if n.startswith(f"{probe}.active_H[")] or [f"{probe}.mean_H"]
    point = _inside(table, currents)
    return float(np.mean([table.interpolate(n, point) for n in names]))


def _inside(table: Table, currents) -> list[float]:
    point = [float(i) for i in currents]
    for name, i, axis in zip(table.coil_names, point, table.axes, strict=True):
        if not axis[0] - 1e-12 <= i <= axis[-1] + 1e-12:
            raise MrvalveError(f"coil {name}: {i:g} A is outside the model's table ({axis[0]:g}…{axis[-1]:g} A)")
    return point


def table_axes(design: Design, measurements: Sequence[Measurement]) -> tuple[np.ndarray, ...]:
    """Current axes (A) that cover every measured current and every stepped coil's steady current."""
    coils = design.geometry.coils
    reach = np.array([c.operating_current or 0.0 for c in coils])
    for m in measurements:
        reach = np.maximum(reach, _reach(m, design))
    reach = np.where(reach > 0, reach, 1.0) * CURRENT_MARGIN
    axes = []
    for r in reach:
        positive = np.linspace(0.0, r, POSITIVE_POINTS)
        if len(coils) > 1:
            positive = np.concatenate([np.linspace(-REVERSE_REACH * r, 0.0, NEGATIVE_POINTS + 1)[:-1], positive])
        axes.append(positive)
    return tuple(axes)


@singledispatch
def _reach(m: Measurement, design: Design) -> np.ndarray:
    """The largest current (A) per coil that `m` needs the table to cover."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@_reach.register
def _(m: Static, design: Design) -> np.ndarray:
    return np.max(np.abs(m.currents), axis=0)


@_reach.register
def _(m: Step, design: Design) -> np.ndarray:
    """Each stepped coil's steady current |V|/R."""
    coils = design.geometry.coils
    names = [c.name for c in coils]
    reach = np.zeros(len(coils))
    for name, volts in m.voltages.items():
        k = names.index(name)
        reach[k] = abs(volts) / coils[k].resistance
    return reach


@_reach.register
def _(m: CurrentStep, design: Design) -> np.ndarray:
    """The steady currents, and the measured coil's largest measured current."""
    reach = _reach.dispatch(Step)(m, design)
    k = [c.name for c in design.geometry.coils].index(m.coil)
    reach[k] = max(reach[k], float(np.max(np.abs(m.current))))
    return reach
