"""The MR4S4 strut: two valves, two gas accumulators, one piston (thesis eqs. 17–18).

    Q = A_p·ẋ = q_1 + q_2,     P_strut = P_acc,i + ΔP_valve,i(q_i)  (i = large, small),
    P_acc,i·V_i^n = P_s·V_s,i^n,     F = P_strut·A_p (+ seal friction).

For the triangular characterisation runs (prescribed displacement, `run_triangle`), per time step
the unknown is P_strut alone. Each valve's flow q_i(ΔP) is its Bingham inverse
(`valve_flow.ValveMap.flow_at`): zero while |ΔP| ≤ its yield pressure, so a blocking valve passes
nothing below its real blocking pressure. The gas is taken implicitly to first order: over a step
the accumulator pressure rises by k_i·q_i·dt with k_i = n·p_i/V_i, which adds a linear term to the
valve curve. The flow the piston demands is written `a − b·P` (b = 0 for a prescribed
displacement). So

    R(P) = q_1(P) + q_2(P) + b·P − a = 0

is one increasing, piecewise-linear equation: Newton steps inside a bracket (bisection when a step
leaves it) land exactly on the root once in its linear piece. Where R is flat at zero (both valves
yielding and b = 0, a = 0: the strut at rest) the previous pressure is kept (the strut sticks).
No regularisation is involved.

The quarter car uses the strut as a hybrid force law instead (`StrutLaw`): moving, P solves
q_1 + q_2 = A_p·ẋ with the gas volumes as ODE states; at rest, the range of force it holds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..base.errors import MrvalveError
from ..design.model import Design
from ..evaluation.spec import EvalSpec
from ..hydraulics.annulus import Annulus
from ..tables.table import Table
from .settings import Setting
from .spec import StrutSpec, SystemSpec
from .valve_flow import ValveMap, valve_map

MAX_ITERATIONS = 200
RESIDUAL_RTOL = 1e-12  # of the largest flow term
PRESSURE_ATOL = 1e-6  # Pa: a bracket this narrow is converged


def strut_valve_map(design: Design, table: Table, strut: StrutSpec, settings: Sequence[Setting],
                    evaluation: EvalSpec, annulus: Annulus | None = None) -> ValveMap:
    """The valve map of the strut's valve for every blocking level the settings use (ΔP scale applied), ΔP from
    the `evaluation` spec's pressure model in the gap `annulus` (m, default the spec's)."""
    levels = sorted({level for s in settings for level in s.blocking_levels})
    return valve_map(design, table, strut.damping_coil, strut.blocking_coil, levels, strut.max_flow,
                     scale=strut.valve_dp_scale, spec=evaluation,
                     annulus=annulus)


@dataclass(frozen=True)
class Strut:
    """A strut spec, its valve map and a coil setting: the force law of the time loops."""

    spec: StrutSpec
    vmap: ValveMap
    setting: Setting

    def __post_init__(self) -> None:
        levels = tuple(self.vmap.level(b) for _, b in self.setting.paths)
        object.__setattr__(self, "_levels", levels)
        object.__setattr__(self, "_static", self.spec.static_volumes())
        object.__setattr__(self, "_n", tuple(p.polytropic_index for p in self.spec.paths))

    @property
    def levels(self) -> tuple[int, int]:
        """The valve map's blocking-level index of each path."""
        return self._levels

    def gas_pressure(self, path: int, volume: float) -> float:
        """Pa in accumulator `path` (0 large, 1 small) at gas volume `volume` (m³)."""
        return self.spec.static_pressure * (self._static[path] / volume) ** self._n[path]

    def yield_pressures(self, damping: tuple[float, float] | None = None) -> tuple[float, float]:
        """Pa: each path's valve yield pressure at the setting's (or the given damping) currents."""
        cur = damping if damping is not None else tuple(d for d, _ in self.setting.paths)
        return tuple(self.vmap.yield_pressure(i, k) for i, k in zip(cur, self._levels, strict=True))

    def gas_energy(self, volumes) -> float | np.ndarray:
        """J: the compression work ∫ p dV stored in both accumulators' gas since the static state (volumes m³,
        one per path, floats or arrays)."""
        total = 0.0
        ps = self.spec.static_pressure
        for vs, v, n in zip(self._static, volumes, self._n, strict=True):
            v = np.asarray(v, dtype=float)
            if n == 1.0:
                total = total + ps * vs * np.log(vs / v)
            else:
                total = total + ps * vs**n * (v ** (1.0 - n) - vs ** (1.0 - n)) / (n - 1.0)
        return total

    def _valves(self, damping: tuple[float, float] | None):
        """((j, w, level) of each valve's damping current on the map, (yield Pa of each)); cached when passive."""
        if damping is None:
            cached = self.__dict__.get("_passive")
            if cached is not None:
                return cached
        cur = damping if damping is not None else (self.setting.large[0], self.setting.small[0])
        (j1, w1), (j2, w2) = self.vmap.bracket(cur[0]), self.vmap.bracket(cur[1])
        k1, k2 = self._levels
        out = ((j1, w1, k1), (j2, w2, k2)), (self.vmap.yield_pressure(cur[0], k1), self.vmap.yield_pressure(cur[1], k2))
        if damping is None:
            object.__setattr__(self, "_passive", out)
        return out

    def pressure(self, flow: float, sign: int, gas: tuple[float, float], damping: tuple[float, float] | None = None,
                 hint: float | None = None) -> tuple[float, float, float, tuple[float, float]]:
        """(P Pa, q_large, q_small m³/s, yields Pa) with q_1(P − p_1) + q_2(P − p_2) = `flow` (m³/s).

        At zero flow the valves may hold a range of P: the end toward `sign` (+1 the high end) is returned.
        `gas` (Pa) are the accumulators' pressures; `damping` (A) overrides the setting's damping currents;
        `hint` (Pa) starts the search. q(ΔP) of each valve is piecewise linear, so a Newton step that lands
        on the pieces it started from is the exact root.
        """
        ((j1, w1, k1), (j2, w2, k2)), (y1, y2) = self._valves(damping)
        piece = self.vmap.piece
        p1, p2 = gas
        lo, hi = max(p1 - y1, p2 - y2), min(p1 + y1, p2 + y2)
        if flow == 0.0 and lo <= hi:
            return (hi if sign > 0 else lo), 0.0, 0.0, (y1, y2)
        p = (hi if flow > 0.0 else lo) if lo <= hi else 0.5 * (lo + hi)
        if hint is not None and math.isfinite(hint):
            p = hint
        below, above = -math.inf, math.inf
        step = 1e5
        for _ in range(MAX_ITERATIONS):
            q1, d1, a1, b1 = piece(p - p1, j1, w1, k1)
            q2, d2, a2, b2 = piece(p - p2, j2, w2, k2)
            r = q1 + q2 - flow
            if r == 0.0:
                return p, q1, q2, (y1, y2)
            if r < 0.0:
                below = p
            else:
                above = p
            s = d1 + d2
            if s > 0.0:
                cand = p - r / s
                if a1 <= cand - p1 <= b1 and a2 <= cand - p2 <= b2:  # the root lies on these pieces: exact
                    return cand, q1 + d1 * (cand - p), q2 + d2 * (cand - p), (y1, y2)
            elif r < 0.0:  # both valves hold here: jump past the nearer piece end above
                cand = min(p1 + b1, p2 + b2) * (1 + 1e-15) + 1e-9
            else:
                cand = max(p1 + a1, p2 + a2) * (1 + 1e-15) - 1e-9
            cand, step = _kept_in_bracket(cand, p, below, above, step)
            if above - below <= PRESSURE_ATOL:
                return p, q1, q2, (y1, y2)
            p = cand
        raise MrvalveError(f"the strut's pressure did not converge (bracket {below:g} … {above:g} Pa)")

    def holding_range(self, gas: tuple[float, float], damping: tuple[float, float] | None = None
                      ) -> tuple[float, float, float, float, float]:
        """(P_low, P_high Pa, q_large, q_small m³/s, width Pa) with the piston at rest.

        Both valves hold while P lies in [max(p_i − y_i), min(p_i + y_i)] (width = high − low ≥ 0).
        When that range is empty (width < 0), oil flows between the accumulators at the one P where
        q_1 = −q_2, which is then both ends.
        """
        _, (y1, y2) = self._valves(damping)
        p1, p2 = gas
        lo, hi = max(p1 - y1, p2 - y2), min(p1 + y1, p2 + y2)
        if lo <= hi:
            return lo, hi, 0.0, 0.0, hi - lo
        p, q1, q2, _ = self.pressure(0.0, 0, gas, damping)
        return p, p, q1, q2, hi - lo

    def initial_state(self) -> tuple[float, float, float]:
        """(V_large m³, V_small m³, P_strut Pa) at the static position."""
        return (*self._static, self.spec.static_pressure)

    def solve(self, a: float, b: float, dt: float, state: tuple[float, float, float],
              damping: tuple[float, float] | None = None,
              dead: float = 0.0) -> tuple[float, float, float, tuple[float, float, float]]:
        """One step: (P_strut Pa, q_large, q_small m³/s, new state) with q_1 + q_2 = demand(P) (m³/s).

        demand(P) = a − b·P (b ≥ 0), shrunk towards 0 by `dead` (m³/s ≥ 0): u − dead above
        dead, 0 within ±dead, u + dead below (an implicit Coulomb friction). The triangle runs use
        it with b = 0 and no dead band; the quarter car uses `StrutLaw`.
        """
        v1, v2, p_prev = state
        n1, n2 = self._n
        ps, (s1, s2) = self.spec.static_pressure, self._static
        p1, p2 = ps * (s1 / v1) ** n1, ps * (s2 / v2) ** n2
        cur = damping if damping is not None else (self.setting.large[0], self.setting.small[0])
        (j1, w1), (j2, w2) = self.vmap.bracket(cur[0]), self.vmap.bracket(cur[1])
        k1, k2 = self._levels
        st1, st2 = n1 * p1 / v1 * dt, n2 * p2 / v2 * dt
        flow_at = self.vmap.flow_at

        def residual(p: float) -> tuple[float, float, float, float]:
            q1, d1 = flow_at(p - p1, j1, w1, k1, st1)
            q2, d2 = flow_at(p - p2, j2, w2, k2, st2)
            u = a - b * p
            if u > dead:
                return q1 + q2 - u + dead, d1 + d2 + b, q1, q2
            if u < -dead:
                return q1 + q2 - u - dead, d1 + d2 + b, q1, q2
            return q1 + q2, d1 + d2, q1, q2

        def edges() -> tuple[float, float]:
            return self.vmap.yield_pressure(cur[0], k1), self.vmap.yield_pressure(cur[1], k2)

        p, q1, q2 = _root(residual, p_prev, (p1, p2), edges, abs(a))
        new1, new2 = v1 - q1 * dt, v2 - q2 * dt
        if new1 <= 0.0 or new2 <= 0.0:
            raise MrvalveError(f"the {'large' if new1 <= 0.0 else 'small'} accumulator's gas is compressed to "
                               f"nothing at {p / 1e5:.4g} bar: the strut has bottomed out (a larger gas volume, "
                               "or a smaller input)")
        return p, q1, q2, (new1, new2, p)


def _kept_in_bracket(cand: float, p: float, lo: float, hi: float, step: float) -> tuple[float, float]:
    """(candidate, next expansion step) Pa: `cand` if inside (lo, hi); else an expanding step from p toward the
    open side of a one-sided bracket, or the bracket's midpoint."""
    if lo < cand < hi:
        return cand, step
    if math.isinf(lo) or math.isinf(hi):
        return p + (step if math.isinf(hi) else -step), step * 2.0
    return 0.5 * (lo + hi), step


def _root(residual, p: float, acc: tuple[float, float], edges, scale: float) -> tuple[float, float, float]:
    """(P, q1, q2) with residual(P) = 0, starting from P (Pa); `edges()` gives the yield pressures (Pa)."""
    lo, hi = -math.inf, math.inf
    r, s, q1, q2 = residual(p)
    if r == 0.0:
        return p, q1, q2
    left_end = r < 0.0  # converge to the root nearest the start: the left end of a flat zero set
    step = 1e5
    tol = RESIDUAL_RTOL * (scale + abs(q1) + abs(q2)) + 1e-18
    for _ in range(MAX_ITERATIONS):
        if (r >= 0.0) if left_end else (r > 0.0):
            hi = p
        else:
            lo = p
        if abs(r) <= tol or hi - lo <= PRESSURE_ATOL:
            return p, q1, q2
        if s > 0.0:
            cand = p - r / s
        elif r < 0.0:  # both valves yielding: jump to the first valve edge above
            y = edges()
            cand = min(acc[0] + y[0], acc[1] + y[1]) * (1 + 1e-12) + 1e-6
        else:
            y = edges()
            cand = max(acc[0] - y[0], acc[1] - y[1]) * (1 - 1e-12) - 1e-6
        cand, step = _kept_in_bracket(cand, p, lo, hi, step)
        p = cand
        r, s, q1, q2 = residual(p)
    raise MrvalveError(f"the strut's pressure did not converge (bracket {lo:g} … {hi:g} Pa)")


# -- characterisation (thesis §6.4–6.5) ---------------------------------------------------------------
@dataclass(frozen=True)
class LeakOnset:
    """The first step a blocking valve passes flow."""

    path: str  # large | small
    t: float  # s
    x: float  # m, compression
    p_strut: float  # Pa
    p_acc: float  # Pa, of that path's accumulator before the step
    dp_before: float  # Pa, P_strut − P_acc over that valve at the step before
    dp: float  # Pa, the same at the onset step
    yield_pressure: float  # Pa, the valve's


@dataclass(frozen=True)
class StrutRun:
    """One triangular displacement run of one setting; arrays on `t` (s), SI."""

    setting: str
    velocity: float  # m/s
    t: np.ndarray
    x: np.ndarray  # m, compression from the static position
    v: np.ndarray  # m/s, ẋ over the step ending at each sample
    force: np.ndarray  # N
    p_strut: np.ndarray  # Pa
    p_acc: np.ndarray  # Pa, (2, n): large, small
    gas_volume: np.ndarray  # m³, (2, n)
    flow: np.ndarray  # m³/s, (2, n) into each accumulator
    leak: tuple[LeakOnset, ...]  # one per blocked path that leaked


@dataclass(frozen=True)
class GasCurve:
    """The ideal-gas (polytropic) force of an effective volume: F(x) = P_s·A_p·(V/(V − A_p·x))^n."""

    name: str  # soft (both), medium (large), hard (small)
    volume: float  # m³ at the static position
    x: np.ndarray  # m
    force: np.ndarray  # N


@dataclass(frozen=True)
class StrutCharacterisation:
    runs: tuple[StrutRun, ...]
    gas_curves: tuple[GasCurve, ...]
    amplitude: float  # m

    def run(self, setting: str, velocity: float) -> StrutRun:
        for r in self.runs:
            if r.setting == setting and math.isclose(r.velocity, velocity, rel_tol=1e-9):
                return r
        raise KeyError((setting, velocity))


def triangle(amplitude: float, cycles: int, step: float) -> np.ndarray:
    """Compression x (m): 0 → +A → −A → … → 0, `cycles` full cycles, in steps of `step` (m) of travel."""
    length = 4.0 * amplitude * cycles
    s = np.linspace(0.0, length, int(math.ceil(length / step)) + 1)
    phase = np.mod(s / amplitude, 4.0)
    return amplitude * np.where(phase < 1, phase, np.where(phase < 3, 2 - phase, phase - 4))


def run_triangle(strut: Strut, velocity: float, amplitude: float = 0.04, cycles: int = 3,
                 step: float = 1e-4) -> StrutRun:
    """Drive the strut through a triangular displacement at `velocity` (m/s), ±`amplitude` (m)."""
    if velocity <= 0.0:
        raise MrvalveError(f"the velocity must be > 0 m/s, got {velocity:g}")
    x = triangle(amplitude, cycles, step)
    dt = (x.size and step / velocity)
    n = len(x)
    out = np.empty((8, n))
    state = strut.initial_state()
    area, fric = strut.spec.piston_area, strut.spec.friction
    blocked = [k for k, (_, blocking) in enumerate(strut.setting.paths) if blocking > 0.0]
    yields = strut.yield_pressures()
    leaks: dict[int, LeakOnset] = {}
    acc = (strut.gas_pressure(0, state[0]), strut.gas_pressure(1, state[1]))
    prev_dp = [state[2] - acc[k] for k in (0, 1)]
    out[:, 0] = (0.0, state[2], acc[0], acc[1], state[0], state[1], 0.0, 0.0)
    xs = x.tolist()
    for i in range(1, n):
        rate = (xs[i] - xs[i - 1]) / dt
        p, q1, q2, state = strut.solve(area * rate, 0.0, dt, state)
        for k in blocked:
            dp = p - acc[k]
            if k not in leaks and (q1, q2)[k] != 0.0:
                leaks[k] = LeakOnset(strut.spec.paths[k].name, i * dt, xs[i], p, acc[k], prev_dp[k], dp, yields[k])
            prev_dp[k] = dp
        acc = (strut.gas_pressure(0, state[0]), strut.gas_pressure(1, state[1]))
        out[:, i] = (rate, p, acc[0], acc[1], state[0], state[1], q1, q2)
    v = out[0]
    force = out[1] * area + fric * np.sign(v) + np.array([strut.spec.stops.force(float(xi)) for xi in x])
    return StrutRun(strut.setting.name, velocity, np.arange(n) * dt, x, v, force, out[1], out[2:4].copy(),
                    out[4:6].copy(), out[6:8].copy(), tuple(leaks[k] for k in sorted(leaks)))


def gas_curves(spec: StrutSpec, amplitude: float, points: int = 201) -> tuple[GasCurve, ...]:
    """The ideal-gas force curves of the soft (both), medium (large) and hard (small) effective volumes."""
    large, small = spec.static_volumes()
    n = spec.large.polytropic_index if spec.large.polytropic_index == spec.small.polytropic_index else 1.0
    x = np.linspace(-amplitude, amplitude, points)
    out = []
    for name, volume in (("soft", large + small), ("medium", large), ("hard", small)):
        out.append(GasCurve(name, volume, x, gas_force(spec, volume, x, n)))
    return tuple(out)


def gas_force(spec: StrutSpec, volume: float, x, n: float = 1.0) -> np.ndarray:
    """N: P_s·A_p·(V/(V − A_p·x))^n, the polytropic spring of gas volume `volume` (m³) at compression x (m)."""
    a = spec.piston_area
    return spec.static_pressure * a * (volume / (volume - a * np.asarray(x, dtype=float))) ** n


def characterise(design: Design, table: Table, spec: StrutSpec, settings: Sequence[Setting], evaluation: EvalSpec,
                 velocities: Sequence[float] = (0.01, 0.05, 0.1, 0.2), amplitude: float = 0.04, cycles: int = 3,
                 step: float = 1e-4, vmap: ValveMap | None = None) -> StrutCharacterisation:
    """Triangular runs (thesis §6.4–6.5) of each setting at each velocity (m/s), ±`amplitude` (m)."""
    vmap = strut_valve_map(design, table, spec, settings, evaluation) if vmap is None else vmap
    runs = tuple(run_triangle(Strut(spec, vmap, s), v, amplitude, cycles, step) for s in settings for v in velocities)
    return StrutCharacterisation(runs, gas_curves(spec, amplitude), amplitude)


def strut_characterisation(design: Design, table: Table, system: SystemSpec, evaluation: EvalSpec,
                           names: Sequence[str] | None = None,
                           velocities: Sequence[float] = (0.01, 0.05, 0.1, 0.2), amplitude: float = 0.04,
                           cycles: int = 3, step: float = 1e-4) -> StrutCharacterisation:
    """`characterise` the strut of `system` in the named settings (default all 14 of Table 6.1); SI arguments."""
    from .settings import SETTING_NAMES, named_setting

    spec = system.strut
    settings = [named_setting(design, spec, n) for n in (SETTING_NAMES if names is None else names)]
    return characterise(design, table, spec, settings, evaluation, velocities, amplitude, cycles, step)


def force_velocity(char: StrutCharacterisation, setting: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(velocity m/s, compression force N, extension force N) at x = 0 on the last cycle, per velocity."""
    runs = sorted((r for r in char.runs if r.setting == setting), key=lambda r: r.velocity)
    if not runs:
        raise KeyError(setting)
    comp, ext = [], []
    for r in runs:
        last = r.t >= r.t[-1] * (1.0 - 1.0 / max(1, round(r.t[-1] * r.velocity / (4 * char.amplitude))))
        for sign, out in ((1.0, comp), (-1.0, ext)):
            idx = np.nonzero(last & (np.sign(r.v) == sign))[0]
            k = idx[np.argmin(np.abs(r.x[idx]))]
            out.append(r.force[k])
    return np.array([r.velocity for r in runs]), np.array(comp), np.array(ext)


# -- the quarter car's force law -------------------------------------------------------------------------------
def strut_force_law(strut: Strut) -> StrutLaw:
    """The strut as the quarter car's force law (`quarter_car.ForceLaw`)."""
    return StrutLaw(strut)


@dataclass(frozen=True)
class Slip:
    """The strut moving (ẋ ≠ 0, or leaving rest with the sign of its mode)."""

    force: float  # N, pushing the masses apart: A_p·P + F_c·sign + stops
    internal_rate: tuple[float, float]  # m³/s, dV/dt of the large and small accumulators' gas
    dissipation: float  # W in the valves
    pressures: tuple[float, float, float]  # Pa: P_strut, P_acc,large, P_acc,small
    guards: tuple[float, ...]  # Pa: each valve's ΔP past its yield, forward and back (yield onsets and ends)


@dataclass(frozen=True)
class Hold:
    """The strut at rest (ẋ = 0): the force range it holds, and the flow between its accumulators."""

    low: float  # N: the least force it holds
    high: float  # N: the greatest
    internal_rate: tuple[float, float]  # m³/s
    dissipation: float  # W
    pressures: tuple[float, float, float]  # Pa: (P_strut range's low end, P_acc,large, P_acc,small)
    width: float  # Pa: the pressure range both valves hold; < 0 while oil flows between the accumulators
    p_high: float  # Pa: the range's high end


@dataclass(frozen=True)
class StrutLaw:
    """The strut as a force law of compression x, rate ẋ and its gas volumes, for the hybrid quarter car.

    Moving, the piston's flow A_p·ẋ splits between the valves at the one strut pressure P with
    q_1(P − p_1) + q_2(P − p_2) = A_p·ẋ (`Strut.pressure`); F = A_p·P + F_c·sign(ẋ) + F_stop(x). At rest the
    valves hold any P in [max(p_i − y_i), min(p_i + y_i)] (y_i their yield pressures), widened by the
    seal's ±F_c: the strut sticks while the force the masses need lies in that range. Where the range is
    empty, oil flows from one accumulator to the other through both valves, with the piston at rest.
    """

    strut: Strut
    _hint: list = field(default_factory=lambda: [math.nan], compare=False, repr=False)  # the last P: a start

    def internal_start(self) -> list[float]:
        """m³: the gas volumes at the static position."""
        return list(self.strut.initial_state()[:2])

    def internal_scale(self) -> list[float]:
        return list(self.strut.initial_state()[:2])

    def static_force(self) -> float:
        return self.strut.spec.static_load

    def pressure_scale(self) -> float:
        """Pa: the static pressure, the scale of the valves' yield guards."""
        return self.strut.spec.static_pressure

    def slip(self, x: float, rate: float, sign: int, internal: Sequence[float],
             damping: tuple[float, float] | None) -> Slip:
        strut, spec = self.strut, self.strut.spec
        gas = (strut.gas_pressure(0, internal[0]), strut.gas_pressure(1, internal[1]))
        p, q1, q2, y = strut.pressure(spec.piston_area * rate, sign, gas, damping, self._hint[0])
        self._hint[0] = p
        moving = sign if rate == 0.0 else (1.0 if rate > 0.0 else -1.0)
        force = spec.piston_area * p + spec.friction * moving + spec.stops.force(x)
        loss = (p - gas[0]) * q1 + (p - gas[1]) * q2 + spec.friction * abs(rate)
        return Slip(force, (-q1, -q2), loss, (p, gas[0], gas[1]),
                    (p - gas[0] - y[0], p - gas[0] + y[0], p - gas[1] - y[1], p - gas[1] + y[1]))

    def hold(self, x: float, internal: Sequence[float], damping: tuple[float, float] | None) -> Hold:
        strut, spec = self.strut, self.strut.spec
        gas = (strut.gas_pressure(0, internal[0]), strut.gas_pressure(1, internal[1]))
        lo, hi, q1, q2, width = strut.holding_range(gas, damping)
        area, fc, stop = spec.piston_area, spec.friction, spec.stops.force(x)
        return Hold(area * lo - fc + stop, area * hi + fc + stop, (-q1, -q2),
                    (lo - gas[0]) * q1 + (lo - gas[1]) * q2, (lo, gas[0], gas[1]), width, hi)

    def sampled_pressures(self, force: np.ndarray, x: np.ndarray, rate: np.ndarray,
                          internal: np.ndarray) -> np.ndarray:
        """Pa (3, n): P_strut from the strut force (N) less its stop and friction force, and both gas pressures."""
        spec = self.strut.spec
        stop = np.array([spec.stops.force(float(v)) for v in x])
        p = (force - stop - spec.friction * np.sign(rate)) / spec.piston_area
        gas = [spec.static_pressure * (s / internal[:, k]) ** n
               for k, (s, n) in enumerate(zip(self.strut._static, self.strut._n, strict=True))]
        return np.vstack([p, *gas])

    def stop_force(self, x: float) -> float:
        """N of the bump (+) or rebound (−) stop at compression x (m)."""
        return self.strut.spec.stops.force(x)

    def stop_guards(self, x: float) -> tuple[float, float]:
        return self.strut.spec.stops.guards(x)

    def stored_energy(self, x: np.ndarray, internal: np.ndarray) -> np.ndarray:
        """J in the gas (compression work from the static state) and the stops, at compressions x (m) and gas
        volumes `internal` (n, 2) m³."""
        stops = self.strut.spec.stops
        return self.strut.gas_energy(internal.T) + np.array([stops.energy(float(v)) for v in x])
