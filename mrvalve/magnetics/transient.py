"""Transient eddy-current solver: voltage-driven coils and induced currents in solid steel.

Physics
-------
In the r–z half-plane with A = Aφ, the field obeys σ·∂A/∂t + ∇×(ν∇×A) = J.
With the static solver's unknown ψ = r·A, its grid and its bilinear
interpolation in (s = r², z), the weak form of the induced-current term is

    ∫σ·(ψ̇/r)·(δψ/r)·2πr dr dz = π∫∫σ·ψ̇·δψ/s ds dz,

one 4×4 block σ_c·M_c per cell (`discretise.eddy_mass`), assembled into the
free-node matrix M. σ comes from each cell's material (`Material.conductivity`),
except in coil windings: stranded wire carries no eddy current. Any region can
be given another σ, e.g. 0 for a laminated part. The semi-discrete equations
are

    M·ψ̇ + g(ψ) = Σ_k f_k·i_k,      g(ψ) = Σ_c ν_c(B²_c)·G_c·ψ_c  (the static solver's),
    e_k = R_k·i_k + dλ_k/dt,          λ_k = f_kᵀψ,

with R_k the whole loop resistance (winding + source or switch-off resistor)
and e_k the source voltage. ψ̇ᵀMψ̇ = ∫σE²dV is the eddy Joule power, so the
source power Σe·i splits exactly into Σ R i², eddy loss and the rate of change
of the stored energy Σ V_c·w(B²_c).

Time stepping
-------------
Variable-step BDF2 (backward Euler on the first step of every phase, i.e. at
t = 0 and at switch-off): ψ̇_n ≈ α·ψ_n + β_n with

    α = (1 + 2ω)/((1 + ω)·h),   β_n = (−(1 + ω)·ψ_{n−1} + ω²/(1 + ω)·ψ_{n−2})/h,

h the step and ω its ratio to the previous one. The steps are fixed in
advance: they grow geometrically from `first_step`, by the one ratio that
puts exactly `steps` steps on the phase (optionally capped at `max_step`), so
the early fast current rise is resolved and the slow flux diffusion is not
over-resolved. There is no adaptive error control, so the same step
sequence gives bit-identical results. Halving every step changes the
reported 63 % / 95 % times of the dual-coil valve by ≲ 0.2 % at the defaults.

The implicit step
-----------------
Eliminating each circuit current, i_k = (e_k − f_kᵀ(α·ψ + β))/R_k, turns the
step into the minimum of a convex function of ψ alone,

    Φ(ψ) = Σ_c V_c·w_c(B²_c) + ½α·ψᵀ(M + F·R⁻¹·Fᵀ)·ψ − bᵀψ,
    b = F·R⁻¹·(e − Fᵀβ) − M·β + (prescribed currents' loads),

so Newton's method with the exact Jacobian (the static Hessian, the dν/dB²
term included, + α·M) and a backtracking line search on Φ converges like the
static solve. This is the monolithic Newton on [[H + αM, −F], [α·Fᵀ, R]]
with the currents eliminated. Its linear systems are solved by conjugate
gradients preconditioned with the sparse LU of an earlier H + α·M, the
rank-N circuit term added by the Schur complement on the currents
(Woodbury); a fresh LU is made when CG stalls or has slowed past
`timestep.REFRESH_CG` iterations, so a run of a hundred steps needs ten
to twenty factorisations.

Circuits
--------
A coil is driven by a voltage step through its source resistance, by an ideal
current step (`currents`), or is idle. Idle coils and switched-off coils with
``SwitchOff(mode="diode")`` are shorted through a flyback diode: emf 0 while
the current flows in the diode's forward direction (that of the coil's drive),
open once it would reverse. Each step checks the diodes and re-solves when
one changes state. ``SwitchOff(mode="resistor")`` shorts the coil through
R_off instead (the current may then reverse).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp
from scipy.optimize import brentq

from ..base.errors import MrvalveError
from ..base.risetime import LEVELS, first_crossing
from ..geometry.model import Geometry
from ..materials.library import Material
from .discretise import assemble, eddy_mass, expand
from .fd import FdModel, SolverSettings, prepare
from .fields import probe_result
from .newton import NewtonSettings
from .solution import FieldSolution, ProbeResult
from .timestep import Drive, LinearSolver, implicit_step

DEFAULT_STEPS = 120  # time steps per phase
DEFAULT_FIRST_STEP = 1e-6  # s: resolves leakage-inductance rises of tens of µs (shorted turns)
MAX_STEP_RATIO = 2.0  # largest ratio of neighbouring steps (variable BDF2 is zero-stable below 1 + √2)
TOLERANCE = 1e-8  # Newton: ‖∇Φ‖ / ‖b‖
SWITCH_OFF_MODES = ("diode", "resistor")
IDLE_MODES = ("diode", "open")
GapPressure = Callable[[ProbeResult, float], float]  # (gap probe result, flow m³/s) → field-induced ΔP, Pa


# -- inputs ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SwitchOff:
    """Switching the driven coils off after the on phase.

    ``mode="diode"``: each coil freewheels through a flyback diode across it
    (emf 0 through the winding resistance, current only in its on direction).
    ``mode="resistor"``: each coil is shorted through `resistance` (Ω, R_off).
    `duration` (s) of the off phase defaults to the on phase's.
    """

    mode: str = "diode"
    resistance: float = 0.0  # Ω, R_off (resistor mode)
    duration: float | None = None  # s

    def __post_init__(self) -> None:
        if self.mode not in SWITCH_OFF_MODES:
            raise MrvalveError(f"switch_off.mode must be one of {', '.join(SWITCH_OFF_MODES)}, not {self.mode!r}")
        if not (math.isfinite(self.resistance) and self.resistance >= 0.0):
            raise MrvalveError(f"switch_off.resistance must be a finite R_off >= 0 Ω, not {self.resistance!r}")
        if self.duration is not None and not self.duration > 0.0:
            raise MrvalveError(f"switch_off.duration must be positive, not {self.duration!r} s")


# -- outputs -----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class EnergyBalance:
    """Energy bookkeeping over the whole run (J).

    `source` is Σ∫e·i dt of the voltage sources plus what ideal current
    sources deliver; it equals coil + external (source, R_off) Joule loss +
    eddy Joule loss ∫∫σE²dV dt + the change of the stored field energy.
    """

    source: float
    coil_joule: float
    external_joule: float
    eddy_joule: float
    stored: float  # at the end
    stored_initial: float = 0.0

    @property
    def imbalance(self) -> float:
        """(source − losses − Δstored) / source: the time-discretisation error of the balance."""
        spent = self.coil_joule + self.external_joule + self.eddy_joule + self.stored - self.stored_initial
        return (self.source - spent) / self.source if self.source else math.nan


@dataclass(frozen=True)
class TransientResult:
    """Currents, gap field and field-induced ΔP after a switch-on (and optionally off) at t = 0.

    Arrays are sampled on `t` (s), t[0] = 0. `times` holds (t63, t95) in s of
    the switch-on for ``current.<coil>`` (each voltage-driven coil), ``field``
    (gap mean |H| over the active segments), ``field_mean`` (along the whole
    probe) and ``pressure`` (field-induced ΔP): the first times the signal
    covers 63.2 % / 95 % of its change from t = 0 to its steady value (from
    a static solve at the steady currents), nan when not reached within the
    run. `off_times` the same for the decay after `t_off` (to zero).
    """

    valve: str
    coil_names: tuple[str, ...]
    driven: tuple[str, ...]  # voltage-driven coils
    t: np.ndarray  # s
    currents: np.ndarray  # (n_t, N) A
    flux_linkage: np.ndarray  # (n_t, N) Wb-turn
    emf: np.ndarray  # (n_t, N) V, source voltage in each coil's circuit
    gap_h_active: np.ndarray  # A/m
    gap_h_mean: np.ndarray  # A/m
    gap_z: np.ndarray  # m, heights of the gap probe's samples
    gap_profile: np.ndarray  # (n_t, n_z) A/m, |H| along the gap probe at every sample
    field_dp: np.ndarray  # Pa at `flow`; nan without a gap fluid
    flow: float  # m³/s
    eddy_power: np.ndarray  # W
    stored_energy: np.ndarray  # J
    steady_currents: np.ndarray  # (N,) A, end of the on phase
    steady_gap_h: float  # A/m, active-segment mean at the steady currents
    steady_field_dp: float  # Pa
    l_over_r: dict[str, float]  # s, static secant λ/i at the steady current over the loop resistance
    times: dict[str, tuple[float, float]]
    off_times: dict[str, tuple[float, float]]
    t_off: float | None  # s, the switch-off instant
    energy: EnergyBalance
    steps: int
    newton_iterations: int
    factorisations: int  # sparse LU factorisations
    wall_time: float  # s
    psi: np.ndarray | None = field(default=None, repr=False)  # (n_t, nz, nr) nodal ψ when kept

    def current(self, coil: str) -> np.ndarray:
        """One coil's current over `t` (A)."""
        return self.currents[:, _coil_index(self.coil_names, coil)]

    def table(self) -> tuple[list[str], np.ndarray]:
        """The run as columns (SI units in the names) and one row per sample: t, each coil's current, flux
        linkage and emf, gap |H|, field ΔP, powers."""
        names = self.coil_names
        header = (["t_s"] + [f"i_{n}_A" for n in names] + [f"lambda_{n}_Wb" for n in names]
                  + [f"emf_{n}_V" for n in names]
                  + ["gap_H_active_Apm", "gap_H_mean_Apm", "field_dp_Pa", "eddy_power_W", "stored_energy_J"])
        columns = [self.t[:, None], self.currents, self.flux_linkage, self.emf,
                   np.column_stack([self.gap_h_active, self.gap_h_mean, self.field_dp, self.eddy_power,
                                    self.stored_energy])]
        return header, np.hstack(columns)


# -- the model ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TransientModel:
    """A valve discretised for transients: the static model plus the eddy-current matrix.

    `gap_pressure` (gap probe result, flow in m³/s → field-induced ΔP in Pa) is
    the caller's pressure model, sampled at every step at `flow` (default
    `response_flow`); without one the pressure signals are nan. The solver
    itself knows nothing of hydraulics.
    """

    name: str
    fd: FdModel
    conductivity: np.ndarray  # (nc,) S/m per cell
    mass: sp.csc_matrix  # free-node ∫σ(ψ̇/r)(δψ/r)dV matrix, S
    loads: np.ndarray  # (n_free, N) coil load vectors per ampere
    gap_pressure: GapPressure | None = None
    response_flow: float = math.nan  # m³/s

    def step(
        self,
        voltages: Mapping[str, float],
        duration: float,
        *,
        currents: Mapping[str, float] | None = None,
        flow: float | None = None,
        steps: int = DEFAULT_STEPS,
        first_step: float | None = None,
        max_step: float | None = None,
        switch_off: SwitchOff | None = None,
        idle: str = "diode",
        newton: NewtonSettings | None = None,
        keep_fields: bool = False,
        times: Sequence[float] | None = None,
    ) -> TransientResult:
        """Step coil voltages (V) — or currents (A), ideal sources — at t = 0 from rest.

        The run lasts `duration` (s), then `switch_off` (optional) runs the off
        phase. Coils in neither mapping are `idle`: "diode" (flyback diode
        across them) or "open". `flow` (m³/s) defaults to the model's
        `response_flow`. Each phase takes `steps` steps growing geometrically
        from `first_step` (s; default DEFAULT_FIRST_STEP, or a tenth of the
        mean step when that is smaller), capped at `max_step` (s) if given.
        `newton` defaults to the design's settings with the tolerance
        tightened to TOLERANCE. `keep_fields` keeps the nodal ψ of every sample.
        `times` (s, increasing from 0 to `duration`) replaces the on phase's
        geometric sample times (then `steps`, `first_step`, `max_step` apply
        to the off phase only); neighbouring steps may differ by at most
        MAX_STEP_RATIO.
        """
        t0 = time.perf_counter()
        if steps < 1 or not duration > 0:
            raise MrvalveError(f"a run needs at least one time step and a positive duration "
                               f"(got {steps} steps over {duration:g} s)")
        on = _on_drives(self, voltages, currents or {}, idle)
        settings = _newton_settings(self, newton)
        on_times = (step_times(duration, steps, _first_step(first_step, duration, steps), max_step)
                    if times is None else _given_times(times, duration))
        phases = [(on, on_times)]
        if switch_off is not None:
            off_duration = switch_off.duration or duration
            off_times = step_times(off_duration, steps, _first_step(first_step, off_duration, steps), max_step)
            phases.append((_off_drives(on, switch_off), off_times))
        runs, factorisations = _run_phases(self, phases, settings)
        return _result(self, on, runs, flow, keep_fields, t0, factorisations)

    def static(self, currents: Sequence[float]) -> FieldSolution:
        """The static solution at coil currents (A): the steady state the transient settles to."""
        return self.fd.solve(list(currents))


def transient_model(
    geometry: Geometry,
    materials: Mapping[str, Material],
    settings: SolverSettings,
    conductivity: Mapping[str, float] | None = None,
    *,
    name: str | None = None,
    gap_pressure: GapPressure | None = None,
    response_flow: float = math.nan,
) -> TransientModel:
    """Discretise a valve with `prepare` and add the eddy-current matrix.

    `conductivity` overrides σ (S/m) by region name (``"background"`` for
    cells outside every region), e.g. 0 for a laminated part; coil windings
    are always 0. `gap_pressure` and `response_flow` (m³/s): see `TransientModel`.
    """
    fd = prepare(geometry, materials, settings)
    sigma = cell_conductivity(fd, conductivity or {})
    blocks = sigma[:, None, None] * eddy_mass(fd.grid)
    mass = assemble(fd.system, blocks).tocsc()
    loads = np.column_stack(fd.coil_loads) if fd.coil_loads else np.zeros((len(fd.system.free), 0))
    return TransientModel(name or geometry.name, fd, sigma, mass, loads, gap_pressure, float(response_flow))


def cell_conductivity(fd: FdModel, overrides: Mapping[str, float]) -> np.ndarray:
    """σ per cell (S/m): the cell material's, 0 in coil windings, `overrides` by region name."""
    geometry = fd.geometry
    names = [reg.name for reg in geometry.regions]
    unknown = [k for k in overrides if k not in names and k != "background"]
    if unknown:
        raise MrvalveError(f"conductivity: no region named {', '.join(map(repr, unknown))} "
                           f"(regions: {', '.join(names)}, background)")
    windings = {w.region for c in geometry.coils for w in c.windings}
    stranded = sorted(windings & set(overrides))
    if stranded:
        raise MrvalveError(f"conductivity.{stranded[0]}: a coil winding is stranded and carries no eddy current")
    per_material = np.array([m.conductivity for m in fd.cells.materials])
    sigma = per_material[fd.cells.index].astype(float)
    region = fd.region_index.ravel()
    for k, name in enumerate(names):
        if name in windings:
            sigma[region == k] = 0.0
    for name, value in overrides.items():
        if not (math.isfinite(value) and value >= 0.0):
            raise MrvalveError(f"conductivity.{name}: must be a finite σ >= 0 S/m, not {value!r}")
        sigma[region == (names.index(name) if name != "background" else -1)] = value
    return sigma


def _newton_settings(model: TransientModel, newton: NewtonSettings | None) -> NewtonSettings:
    if newton is not None:
        return newton
    return replace(model.fd.settings.newton, tolerance=min(model.fd.settings.newton.tolerance, TOLERANCE))


def _first_step(first_step: float | None, duration: float, steps: int) -> float:
    return min(DEFAULT_FIRST_STEP, 0.1 * duration / steps) if first_step is None else float(first_step)


# -- the step sequence -------------------------------------------------------------------------------
def step_times(duration: float, steps: int, first_step: float, max_step: float | None = None) -> np.ndarray:
    """Sample times (s) from 0 to `duration`: `steps` steps growing geometrically from `first_step`.

    The growth ratio q is the one that makes the steps, each min(first_step·q^k,
    max_step), add up to `duration` exactly; q = 1 needs first_step·steps = duration.
    """
    if not (duration > 0 and math.isfinite(duration)):
        raise MrvalveError(f"duration must be a positive number of seconds, not {duration!r}")
    if steps < 1 or first_step <= 0 or first_step * steps > duration * (1 + 1e-12):
        raise MrvalveError(f"cannot fit {steps} steps from a first step of {first_step:g} s into {duration:g} s; "
                           "give more time, fewer steps or a smaller first step")
    cap = math.inf if max_step is None else float(max_step)
    if cap * steps < duration * (1 - 1e-12) or cap < first_step:
        raise MrvalveError(f"{steps} steps of at most {max_step:g} s cannot cover {duration:g} s")
    k = np.arange(steps)

    def excess(q: float) -> float:
        return float(np.sum(np.minimum(first_step * q**k, cap))) - duration

    if excess(MAX_STEP_RATIO) < 0:
        raise MrvalveError(f"the steps would have to grow by more than {MAX_STEP_RATIO:g}× per step; "
                           "use more steps or a larger first step")
    q = 1.0 if excess(1.0) >= 0 else brentq(excess, 1.0, MAX_STEP_RATIO, xtol=1e-15, rtol=1e-15)
    t = np.concatenate([[0.0], np.cumsum(np.minimum(first_step * q**k, cap))])
    t[-1] = duration
    return t


def _given_times(times: Sequence[float], duration: float) -> np.ndarray:
    """`times` (s) checked: from 0 to `duration`, increasing, neighbouring steps within MAX_STEP_RATIO."""
    t = np.asarray(times, dtype=float)
    h = np.diff(t)
    if t.ndim != 1 or len(t) < 2 or t[0] != 0.0 or not math.isclose(t[-1], duration, rel_tol=1e-9) or np.any(h <= 0):
        raise MrvalveError(f"times must increase from 0 to the duration {duration:g} s")
    ratio = h[1:] / h[:-1]
    if np.any(ratio > MAX_STEP_RATIO * (1 + 1e-9)):
        raise MrvalveError(f"neighbouring time steps may grow by at most {MAX_STEP_RATIO:g}×")
    return t


# -- drives ------------------------------------------------------------------------------------------
def _on_drives(model: TransientModel, voltages: Mapping[str, float], currents: Mapping[str, float],
               idle: str) -> tuple[Drive, ...]:
    coils = model.fd.geometry.coils
    names = tuple(c.name for c in coils)
    for what, given in (("voltages", voltages), ("currents", currents)):
        unknown = [k for k in given if k not in names]
        if unknown:
            raise MrvalveError(f"{what}: no coil named {', '.join(map(repr, unknown))} (coils: {', '.join(names)})")
    both = sorted(set(voltages) & set(currents))
    if both:
        raise MrvalveError(f"coil {both[0]!r} is given both a voltage and a current")
    if idle not in IDLE_MODES:
        raise MrvalveError(f"idle must be one of {', '.join(IDLE_MODES)}, not {idle!r}")
    if not voltages and not currents:
        raise MrvalveError("nothing steps: give at least one coil voltage or current")
    drives = []
    for c in coils:
        if c.name in voltages:
            v = float(voltages[c.name])
            drives.append(Drive("voltage", v, c.resistance + c.source_resistance, c.source_resistance,
                                 math.copysign(1.0, v)))
        elif c.name in currents:
            i = float(currents[c.name])
            drives.append(Drive("current", i, c.resistance, 0.0, math.copysign(1.0, i)))
        else:
            sign = math.copysign(1.0, c.supply_voltage) if c.supply_voltage else 1.0
            drives.append(Drive(idle, 0.0, c.resistance, 0.0, sign))
    return tuple(drives)


def _off_drives(on: tuple[Drive, ...], off: SwitchOff) -> tuple[Drive, ...]:
    """Voltage-driven coils freewheel (diode) or short through R_off; current sources go to 0 A."""
    out = []
    for d in on:
        winding = d.resistance - d.external
        if d.kind == "voltage" and off.mode == "diode":
            out.append(Drive("diode", 0.0, winding, 0.0, d.polarity))
        elif d.kind == "voltage":
            out.append(Drive("voltage", 0.0, winding + off.resistance, off.resistance, d.polarity))
        elif d.kind == "current":
            out.append(replace(d, value=0.0))
        else:
            out.append(d)
    return tuple(out)


# -- time stepping -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Phase:
    """Samples of one phase; index 0 is the state the phase starts from."""

    drives: tuple[Drive, ...]
    t: np.ndarray
    psi: list[np.ndarray]
    currents: np.ndarray  # (n, N)
    psi_dot: list[np.ndarray]
    lam: np.ndarray  # (n, N) Wb-turn
    eddy: np.ndarray  # W, ψ̇ᵀMψ̇
    emf: np.ndarray  # (n, N) V; sample 0 keeps the previous phase's
    stored: np.ndarray  # J
    iterations: int


def _run_phases(model: TransientModel, phases: Sequence[tuple[tuple[Drive, ...], np.ndarray]],
                settings: NewtonSettings) -> tuple[list[_Phase], int]:
    """Run the phases one after the other; returns them and the LU factorisations made."""
    linear = LinearSolver()
    psi = np.zeros(model.loads.shape[0])
    currents = np.zeros(model.loads.shape[1])
    psi_dot = np.zeros_like(psi)
    stored, t_start, emf = 0.0, 0.0, np.zeros_like(currents)
    runs = []
    for drives, times in phases:
        run = _run_phase(model, drives, t_start + times, (psi, currents, psi_dot, stored, emf), settings, linear)
        runs.append(run)
        psi, currents, psi_dot, emf = run.psi[-1], run.currents[-1], run.psi_dot[-1], run.emf[-1]
        stored, t_start = float(run.stored[-1]), float(run.t[-1])
    return runs, linear.factorisations


def _run_phase(model: TransientModel, drives: tuple[Drive, ...], t: np.ndarray, initial: tuple,
               settings: NewtonSettings, linear: LinearSolver) -> _Phase:
    """BDF2 over the sample times `t` (backward Euler first) from `initial` (ψ, currents, ψ̇, stored energy, emf)."""
    psi0, currents0, psi_dot0, stored0, emf0 = initial
    groups = model.fd.cells.groups()
    blocked = np.array([d.kind == "diode" and d.polarity * c <= 0.0 for d, c in zip(drives, currents0, strict=True)])
    psi, psi_dot, currents, stored = [psi0], [psi_dot0], [currents0], [stored0]
    iterations = 0
    for n in range(1, len(t)):
        h = t[n] - t[n - 1]
        if n == 1:
            alpha, beta, start = 1.0 / h, -psi[-1] / h, psi[-1]
        else:
            w = h / (t[n - 1] - t[n - 2])
            alpha = (1.0 + 2.0 * w) / ((1.0 + w) * h)
            beta = (-(1.0 + w) * psi[-1] + (w * w / (1.0 + w)) * psi[-2]) / h
            start = psi[-1] + w * (psi[-1] - psi[-2])
        point, i_n, dot, blocked, its = implicit_step(model, drives, blocked, alpha, beta, start, settings, groups,
                                                       linear)
        psi.append(point.psi)
        psi_dot.append(dot)
        currents.append(i_n)
        stored.append(point.base.energy)
        iterations += its
    lam = np.array([model.loads.T @ p for p in psi])
    eddy = np.array([float(p @ (model.mass @ p)) for p in psi_dot])
    emf = np.tile([d.value if d.kind == "voltage" else 0.0 for d in drives], (len(t), 1))
    emf[0] = emf0
    return _Phase(drives, t, psi, np.array(currents), psi_dot, lam, eddy, emf, np.array(stored), iterations)


# -- results -----------------------------------------------------------------------------------------
def _result(model: TransientModel, on: tuple[Drive, ...], runs: list[_Phase], flow: float | None,
            keep_fields: bool, started: float, factorisations: int) -> TransientResult:
    names = tuple(c.name for c in model.fd.geometry.coils)
    t, currents, lam, eddy, stored, emf = (_joined(runs, a) for a in ("t", "currents", "lam", "eddy", "stored", "emf"))
    psi = [p for k, r in enumerate(runs) for p in (r.psi if k == 0 else r.psi[1:])]
    drop, flow = _pressure_model(model, flow)
    probes = [_probe(model, p) for p in psi]
    signals = _gap_signals(probes, drop)
    steady = np.array([d.steady for d in on])
    static = model.static(steady)
    final = {k: float(v[0]) for k, v in _gap_signals([static.probes[0]], drop).items()}
    n = len(runs[0].t)  # on-phase samples
    on_signals = {k: v[:n] for k, v in signals.items()}
    times = _times(t[:n], currents[:n], on_signals, on, names, steady, {k: v[0] for k, v in on_signals.items()}, final)
    off_times, t_off = {}, None
    if len(runs) > 1:
        t_off = float(t[n - 1])
        off_signals = {k: v[n - 1:] for k, v in signals.items()}
        zero = {k: 0.0 for k in signals}
        off_times = _times(t[n - 1:] - t_off, currents[n - 1:], off_signals, on, names, np.zeros(len(names)),
                           {k: v[0] for k, v in off_signals.items()}, zero)
    return TransientResult(
        valve=model.name,
        coil_names=names,
        driven=tuple(n for n, d in zip(names, on, strict=True) if d.kind == "voltage"),
        t=t,
        currents=currents,
        flux_linkage=lam,
        emf=emf,
        gap_h_active=signals["field"],
        gap_h_mean=signals["field_mean"],
        gap_z=probes[0].z,
        gap_profile=np.array([p.h for p in probes]),
        field_dp=signals["pressure"],
        flow=flow,
        eddy_power=eddy,
        stored_energy=stored,
        steady_currents=steady,
        steady_gap_h=final["field"],
        steady_field_dp=final["pressure"],
        l_over_r=_l_over_r(static, on, names),
        times=times,
        off_times=off_times,
        t_off=t_off,
        energy=_energy(runs),
        steps=len(t) - 1,
        newton_iterations=sum(r.iterations for r in runs),
        factorisations=factorisations,
        wall_time=time.perf_counter() - started,
        psi=np.array([expand(model.fd.system, p).reshape(model.fd.grid.shape) for p in psi]) if keep_fields else None,
    )


def _joined(runs: list[_Phase], name: str) -> np.ndarray:
    """A per-sample array over all phases (each later phase's first sample is the previous one's last)."""
    return np.concatenate([getattr(r, name)[0 if k == 0 else 1:] for k, r in enumerate(runs)])


def _gap_signals(probes: Sequence[ProbeResult], drop: Callable[[ProbeResult], float]) -> dict[str, np.ndarray]:
    """Active-segment mean |H|, probe mean |H| (A/m) and field-induced ΔP (Pa) per probe result."""
    return {
        "field": np.array([_active_mean(p) for p in probes]),
        "field_mean": np.array([p.mean_h for p in probes]),
        "pressure": np.array([drop(p) for p in probes]),
    }


def _probe(model: TransientModel, psi_free: np.ndarray) -> ProbeResult:
    """The field along the design's first probe (the gap), as the evaluator reads it."""
    fd = model.fd
    psi = expand(fd.system, psi_free).reshape(fd.grid.shape)
    nz, nr = fd.grid.shape
    return probe_result(fd.grid, psi, fd.geometry.probes[0], fd.cells.index.reshape(nz - 1, nr - 1),
                        fd.cells.materials)


def _active_mean(probe: ProbeResult) -> float:
    """Mean |H| over the active segments (the probe mean when it has none), A/m."""
    return float(np.mean([s.mean_h for s in probe.segments])) if probe.segments else probe.mean_h


def _pressure_model(model: TransientModel, flow: float | None) -> tuple[Callable[[ProbeResult], float], float]:
    """(probe → field-induced ΔP in Pa, flow in m³/s): the model's gap pressure at `flow`, nan without one."""
    q = model.response_flow if flow is None else float(flow)
    if model.gap_pressure is None:
        return (lambda probe: math.nan), q
    gap_pressure = model.gap_pressure
    return (lambda probe: gap_pressure(probe, q)), q


def _times(t: np.ndarray, currents: np.ndarray, signals: Mapping[str, np.ndarray], drives: Sequence[Drive],
           names: Sequence[str], i_end: np.ndarray, s_start: Mapping[str, float],
           s_end: Mapping[str, float]) -> dict[str, tuple[float, float]]:
    """(t63, t95) of each voltage-driven coil's current (from its value at t[0] to `i_end`) and of each signal."""
    out = {f"current.{name}": _level_times(t, currents[:, k], float(currents[0, k]), float(i_end[k]))
           for k, (name, d) in enumerate(zip(names, drives, strict=True)) if d.kind == "voltage"}
    out.update({key: _level_times(t, s, float(s_start[key]), float(s_end[key])) for key, s in signals.items()})
    return out


def _level_times(t: np.ndarray, s: np.ndarray, start: float, end: float) -> tuple[float, float]:
    """First times the signal covers each of `LEVELS` of the change start → end (nan if never)."""
    change = end - start
    if not (math.isfinite(change) and change != 0.0):
        return math.nan, math.nan
    progress = (np.asarray(s) - start) / change
    return tuple(first_crossing(t, progress, level) for level in LEVELS)


def _l_over_r(static: FieldSolution, drives: Sequence[Drive], names: Sequence[str]) -> dict[str, float]:
    """Secant λ/i at the steady currents (static solve) over each voltage-driven coil's loop resistance (s)."""
    out = {}
    for k, d in enumerate(drives):
        if d.kind == "voltage" and d.steady != 0.0:
            out[names[k]] = float(static.flux_linkage[k] / d.steady) / d.resistance
    return out


def _energy(runs: list[_Phase]) -> EnergyBalance:
    """Trapezoid integrals of the powers; a current source's inductive work as Σ i_n·Δλ_n (exact for a step)."""
    source = coil = external = eddy = 0.0
    for run in runs:
        t, i = run.t, run.currents
        eddy += float(np.trapezoid(run.eddy, t))
        for k, d in enumerate(run.drives):
            joule = float(np.trapezoid((d.resistance - d.external) * i[:, k] ** 2, t))
            coil += joule
            external += float(np.trapezoid(d.external * i[:, k] ** 2, t))
            if d.kind == "voltage":
                source += d.value * float(np.trapezoid(i[:, k], t))
            elif d.kind == "current":
                source += joule + float(i[1:, k] @ np.diff(run.lam[:, k]))
    return EnergyBalance(source, coil, external, eddy, float(runs[-1].stored[-1]), float(runs[0].stored[0]))


def _coil_index(names: tuple[str, ...], coil: str) -> int:
    if coil not in names:
        raise MrvalveError(f"no coil named {coil!r} (coils: {', '.join(names)})")
    return names.index(coil)
