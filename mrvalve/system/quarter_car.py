"""The quarter car (thesis §7.1): sprung and unsprung masses on the strut's force law, a point-follower tyre.

    m_s·z̈_s = F − m_s·g,     m_us·z̈_us = F_t − F − m_us·g,
    F_t = max(0, k_t·δ + c_t·δ̇),   δ = z_r − z_us + δ_0,   δ_0 = (F_static + m_us·g)/k_t,

with F the strut force (pushing the masses apart) and x = z_us − z_s its compression from the static
position. The strut is a hybrid force law (`strut.StrutLaw`): moving, F follows from ẋ and the gas
volumes; at rest (both valves below their yield and the seal holding) it takes whatever force the
masses need, F = m_s·F_t/(m_s + m_us), within the range it holds, and the two masses move as one.

Integration: `integrate.integrate`, adaptive third order (Bogacki–Shampine) with every non-smooth
event located and stepped to: the strut sticking and breaking free (Bingham yield of both valves and
seal friction), each valve's yield onset and end while it moves, the tyre leaving and touching the
road, and bump- and rebound-stop contact. `tolerance` bounds each step's local error relative to
1 cm, 0.1 m/s, the static gas volumes and the coil's current; figures are quoted with the difference
to a run at ten times the tolerance (`ride_with_error`). The road is a C² cubic spline through its
samples. Energies are tallied as states, so a run balances: road work = strut and tyre dissipation
+ the change of kinetic, gravitational, tyre, gas and stop energy (`Ride.energy_balance`).

Outputs are sampled at `output_rate` (default 1 kHz); accelerations (and the strut force) are the
mean over each output interval (Δv/Δt), as an accelerometer sampled at that rate without aliasing.
"""

from __future__ import annotations

import bisect
import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from scipy.interpolate import CubicSpline

from ..base.errors import ConfigError, MrvalveError
from ..design.model import Design
from ..evaluation.spec import EvalSpec
from ..tables.table import Table
from .control import Skyhook, skyhook_force, valve_lag
from .integrate import Trajectory, integrate
from .settings import named_setting, operating_currents
from .spec import GRAVITY, SystemSpec, VehicleSpec
from .strut import Strut, StrutLaw, strut_force_law, strut_valve_map

DEFAULT_TOLERANCE = 1e-3  # per-step local error, relative to the state scales (module docstring)
DEFAULT_OUTPUT_RATE = 1000.0  # Hz
COMPANION_FACTOR = 10.0  # the error estimate's companion run is at this times the tolerance
POSITION_SCALE, VELOCITY_SCALE = 0.01, 0.1  # m, m/s: the error control's scales
SLIP_COMPRESSION, STICK, SLIP_EXTENSION = 1, 0, -1  # the strut's modes
MIN_LAG = 1e-4  # s, the shortest damping-coil lag (`_Controller`)


class ForceLaw(Protocol):
    """What the quarter car needs of a strut (see `strut.StrutLaw`)."""

    def internal_start(self) -> list[float]: ...

    def internal_scale(self) -> list[float]: ...

    def static_force(self) -> float: ...

    def slip(self, x: float, rate: float, sign: int, internal: Sequence[float],
             damping: tuple[float, float] | None) -> Any: ...

    def hold(self, x: float, internal: Sequence[float], damping: tuple[float, float] | None) -> Any: ...

    def stored_energy(self, x: np.ndarray, internal: np.ndarray) -> np.ndarray: ...

    def stop_force(self, x: float) -> float: ...

    def stop_guards(self, x: float) -> tuple[float, float]: ...

    def pressure_scale(self) -> float:
        """Pa: the scale of the pressure guards of `slip` and `hold`."""


class RoadLike(Protocol):
    name: str

    @property
    def duration(self) -> float: ...

    def at(self, times: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class Ride:
    """A quarter-car run, sampled at `rate` Hz on `t` (s); SI."""

    road: str
    t: np.ndarray
    z_s: np.ndarray  # m, sprung mass from its static position on a road at height 0
    z_us: np.ndarray  # m, unsprung mass (the same reference)
    z_r: np.ndarray  # m, road under the tyre
    acc_s: np.ndarray  # m/s², mean over each output interval
    acc_us: np.ndarray  # m/s²
    travel: np.ndarray  # m, strut compression z_us − z_s
    tyre_force: np.ndarray  # N, dynamic tyre load (total − static)
    strut_force: np.ndarray  # N, total, mean over each output interval
    currents: np.ndarray  # A, (2, n) damping-coil currents acting (large, small path)
    p_strut: np.ndarray  # Pa, from the interval-mean strut force less its stop and friction force
    p_acc: np.ndarray  # Pa, (2, n)
    rate: float  # Hz
    tyre_force_static: float = 0.0  # N
    stop_force: np.ndarray | None = None  # N, + bump stop, − rebound stop
    energy_balance: np.ndarray | None = None  # J, road work − dissipation − Δ stored energy, at each sample
    road_work: np.ndarray | None = None  # J, the road's work on the tyre so far
    events: tuple = ()  # integrate.Event of the run
    steps: int = 0
    tolerance: float = DEFAULT_TOLERANCE

    @property
    def lift_off(self) -> bool:
        """Whether the tyre left the road at any sample (total tyre load ≤ 0)."""
        return bool(np.any(self.tyre_force <= -self.tyre_force_static + 1e-9))


@dataclass(frozen=True)
class RideFigures:
    """The ride's figures: sprung-mass acceleration RMS (m/s²: plain, BS 6841 Wb, ISO 2631-1 Wk), suspension
    travel (m: RMS about its mean, largest excursion), the dynamic tyre load's RMS (N, road holding), the
    stop contacts (count, s on a stop, largest stop force N) and the time the tyre spends off the road (s)."""

    acc_rms: float
    wb_rms: float
    wk_rms: float
    travel_rms: float
    travel_max: float
    tyre_load_rms: float
    stop_contacts: int = 0
    stop_time: float = 0.0
    stop_force_max: float = 0.0
    lift_off_time: float = 0.0


CONVERGED_FIGURES = ("acc_rms", "wb_rms", "wk_rms", "travel_rms", "travel_max", "tyre_load_rms")


def ride_figures(run: Ride, settle: float = 0.0) -> RideFigures:
    """The figures of a run, leaving out its first `settle` seconds."""
    from .comfort import rms, weighted_rms

    keep = run.t >= settle
    travel = run.travel[keep] - np.mean(run.travel[keep])
    stop = np.zeros_like(run.t) if run.stop_force is None else run.stop_force
    on = (stop != 0.0) & keep
    contacts = int(np.count_nonzero(on[1:] & ~on[:-1]) + (1 if on[0] else 0))
    airborne = (run.tyre_force <= -run.tyre_force_static + 1e-9) & keep
    dt = 1.0 / run.rate
    return RideFigures(rms(run.acc_s[keep]), weighted_rms(run.acc_s, run.rate, "Wb", settle),
                       weighted_rms(run.acc_s, run.rate, "Wk", settle), rms(travel),
                       float(np.max(np.abs(run.travel[keep]))), rms(run.tyre_force[keep]), contacts,
                       float(np.count_nonzero(on) * dt), float(np.max(np.abs(stop[keep]), initial=0.0)),
                       float(np.count_nonzero(airborne) * dt))


@dataclass(frozen=True)
class RideErrors:
    """Each converged figure's estimated integration error (relative), and whether the run converged.

    `converged` is False where runs at falling tolerances still disagree by more than `NOT_CONVERGED`:
    a chaotic case (long lift-offs, stop impacts) whose figures are not a property of the design.
    """

    relative: dict[str, float]
    tolerance: float  # the tolerance of the run the figures are from
    converged: bool


NOT_CONVERGED = 0.02  # relative difference of a figure between runs at tolerances ten apart


def figure_errors(fine: RideFigures, coarse: RideFigures, tolerance: float) -> RideErrors:
    """The relative difference of each figure between a run at `tolerance` and one at ten times it."""
    rel = {}
    for name in CONVERGED_FIGURES:
        a, b = getattr(fine, name), getattr(coarse, name)
        rel[name] = abs(a - b) / max(abs(a), 1e-300) if a or b else 0.0
    return RideErrors(rel, tolerance, all(v <= NOT_CONVERGED for v in rel.values()))


# -- the road -------------------------------------------------------------------------------------------------
class _RoadSpline:
    """z_r(t), ż_r(t): a cubic spline through the road's samples; flat before 0 and after the end."""

    def __init__(self, road: RoadLike) -> None:
        t = np.asarray(getattr(road, "t", None) if hasattr(road, "t") else np.arange(
            int(road.duration * DEFAULT_OUTPUT_RATE) + 1) / DEFAULT_OUTPUT_RATE, dtype=float)
        z = np.asarray(road.at(t), dtype=float)
        spline = CubicSpline(t, z)
        self.t0, self.t1 = float(t[0]), float(t[-1])
        self.z0, self.z1 = float(z[0]), float(z[-1])
        self.knots = t.tolist()
        step = np.diff(t)
        self.uniform = bool(np.ptp(step) <= 1e-9 * step.mean())
        self.inv = 1.0 / float(step.mean())
        self.c = [row.tolist() for row in spline.c]
        self.last = len(self.knots) - 2

    def __call__(self, t: float) -> tuple[float, float]:
        if t <= self.t0:
            return self.z0, 0.0
        if t >= self.t1:
            return self.z1, 0.0
        if self.uniform:
            i = min(int((t - self.t0) * self.inv), self.last)
        else:
            i = min(bisect.bisect_right(self.knots, t) - 1, self.last)
        d = t - self.knots[i]
        a, b, c, e = self.c[0][i], self.c[1][i], self.c[2][i], self.c[3][i]
        return ((a * d + b) * d + c) * d + e, (3.0 * a * d + 2.0 * b) * d + c

    def many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = np.array([self(float(t)) for t in times])
        return out[:, 0], out[:, 1]


# -- the hybrid system --------------------------------------------------------------------------------------
class _Controller:
    """Skyhook's damping-current demand and its two first-order stages (delay, valve lag) on each path.

    A lag shorter than `MIN_LAG` is taken as `MIN_LAG`: a current that jumped with the sign of ẋ would make
    the strut chatter between sticking and moving (no coil switches in under 0.1 ms).
    """

    def __init__(self, control: Skyhook, vmap, area: float, levels: tuple[int, int]) -> None:
        if control.lag < MIN_LAG:
            control = dataclasses.replace(control, lag=MIN_LAG)
        self.control, self.vmap, self.area, self.levels = control, vmap, area, levels
        self.base = (control.base.large[0], control.base.small[0])
        self.top = min(control.max_current, vmap.currents[-1])

    def targets(self, v_s: float, v_u: float) -> tuple[float, float]:
        demand = skyhook_force(self.control.gain, v_s, v_u) / self.area
        if demand <= 0.0:
            return self.base
        return tuple(min(max(self.vmap.current_for_yield(demand, lv), b), self.top)
                     for lv, b in zip(self.levels, self.base, strict=True))

    def stages(self, states: Sequence[float], v_s: float, v_u: float) -> tuple[tuple[float, float], list[float]]:
        """(acting currents A, d/dt of the four stage states) from the states (command, acting) × 2."""
        delay, lag = self.control.delay, self.control.lag
        acting, rates = [], []
        for k, target in enumerate(self.targets(v_s, v_u)):
            command = states[2 * k] if delay > 0.0 else target
            act = min(max(states[2 * k + 1], self.base[k]), self.top)  # within base … supply, as the coil
            rates += [(target - command) / delay if delay > 0.0 else 0.0, (command - act) / lag if lag > 0.0 else 0.0]
            acting.append(act)
        return (acting[0], acting[1]), rates


class _QuarterCar:
    """The quarter car as an `integrate.Hybrid`: state z_s, v_s, z_u, v_u, the law's internal states, the
    controller's stages, and three energy tallies (strut dissipation, tyre dissipation, road work)."""

    def __init__(self, law: ForceLaw, vehicle: VehicleSpec, road: _RoadSpline, static_load: float,
                 controller: _Controller | None) -> None:
        self.law, self.road, self.controller = law, road, controller
        self.ms, self.mu = vehicle.sprung_mass, vehicle.unsprung_mass
        self.kt, self.ct = vehicle.tyre_stiffness, vehicle.tyre_damping
        self.delta0 = (static_load + self.mu * GRAVITY) / self.kt
        self.m = len(law.internal_start())
        self.c0 = 4 + self.m
        self.e0 = self.c0 + (4 if controller else 0)
        self._memo: tuple | None = None
        weight = (self.ms + self.mu) * GRAVITY  # the guards' scales: N, Pa, m
        self.per_force, self.per_pressure, self.per_length = 1.0 / weight, 1.0 / law.pressure_scale(), \
            1.0 / POSITION_SCALE

    def start(self) -> list[float]:
        stages = [*self.controller.base[:1] * 2, *self.controller.base[1:] * 2] if self.controller else []
        return [0.0, 0.0, 0.0, 0.0, *self.law.internal_start(), *stages, 0.0, 0.0, 0.0]

    def scale(self) -> list[float]:
        current = [max(self.controller.top, 1e-3)] * 4 if self.controller else []
        return [POSITION_SCALE, VELOCITY_SCALE, POSITION_SCALE, VELOCITY_SCALE, *self.law.internal_scale(),
                *current, math.inf, math.inf, math.inf]

    def _evaluate(self, t: float, y: list[float], mode: int):
        key = (t, mode, *y)
        if self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        zs, vs, zu, vu = y[0], y[1], y[2], y[3]
        internal = y[4:self.c0]
        if self.controller is not None:
            damping, stage_rates = self.controller.stages(y[self.c0:self.e0], vs, vu)
        else:
            damping, stage_rates = None, []
        zr, zr_dot = self.road(t)
        delta, delta_dot = zr - zu + self.delta0, zr_dot - vu
        raw = self.kt * delta + self.ct * delta_dot
        ft = raw if raw > 0.0 else 0.0
        x, rate = zu - zs, vu - vs
        if mode == STICK:
            held = self.law.hold(x, internal, damping)
            need = ft * self.ms / (self.ms + self.mu)
            acc = (ft - (self.ms + self.mu) * GRAVITY) / (self.ms + self.mu)
            dy = [vs, acc, vu, acc]
            n, pa = self.per_force, self.per_pressure
            guards = [(held.high - need) * n, (need - held.low) * n, held.width * pa, raw * n]
            internal_rate, dissipation = held.internal_rate, held.dissipation
        else:
            slip = self.law.slip(x, rate, mode, internal, damping)
            dy = [vs, (slip.force - self.ms * GRAVITY) / self.ms, vu, (ft - slip.force - self.mu * GRAVITY) / self.mu]
            n, pa, m = self.per_force, self.per_pressure, self.per_length
            guards = [mode * rate / VELOCITY_SCALE, raw * n, *(g * m for g in self.law.stop_guards(x)),
                      *(g * pa for g in slip.guards)]
            internal_rate, dissipation = slip.internal_rate, slip.dissipation
        tyre_loss = ft * delta_dot - self.kt * (delta if delta > 0.0 else 0.0) * delta_dot
        dy += [*internal_rate, *stage_rates, dissipation, tyre_loss, ft * zr_dot]
        self._memo = (key, (dy, guards))
        return dy, guards

    def derivative(self, t: float, y: list[float], mode: int) -> list[float]:
        return self._evaluate(t, y, mode)[0]

    def guards(self, t: float, y: list[float], mode: int) -> list[float]:
        return self._evaluate(t, y, mode)[1]

    def jump(self, t: float, y: list[float], mode: int, index: int) -> tuple[list[float], int]:
        """The strut's mode after guard `index` changed side: a switch, or the same mode after a kink.

        Every event re-checks the mode, so a kink located at the instant ẋ passes 0 (a valve's pressure
        jumps there across its holding range) cannot leave the strut moving against its mode's sign.
        """
        if mode != STICK and (index == 0 or mode * (y[3] - y[1]) < 0.0):  # ẋ reached 0: stick, or reverse
            v = (self.ms * y[1] + self.mu * y[3]) / (self.ms + self.mu)
            y = list(y)
            y[1] = y[3] = v
            return y, self._from_rest(t, y)
        if mode == STICK:
            return y, self._from_rest(t, y)
        return y, mode

    def _from_rest(self, t: float, y: list[float]) -> int:
        """The mode of a strut at rest in state y: stuck while the force needed lies in the held range."""
        high, low = self._evaluate(t, y, STICK)[1][:2]
        if high < 0.0:
            return SLIP_COMPRESSION
        if low < 0.0:
            return SLIP_EXTENSION
        return STICK


# -- runs -----------------------------------------------------------------------------------------------------
def ride(law: ForceLaw, vehicle: VehicleSpec, road: RoadLike, static_load: float | None = None,
         control: Skyhook | None = None, strut_area: float | None = None, vmap=None,
         levels: tuple[int, int] = (0, 0), tolerance: float = DEFAULT_TOLERANCE,
         output_rate: float = DEFAULT_OUTPUT_RATE, duration: float | None = None,
         passive_currents: tuple[float, float] = (math.nan, math.nan)) -> Ride:
    """Run the quarter car over `road` with `law` (static load N, default the law's), passive or under `control`.

    Skyhook needs `strut_area` (m²), the valve map `vmap` and the paths' blocking `levels`
    (`quarter_car_for` fills them in from a `Strut`). `tolerance` is the local error bound per step
    (module docstring); outputs are sampled at `output_rate` (Hz). `passive_currents` (A) are reported
    as the damping currents of a passive run.
    """
    if not output_rate > 0 or not tolerance > 0 or not math.isfinite(tolerance):
        raise MrvalveError(f"the tolerance ({tolerance:g}) and the output rate ({output_rate:g} Hz) must be > 0")
    t_end = road.duration if duration is None else float(duration)
    if not t_end > 0 or not math.isfinite(t_end):
        raise MrvalveError(f"the run's duration must be > 0 s, got {t_end:g}")
    static_load = law.static_force() if static_load is None else static_load
    controller = None
    if control is not None:
        if vmap is None or strut_area is None:
            raise MrvalveError("skyhook control needs the strut's valve map and piston area")
        controller = _Controller(control, vmap, strut_area, levels)
    spline = _RoadSpline(road)
    car = _QuarterCar(law, vehicle, spline, static_load, controller)
    y0 = car.start()
    n_out = int(math.floor(t_end * output_rate + 1e-9)) + 1
    times = (np.arange(n_out) / output_rate).tolist()
    mode0 = car._from_rest(0.0, y0)
    traj = integrate(car, y0, mode0, times[-1], tolerance, car.scale(), times)
    run = _ride_from(car, traj, np.asarray(times), getattr(road, "name", "road"), output_rate, tolerance,
                     static_load)
    if control is None:
        run.currents[:] = np.asarray(passive_currents, dtype=float)[:, None]
    return run


def _ride_from(car: _QuarterCar, traj: Trajectory, t: np.ndarray, name: str, rate: float, tolerance: float,
               static_load: float) -> Ride:
    """The sampled run: states, interval-mean accelerations, tyre and stop forces, pressures, energy balance."""
    y = np.asarray(traj.samples)
    zs, vs, zu, vu = y[:, 0], y[:, 1], y[:, 2], y[:, 3]
    zr, zr_dot = car.road.many(t)
    acc_s, acc_u = np.zeros_like(t), np.zeros_like(t)
    acc_s[1:], acc_u[1:] = np.diff(vs) * rate, np.diff(vu) * rate
    travel = zu - zs
    delta = zr - zu + car.delta0
    tyre = np.maximum(0.0, car.kt * delta + car.ct * (zr_dot - vu))
    law = car.law
    internal = y[:, 4:car.c0]
    currents = np.full((2, t.size), math.nan)
    if car.controller is not None:
        for i in range(t.size):
            currents[:, i] = car.controller.stages(y[i, car.c0:car.e0].tolist(), vs[i], vu[i])[0]
    stored = law.stored_energy(travel, internal)
    ms, mu = car.ms, car.mu
    energy = (0.5 * ms * vs**2 + 0.5 * mu * vu**2 + GRAVITY * (ms * zs + mu * zu)
              + 0.5 * car.kt * (np.maximum(delta, 0.0) ** 2 - car.delta0**2) + stored)
    work = y[:, car.e0 + 2]
    balance = work - y[:, car.e0] - y[:, car.e0 + 1] - (energy - energy[0])
    stop = np.array([law.stop_force(xi) for xi in travel])
    strut = np.full_like(t, static_load)
    strut[1:] = ms * (acc_s[1:] + GRAVITY)
    pressures = law.sampled_pressures(strut, travel, vu - vs, internal) if hasattr(law, "sampled_pressures") \
        else np.full((3, t.size), math.nan)
    return Ride(name, t, zs, zu, zr, acc_s, acc_u, travel, tyre - car.kt * car.delta0, strut, currents,
                pressures[0], pressures[1:3].copy(), rate, car.kt * car.delta0, stop, balance, work, traj.events,
                traj.steps, tolerance)


def quarter_car_for(law: StrutLaw, vehicle: VehicleSpec, road: RoadLike, control: Skyhook | None = None,
                    **options) -> Ride:
    """`ride` with a strut's force law, static load and (for skyhook) valve map filled in."""
    strut = law.strut
    return ride(law, vehicle, road, strut.spec.static_load, control, strut_area=strut.spec.piston_area,
                vmap=strut.vmap, levels=strut.levels, passive_currents=(strut.setting.large[0], strut.setting.small[0]),
                **options)


def ride_with_error(law: StrutLaw, vehicle: VehicleSpec, road: RoadLike, control: Skyhook | None = None,
                    tolerance: float = DEFAULT_TOLERANCE, settle: float = 0.0,
                    **options) -> tuple[Ride, RideFigures, RideErrors]:
    """The run at `tolerance`, its figures, and their error estimate: the difference to a run at ten times the
    tolerance. Where that exceeds `NOT_CONVERGED`, a run at a tenth of the tolerance is made and compared with
    the first; the finer run is returned, marked not converged if the two still disagree (a chaotic case)."""
    run = quarter_car_for(law, vehicle, road, control, tolerance=tolerance, **options)
    figures = ride_figures(run, settle)
    coarse = quarter_car_for(law, vehicle, road, control, tolerance=tolerance * COMPANION_FACTOR, **options)
    errors = figure_errors(figures, ride_figures(coarse, settle), tolerance)
    if errors.converged:
        return run, figures, errors
    fine_tol = tolerance / COMPANION_FACTOR
    fine = quarter_car_for(law, vehicle, road, control, tolerance=fine_tol, **options)
    fine_figures = ride_figures(fine, settle)
    return fine, fine_figures, figure_errors(fine_figures, figures, fine_tol)


def ride_for(design: Design, table: Table, system: SystemSpec, evaluation: EvalSpec, road: RoadLike,
             setting: str = "soft_0", skyhook: float | None = None, delay: float = 0.0,
             tolerance: float = DEFAULT_TOLERANCE, output_rate: float = DEFAULT_OUTPUT_RATE) -> Ride:
    """The quarter car of `system` over `road`: passive in `setting`, or skyhook of gain `skyhook` (N·s/m) on it."""
    law, vehicle, control = ride_case(design, table, system, evaluation, setting, skyhook, delay)
    return quarter_car_for(law, vehicle, road, control, tolerance=tolerance, output_rate=output_rate)


def ride_case(design: Design, table: Table, system: SystemSpec, evaluation: EvalSpec, setting: str = "soft_0",
              skyhook: float | None = None, delay: float = 0.0) -> tuple[StrutLaw, VehicleSpec, Skyhook | None]:
    """The strut law of `system` in `setting`, its vehicle, and skyhook of gain `skyhook` (N·s/m) on it (or None);
    the valve's ΔP from the `evaluation` spec.

    Skyhook drives the damping coils of both paths from the setting's damping currents up to the coil's
    supply current, through the control `delay` (s, first order) and the valve's own lag (`valve_lag`).
    """
    if skyhook is not None and not skyhook >= 0.0:
        raise ConfigError("--skyhook", f"the gain must be >= 0 N·s/m, got {skyhook:g}")
    if not delay >= 0.0:
        raise ConfigError("--delay", f"must be >= 0 ms, got {delay * 1e3:g}")
    chosen = named_setting(design, system.strut, setting)
    strut = Strut(system.strut, strut_valve_map(design, table, system.strut, [chosen], evaluation), chosen)
    control = None
    if skyhook is not None:
        i_d, _ = operating_currents(design, system.strut)
        control = Skyhook(skyhook, chosen, delay, valve_lag(design, table, system.strut.damping_coil, evaluation), i_d)
    return strut_force_law(strut), system.vehicle, control
