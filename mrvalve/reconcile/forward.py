"""The model's prediction of each measurement, from a built valve (`Valve`: design and evaluator spec).

This is the evaluator's physics run at the measured conditions: the
lookup table gives the gap field and the coils' λ(i); the pressure model,
the step response (lumped, or the eddy-current solver when the config says
so) and the pressure lags (hydraulics.dynamics) turn them into what a rig
records. Tables are cached by the parts of the config the field depends on
(the valve's `field_key`) and by their current axes (a rerun with data at higher currents gets its own
table), so fitting a hydraulic or circuit effect never re-solves the field.
Eddy-current runs (eddy.py) sample the step on a grid that resolves the
lumped rise, are kept on disk in the cache folder, and along a family of
conductivities (every conductor scaled together, or the steel alone) become
the reduced model in σ from the second conductivity a fit asks for (from the
first, in a fit of the eddy-current σ alone: `Forward.sweeping`); the runs one
prediction needs are made on `workers` processes, `workers` at a time, with
`Forward.interrupt` (a search's deadline) checked between them.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import singledispatch
from pathlib import Path

import numpy as np

from ..base.errors import ConfigError, MrvalveError
from ..base.risetime import LEVELS, first_crossing
from ..case import case_of
from ..design.model import Design
from ..design.parser import design_from_dict
from ..design.solve import point_solver
from ..evaluation.gap import (
    gap_annulus,
    lagged_field_dp,
    pressure_drop_for,
    profile_field_dp,
    step_field_dp,
    supply_step,
)
from ..evaluation.spec import RESPONSE_MODELS, EvalSpec
from ..evaluation.stepmodel import step_model
from ..evaluation.transient import steel_conductivity
from ..hydraulics.annulus import Annulus
from ..tables import Table, build_table, cached_table
from ..tables.grid import REVERSE_REACH, span_axis
from ..tables.key import field_hash, table_key
from .eddy import EddyRun, SigmaFamily, digest, region_conductivity, solve_all, step_grid
from .measured import CurrentStep, FieldCurve, FlowCurve, Measurement, PressureStep, Static, Step

CURRENT_MARGIN = 1.3  # table reach beyond the largest measured or steady current
POSITIVE_POINTS = 13  # table points from 0 A to the reach, per coil (step responses within ~0.6 %)
NEGATIVE_POINTS = 2  # below 0 A for valves with several coils (induced currents)
MAX_FAMILIES = 64  # eddy-current run families kept in memory (reduced ones are never dropped)
WORKERS = 2  # processes for eddy-current runs by default (at most the CPU count)
RIPPLE_BAND = 0.02  # of a table axis' span: rows of a ΔP–flow curve this close in current share pressure calls


LUMPED, TRANSIENT = RESPONSE_MODELS  # the step models' names in a response spec
SATURATE_KEY = "saturate_at"  # fluid.yield_stress: the τy saturation (Pa) the curve is scaled to


def is_transient(spec: EvalSpec) -> bool:
    """Whether the step response is the eddy-current solver's (else the lumped one): the one place reconcile
    asks the step model."""
    return step_model(spec.response).eddy_currents


def with_transient(spec: EvalSpec, steel_conductivity: float | None) -> EvalSpec:
    """`spec` with the eddy-current step response, every steel part at `steel_conductivity` (S/m)."""
    return replace(spec, response=replace(spec.response, model=TRANSIENT, steel_conductivity=steel_conductivity))


def with_lumped(spec: EvalSpec, source: str = "<dict>") -> EvalSpec:
    """`spec` with the lumped step response (no eddy currents, the library's steel σ); a reduced eddy-current
    evaluation has no lumped form (the error the config would give, at the config `source`)."""
    if spec.response.reduced:
        raise ConfigError("response.reduced", "applies to model: transient only", source)
    return replace(spec, response=replace(spec.response, model=LUMPED, steel_conductivity=None))


@dataclass(frozen=True)
class Valve:
    """A valve as the forward model predicts it: the built design, its evaluator spec (SI) and the hash of what
    its static field depends on (`field_hash`). Changes that leave the field alone (`dataclasses.replace` on
    the spec, coils or material conductivities) keep `field_key`; `design.raw` stays the config it was parsed
    from. `yield_scale` and `saturate_at` (Pa, or None) are the config's yield-stress scaling, which the spec's
    curve no longer shows apart."""

    design: Design
    spec: EvalSpec
    field_key: str
    yield_scale: float = 1.0
    saturate_at: float | None = None


def spec_of(design: Design) -> EvalSpec:
    """The evaluator spec of `design` (validated, SI), from its case: the one place reconcile derives it."""
    return case_of(design, system=False).evaluation


def build(raw: dict, source: str = "<dict>") -> Valve:
    """`raw` (a config, mm) parsed into a `Valve`: the design parser and `spec_of`, once."""
    design = design_from_dict(raw, source)
    spec = spec_of(design)
    ys = (raw.get("fluid") or {}).get("yield_stress") or {}  # a mapping: spec_of validated it
    sat = ys.get(SATURATE_KEY)
    return Valve(design, spec, field_hash(raw), float(ys.get("scale", 1.0)), None if sat is None else float(sat))


@dataclass(frozen=True)
class Context:
    """One valve, ready to predict: design, evaluator spec, table, gap probe name, gap annulus and field key."""

    design: Design
    spec: EvalSpec
    table: Table
    probe: str
    annulus: Annulus
    field_key: str


class Forward:
    """Predictions of `measurements` (in SI, the data's quantity) for any config derived from one valve."""

    def __init__(self, base: Design, measurements: Sequence[Measurement], cache_dir: str | Path | None = None,
                 workers: int | None = None):
        self.base = base
        self.workers = min(os.cpu_count() or 1, WORKERS) if workers is None else workers
        self.measurements = tuple(measurements)
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self.axes = table_axes(base, self.measurements)
        self._tables: dict[str, Table] = {}
        self._families: dict[str, SigmaFamily] = {}
        self._grids: dict[tuple, np.ndarray] = {}
        # set while a fit varies the eddy-current σ alone: its families go reduced from the first scale, since
        # the fit's next σ would make the lattice runs anyway and a direct run of the first would be thrown away
        self.sweeping = False
        self.interrupt: Callable[[], None] | None = None  # called between waves of eddy-current runs; may raise

    def valve(self, valve: Valve | dict) -> Valve:
        """`valve`, or a config dict (derived from the base valve) parsed into one."""
        return valve if isinstance(valve, Valve) else build(valve, self.base.source)

    def eddy_scale(self, valve: Valve | dict) -> float:
        """The scale s (S/m) of `valve` in its family of every conductor scaled together: its largest σ."""
        valve = self.valve(valve)
        return max(region_conductivity(valve.design, valve.spec).values(), default=0.0)

    def context(self, valve: Valve | dict) -> Context:
        """`valve` (or a config derived from the base valve) with its table (cached by `field_key`)."""
        valve = self.valve(valve)
        design, spec = valve.design, valve.spec
        probe = design.geometry.probes[0].name
        return Context(design, spec, self.table(valve), probe, gap_annulus(design, spec.hydraulics.extra_length, probe),
                       valve.field_key)

    def table(self, valve: Valve) -> Table:
        """The lookup table of `valve` on `axes`, built once per `field_key` and axes (and kept in `cache_dir`:
        a rerun with data at other currents builds its own table)."""
        key = table_key(axes=self.axes, static_field=valve.field_key)
        design = valve.design
        if key not in self._tables:
            self._tables[key], _ = cached_table(design, self.cache_dir,
                                                lambda: build_table(design, point_solver(design), self.axes), key)
        return self._tables[key]

    def predict(self, valve: Valve | dict, which: Sequence[int] | None = None) -> dict[int, np.ndarray]:
        """Model values at each measurement's points (Pa, A or A/m), by measurement index, of `valve` (or a config
        dict, parsed first).

        Steps with the same supply voltages and length share one simulation.
        """
        ctx = self.context(valve)
        which = range(len(self.measurements)) if which is None else which
        steps: dict[tuple, float | None] = {}  # step key → flow of its shared run (the first pressure step's)
        for k in which:
            wants = _shared_run(self.measurements[k])
            if wants is not None:
                key, flow = wants
                if key not in steps or (flow is not None and steps[key] is None):
                    steps[key] = flow
        if is_transient(ctx.spec):
            self._prefetch(ctx, list(steps))
        runs = {key: self._step(ctx, dict(key[0]), key[1], flow) for key, flow in steps.items()}
        return {k: _predicted(self.measurements[k], self, ctx, runs) for k in which}

    def _step(self, ctx: Context, voltages: dict[str, float], duration: float, flow: float | None) -> Run:
        """(t s, currents (n, N) A, total ΔP Pa at `flow` or None, flow m³/s) after the supply step."""
        if is_transient(ctx.spec):
            return (*self._transient_step(ctx, voltages, duration, flow), flow)
        return (*_lumped_step(ctx, voltages, duration, flow), flow)

    def _transient_step(self, ctx: Context, voltages, duration, flow):
        """The eddy-current run (`_eddy_run`); the pressure is worked out from its gap profiles only at a flow."""
        run = self._eddy_run(ctx, voltages, duration)
        if flow is None:
            return run.t, run.currents, None
        quasi_static = profile_field_dp(ctx.spec, ctx.annulus, flow, run.gap_z, run.gap_profile)
        field = lagged_field_dp(ctx.spec, ctx.annulus, ctx.table, ctx.probe, flow, run.t, quasi_static,
                                run.steady_currents)
        return run.t, run.currents, _off_state(ctx, flow) + field

    def _eddy_run(self, ctx: Context, voltages: dict[str, float], duration: float) -> EddyRun:
        """The eddy-current step run of `ctx` on `step_grid`, from the family that serves it (`_family`)."""
        family, scale = self._family(ctx, voltages, duration)
        run = family.at(scale)
        self._share_first(ctx, voltages, duration)
        return run

    def _family(self, ctx: Context, voltages: dict[str, float], duration: float) -> tuple[SigmaFamily, float]:
        """(the family that serves `ctx`'s step, its scale s in S/m): of `_families_of`, the first whose
        reduced model serves s, else the first (a direct run); while `sweeping`, the first, reduced."""
        options = self._families_of(ctx, voltages, duration)
        if self.sweeping and options[0][1] > 0.0:
            options[0][0].reduced = True
        return next(((f, s) for f, s in options if f.eligible(s)), options[0])

    def _families_of(self, ctx: Context, voltages: dict[str, float], duration: float) -> list[tuple]:
        """The families `ctx`'s step belongs to, with its scale in each: every conductor scaled together
        (s = max σ), and the steel alone with the other conductors as they are (s = the largest steel σ).

        A family is one valve (`field_hash`), drive, duration, time grid,
        circuit (loop resistances, diode directions), σ_0 and direction d.
        """
        sigma = region_conductivity(ctx.design, ctx.spec)
        steel = set(steel_conductivity(ctx.design, 1.0))
        grid = self._grid(ctx, voltages, duration)
        base = (ctx.field_key, tuple(sorted(voltages.items())), duration, grid,
                tuple((c.resistance, c.source_resistance, math.copysign(1.0, c.supply_voltage or 1.0), repr(c.heating))
                      for c in ctx.design.geometry.coils))
        out = []
        for varied in (set(sigma), steel & set(sigma)):
            scale = max((sigma[k] for k in varied), default=0.0)
            direction = {k: sigma[k] / scale for k in varied} if scale > 0 else {}
            fixed = {k: v for k, v in sigma.items() if k not in varied}
            key = digest(*base, tuple(sorted((k, round(v, 9)) for k, v in direction.items())),
                         tuple(sorted(fixed.items())))
            if key not in self._families:
                self._forget()
                folder = self.cache_dir / "eddy" if self.cache_dir is not None else None
                self._families[key] = SigmaFamily(key, (ctx.design, ctx.spec, dict(voltages), grid, direction),
                                                  folder, fixed)
            out.append((self._families[key], scale))
        return out

    def _forget(self) -> None:
        """Past MAX_FAMILIES, drop the oldest families that never went reduced (each holds its design)."""
        direct = [k for k, f in self._families.items() if not f.reduced]
        for k in direct[:max(0, len(self._families) - MAX_FAMILIES)]:
            del self._families[k]

    def _share_first(self, ctx: Context, voltages: dict[str, float], duration: float) -> None:
        """A direct run is the first run of every family of its config."""
        options = self._families_of(ctx, voltages, duration)
        done = next((f.first[1] for f, s in options if f.first is not None and math.isclose(f.first[0], s)), None)
        for f, s in options:
            if done is not None and f.first is None and s > 0:
                f.store(("s", s), done)

    def _prefetch(self, ctx: Context, steps: Sequence[tuple]) -> None:
        """Make the solver runs the eddy-current steps `steps` (step keys) need, `workers` at a time."""
        jobs = []
        for voltages, duration in steps:
            family, scale = self._family(ctx, dict(voltages), duration)
            jobs.extend((family, label, s) for label, s in family.missing(scale))
        solve_all(jobs, self.workers, self.interrupt)
        for voltages, duration in steps:
            self._share_first(ctx, dict(voltages), duration)

    def _grid(self, ctx: Context, voltages: dict[str, float], duration: float) -> np.ndarray:
        """`step_grid` from the lumped response's 63 % / 95 % times of the driven coils (on the table)."""
        key = (id(ctx.table), tuple(sorted(voltages.items())), duration,
               tuple((c.resistance, c.source_resistance) for c in ctx.design.geometry.coils))
        if key not in self._grids:
            t, currents, _ = _lumped_step(ctx, voltages, duration, None)
            t63, t95 = [], []
            for name in voltages:
                i = currents[:, ctx.table.coil_names.index(name)]
                progress = i / i[-1] if i[-1] != 0 else np.zeros_like(i)
                t63.append(first_crossing(t, progress, LEVELS[0]))
                t95.append(first_crossing(t, progress, LEVELS[1]))
            fast = min((x for x in t63 if math.isfinite(x)), default=0.1 * duration)
            slow = max((x for x in t95 if math.isfinite(x)), default=0.3 * duration)
            self._grids[key] = step_grid(duration, min(fast, 0.1 * duration), min(slow, duration))
        return self._grids[key]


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
    """Total ΔP (Pa) at each row's flow and its own coil currents.

    Rows whose currents lie within RIPPLE_BAND of the table's span of each
    other share the pressure-model calls: one at their mean currents and,
    per coil whose current varies, two at the mean ± the largest deviation;
    each row is read off the quadratic through them (per coil). Rows at equal
    currents take one exact call.
    """
    out = np.empty(len(m.flow))
    span = np.array([a[-1] - a[0] for a in ctx.table.axes])
    bins = np.floor(np.asarray(m.currents) / (RIPPLE_BAND * span)).astype(np.int64)
    _, index = np.unique(bins, axis=0, return_inverse=True)
    for k in range(int(index.max()) + 1 if len(index) else 0):
        rows = np.nonzero(index.ravel() == k)[0]
        out[rows] = _group_drop(ctx, m.flow[rows], np.asarray(m.currents)[rows])
    return out


def _group_drop(ctx: Context, flows: np.ndarray, currents: np.ndarray) -> np.ndarray:
    """Total ΔP (Pa) of rows at `flows` (m³/s) and nearby `currents` (rows, A): quadratic per coil about the mean."""
    centre = currents.mean(axis=0)
    base = _drop_at(ctx, flows, centre)
    drop = base.copy()
    for j, axis in enumerate(ctx.table.axes):
        d = float(np.max(np.abs(currents[:, j] - centre[j])))
        if d == 0.0:
            continue
        nodes = (max(axis[0], centre[j] - d), centre[j], min(axis[-1], centre[j] + d))
        ends = [_drop_at(ctx, flows, np.where(np.arange(len(centre)) == j, x, centre)) for x in (nodes[0], nodes[2])]
        weights = _lagrange3(currents[:, j], nodes)
        drop += weights[0] * (ends[0] - base) + weights[2] * (ends[1] - base)  # Σw = 1
    return drop


def _lagrange3(x: np.ndarray, nodes: tuple[float, float, float]) -> list[np.ndarray]:
    """Weights of the quadratic through three distinct `nodes` at `x`."""
    a, b, c = nodes
    return [(x - b) * (x - c) / ((a - b) * (a - c)), (x - a) * (x - c) / ((b - a) * (b - c)),
            (x - a) * (x - b) / ((c - a) * (c - b))]


def _drop_at(ctx: Context, flows: np.ndarray, currents: np.ndarray) -> np.ndarray:
    """Total ΔP (Pa) at `flows` (m³/s) with the table's gap profile at `currents` (A)."""
    z, h = ctx.table.profile(ctx.probe, _inside(ctx.table, currents))
    return pressure_drop_for(ctx.spec, ctx.annulus, flows, z, h).total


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
    below = NEGATIVE_POINTS if len(coils) > 1 else 0
    return tuple(span_axis(r, POSITIVE_POINTS, REVERSE_REACH, below) for r in reach)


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
