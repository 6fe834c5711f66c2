"""The model's prediction of each measurement, from a config.

This is the evaluator's physics run at the measured conditions: the
lookup table gives the gap field and the coils' λ(i); the pressure model,
the step response (lumped, or the eddy-current solver when the config says
so) and the pressure lags (pressuredynamics) turn them into what a rig
records. Tables are cached by the parts of the config the field depends on,
so fitting a hydraulic or circuit effect never re-solves the field.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..design import MAGNETIC_SECTIONS, Design, config_hash
from ..errors import MrvalveError
from ..evaluation.evaluate import field_dp_along, gap_annulus, lagged_field_dp, pressure_drop_for
from ..evaluation.response import step_response
from ..evaluation.spec import EvalSpec, eval_spec
from ..hydraulics.annulus import Annulus
from ..io.config import design_from_dict
from ..solve import point_solver
from ..tables.table import Table, build_table, load_table, save_table
from .measured import CurrentStep, FieldCurve, FlowCurve, Measurement, PressureStep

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
    """One config, built: design, evaluator spec, table and gap annulus."""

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
        design = design_from_dict(raw, self.base.source)
        spec = eval_spec(design)
        probe = design.geometry.probes[0].name
        return Context(design, spec, self.table(design), probe,
                       gap_annulus(design, spec.hydraulics.extra_length, probe))

    def table(self, design: Design) -> Table:
        key = field_hash(design.raw)
        if key not in self._tables:
            self._tables[key] = self._cached_table(design, key)
        return self._tables[key]

    def _cached_table(self, design: Design, key: str) -> Table:
        folder = self.cache_dir / key[:20] if self.cache_dir is not None else None
        if folder is not None and (folder / "table.json").exists():
            return load_table(folder)
        table = build_table(design, point_solver(design), self.axes)
        if folder is not None:
            save_table(table, folder)
        return table

    def predict(self, raw: dict, which: Sequence[int] | None = None) -> dict[int, np.ndarray]:
        """Model values at each measurement's points (Pa, A or A/m), by measurement index.

        Steps with the same supply voltages and length share one simulation.
        """
        ctx = self.context(raw)
        which = range(len(self.measurements)) if which is None else which
        steps = {}
        for k in which:
            m = self.measurements[k]
            if isinstance(m, CurrentStep | PressureStep):
                key = _step_key(m)
                flow = m.flow if isinstance(m, PressureStep) else None
                if key not in steps or (flow is not None and steps[key] is None):
                    steps[key] = flow
        runs = {key: self._step(ctx, dict(key[0]), key[1], flow) for key, flow in steps.items()}
        out = {}
        for k in which:
            m = self.measurements[k]
            if isinstance(m, FlowCurve):
                out[k] = _flow_curve(ctx, m)
            elif isinstance(m, FieldCurve):
                out[k] = np.array([gap_field(ctx.table, ctx.probe, i) for i in m.currents])
            else:
                t, currents, dp, flow = runs[_step_key(m)]
                if isinstance(m, CurrentStep):
                    out[k] = np.interp(m.t, t, currents[:, ctx.table.coil_names.index(m.coil)])
                elif flow == m.flow:
                    out[k] = np.interp(m.t, t, dp)
                else:  # another flow than the shared run's: its own run
                    t, _, dp, _ = self._step(ctx, m.voltages, float(m.t[-1]), m.flow)
                    out[k] = np.interp(m.t, t, dp)
        return out

    def _step(self, ctx: Context, voltages: dict[str, float], duration: float, flow: float | None):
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
        quasi_static = np.array([pressure_drop_for(ctx.spec, ctx.annulus, flow, tr.gap_z, h).field[0]
                                 for h in tr.gap_profile])
        field = lagged_field_dp(ctx.spec, ctx.annulus, ctx.table, ctx.probe, flow, tr.t, quasi_static,
                                tr.steady_currents)
        return tr.t, tr.currents, _off_state(ctx, flow) + field


def _step_key(m: CurrentStep | PressureStep) -> tuple:
    return tuple(sorted(m.voltages.items())), float(m.t[-1])


def _lumped_step(ctx: Context, voltages: dict[str, float], duration: float, flow: float | None):
    coils = ctx.design.geometry.coils
    sub = ctx.table.slice({c.name: 0.0 for c in coils if c.name not in voltages})
    keep = sub.coil_names
    resp = step_response(sub, voltages, resistance={c.name: c.resistance for c in coils if c.name in keep},
                         source_resistance={c.name: c.source_resistance for c in coils if c.name in keep},
                         duration=duration * (1 + 1e-9))
    currents = np.zeros((len(resp.t), len(coils)))
    for j, name in enumerate(keep):
        currents[:, ctx.table.coil_names.index(name)] = resp.currents[:, j]
    if flow is None:
        return resp.t, currents, None
    quasi_static = field_dp_along(sub, resp, ctx.spec, ctx.annulus, ctx.probe, flow)
    field = lagged_field_dp(ctx.spec, ctx.annulus, sub, ctx.probe, flow, resp.t, quasi_static, resp.currents[-1])
    return resp.t, currents, _off_state(ctx, flow) + field


def _off_state(ctx: Context, flow: float) -> float:
    """ΔP (Pa) at `flow` with no field: viscous part plus offset."""
    z, h = ctx.table.profile(ctx.probe, [0.0] * len(ctx.table.coil_names))
    drop = pressure_drop_for(ctx.spec, ctx.annulus, flow, z, np.zeros_like(h))
    return float(drop.total[0] - drop.field[0])


def _flow_curve(ctx: Context, m: FlowCurve) -> np.ndarray:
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
    names = [c.name for c in coils]
    reach = np.array([c.operating_current or 0.0 for c in coils])
    for m in measurements:
        if isinstance(m, FlowCurve | FieldCurve):
            reach = np.maximum(reach, np.max(np.abs(m.currents), axis=0))
        else:
            for name, volts in m.voltages.items():
                k = names.index(name)
                reach[k] = max(reach[k], abs(volts) / coils[k].resistance)
            if isinstance(m, CurrentStep):
                reach[names.index(m.coil)] = max(reach[names.index(m.coil)], float(np.max(np.abs(m.current))))
    reach = np.where(reach > 0, reach, 1.0) * CURRENT_MARGIN
    axes = []
    for r in reach:
        positive = np.linspace(0.0, r, POSITIVE_POINTS)
        if len(coils) > 1:
            positive = np.concatenate([np.linspace(-0.25 * r, 0.0, NEGATIVE_POINTS + 1)[:-1], positive])
        axes.append(positive)
    return tuple(axes)
