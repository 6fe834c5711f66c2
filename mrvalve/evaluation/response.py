"""Lumped electrical step response of the valve's coils from a lookup table.

Each coil k is a circuit of its winding resistance R_k, a source resistance
Rs_k and a voltage source V_k stepped at t = 0:

    V_k = (R_k + Rs_k)·i_k + dλ_k/dt,      λ = λ(i_1 … i_N) from the table,

so saturation and the coupling between coils are in. With the incremental
inductance matrix L_d = ∂λ/∂i (the table's ``<coil>.L_incremental`` on the
diagonal, ``L_incremental[a,b]`` off it) the currents obey

    di/dt = L_d(i)⁻¹ · (V − (R + Rs)·i),

integrated here by a stiff solver (Radau). A coil that is not driven is held
at 0 V but stays closed through R + Rs, so induced currents flow in it; an
infinite source resistance leaves a coil open (its current stays zero).

For one coil the equation separates: dt = L_d(i) di / (V − R·i), so the time
to reach a current i is t(i) = ∫₀ⁱ L_d(i') / (V − R·i') di'. The weight
1/(V − R·i') grows without bound near the final current V/R, which is why the
95 % time is governed by L_d near the final current, not by L_d(0) and not by
the secant inductance that a FEMM user divides by R.

Self-heating: a winding may warm while its current flows. Its resistance
then follows R_k(t) = R_k(T0 + ΔT_k(t)) with ΔT_k(t) = rise·(1 − e^(−t/τ_th)),
the first-order thermal response to a heating power held constant from
t = 0; copper's resistivity is linear in T, so R_k(t) = R_k + ΔR_k·(1 − e^(−t/τ_th))
with ΔR_k = R_k(T0 + rise) − R_k(T0) exactly. The currents then obey
V = (R(t) + Rs)·i + L_d(i)·di/dt: they rise on the electrical time constant
(ms) towards about V/(R_k + Rs) and sag on τ_th (s) to V/(R_k + ΔR_k + Rs).
The separated quadrature no longer holds, so a heated coil is integrated
(LSODA for one coil, Radau for several: stiff solvers that take steps of a
sizeable part of τ_th once the electrical rise is over).

Quantities along a response (gap field, |H| profiles) come from `along`, and
`StepResponse.times` reads 63.2 % / 95 % times off any such signal.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import OptimizeResult  # what solve_ivp returns

from ..base.errors import MrvalveError
from ..base.risetime import LEVELS, first_crossing
from ..tables.table import Table, grid_interpolator

SETTLE_RTOL = 1e-6  # settled: every current within this × the current scale of its steady value
SIGNAL_SETTLE_RTOL = 1e-4  # `times`: change over the last 10 % of the run, × the signal's excursion
CAP_FACTOR = 200.0  # default runs give up after this many bounding time constants
RANGE_MARGIN = 1e-6  # of each axis span: how far past the table's edge integration error may go
RTOL = 1e-7  # coupled coils: the 63 %/95 % times move by ≲ 1e-6 against 1e-9, at 0.4× the steps
ATOL_REL = 1e-10  # × the current scale (A)
HEATED_RTOL, HEATED_ATOL_REL = 1e-9, 1e-11  # a heated run: its slow thermal sag is read to 1e-8 of the current
N_SAMPLES = 2001  # uniform samples added to the solver's own steps
SUBSTEPS = 8  # a heated run's samples added inside each solver step
# one heated coil (scalar, exact Jacobian): LSODA's compiled steps take ~1/4 of Radau's Python-level time for the
# same rtol/atol (currents within ~1e-8 of Radau's at HEATED_RTOL); several coils stay on Radau
SCALAR_METHOD = "LSODA"

InductanceFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class StepResponse:
    """Coil currents after a voltage step at t = 0.

    `t` in s; `currents` in A, shape (n_t, N) in the order of `coil_names`;
    `driven` the coils whose voltage stepped; `steady` the currents V/(R + Rs)
    the run settles to (A). A heated winding settles at its hot resistance,
    so `steady` is the hot V/(R_hot + Rs) and the current passes it (and
    nearly reaches the cold V/(R + Rs)) before sagging back to it.
    """

    t: np.ndarray
    currents: np.ndarray
    coil_names: tuple[str, ...]
    driven: tuple[str, ...]
    steady: np.ndarray

    def current(self, coil: str) -> np.ndarray:
        """The current of one coil over `t` (A)."""
        return self.currents[:, _index(self.coil_names, coil)]

    def times(self, signal: np.ndarray, levels: tuple[float, ...] = LEVELS) -> tuple[float, ...]:
        """First times (s) a signal sampled on `t` reaches each fraction of its change.

        The change runs from the first sample to the last, which must have
        settled: if the signal still moves by more than SIGNAL_SETTLE_RTOL of
        its largest excursion over the last 10 % of the run, this raises
        MrvalveError. A level the signal never reaches gives nan (also when the
        signal ends where it started). Between samples the crossing is
        interpolated linearly. For a signal starting at zero the fractions are
        those of its final value (t63 at 1 − 1/e = 63.2 %, t95 at 95 %). With
        a heated winding the final value is the hot one and the times are the
        first crossings of its fractions, during the electrical rise.
        """
        s = np.asarray(signal, dtype=float)
        if s.shape != self.t.shape:
            raise MrvalveError(f"the signal has shape {s.shape}; it must be sampled on the response's t {self.t.shape}")
        _require_settled(self.t, s)
        change = s[-1] - s[0]
        if change == 0.0:
            return tuple(math.nan for _ in levels)
        progress = (s - s[0]) / change
        return tuple(first_crossing(self.t, progress, level) for level in levels)


def _require_settled(t: np.ndarray, s: np.ndarray) -> None:
    excursion = float(np.max(np.abs(s - s[0])))
    tail = float(np.interp(0.9 * t[-1], t, s))
    if excursion > 0.0 and abs(s[-1] - tail) > SIGNAL_SETTLE_RTOL * excursion:
        raise MrvalveError(
            f"the signal is still changing at the end of the run (by {abs(s[-1] - tail) / excursion:.2e} of its "
            f"excursion over the last 10 % of {t[-1]:g} s); run longer (leave duration=None to run until settled)"
        )


# -- the step response -----------------------------------------------------------------------
def step_response(
    table: Table,
    voltages: Mapping[str, float],
    resistance: Mapping[str, float] | None = None,
    source_resistance: Mapping[str, float] | None = None,
    duration: float | None = None,
    initial: Mapping[str, float] | None = None,
    hot_resistance: Mapping[str, float] | None = None,
    thermal_time_constant: Mapping[str, float] | None = None,
) -> StepResponse:
    """Currents after stepping the coil voltages (V) from the `initial` currents (A, default 0).

    `resistance` (Ω) defaults to the table's winding resistances and
    `source_resistance` (Ω) to 0 for every coil left out; ``math.inf`` opens a
    coil. Coils not in `voltages` are held at 0 V. A coil in `hot_resistance`
    (Ω) heats: its winding resistance runs from `resistance` at t = 0 to the
    hot one as R + (R_hot − R)·(1 − e^(−t/τ)), τ (s) from
    `thermal_time_constant` (give both for the same coils). With `duration`
    (s) left None the run goes on until every current is within SETTLE_RTOL of
    the largest steady or initial current from its steady value V/(R_hot + Rs)
    (with heating: no earlier than the thermal settling time, when the
    quasi-static current V/(R(t) + Rs) is within half that of it); it gives up
    after CAP_FACTOR × τ_max past that time, where τ_max is the largest
    eigenvalue of L_d over the table divided by the smallest cold R + Rs (an
    upper bound of the slowest time constant of the linear circuit). A
    current leaving the table's range stops the run with a MrvalveError
    naming the coil.
    """
    names = table.coil_names
    r = _per_coil(names, resistance if resistance is not None else table.resistance, None, "resistance")
    rs = _per_coil(names, source_resistance or {}, 0.0, "source_resistance")
    v = _per_coil(names, voltages, 0.0, "voltages")
    i0 = _per_coil(names, initial or {}, 0.0, "initial")
    closed = _closed_coils(names, rs, v, i0, voltages)
    circuit = _circuit(names, r, rs, hot_resistance or {}, thermal_time_constant or {}, closed)
    cold, steady = np.zeros(len(names)), np.zeros(len(names))
    cold[closed] = v[closed] / circuit.cold
    steady[closed] = v[closed] / circuit.hot
    _check_inside(table, cold, "the steady current V/(R + Rs)")
    if circuit.heated:
        _check_inside(table, steady, "the hot steady current V/(R_hot + Rs)")
    _check_inside(table, i0, "the initial current")
    lmat = _inductance_function(table)
    scale = max(float(np.max(np.abs(cold))), float(np.max(np.abs(i0))))
    warms = bool(np.any((circuit.rise != 0.0) & (v[closed] != 0.0)))
    if (np.max(np.abs(i0 - steady)) <= SETTLE_RTOL * scale and not warms) or scale == 0.0:
        raise MrvalveError("the initial currents already equal the steady currents: nothing steps")
    if len(closed) == 1 and not circuit.heated:
        t, alone = _single_coil(table, lmat, int(closed[0]), float(circuit.cold[0]), i0, float(steady[closed[0]]),
                                scale, duration)
        currents = np.zeros((len(t), len(names)))
        currents[:, closed[0]] = alone
    else:
        rhs, jac = _equations(table, lmat, closed, circuit, v[closed], i0, cold)
        sol = _integrate(table, lmat, rhs, jac, closed, circuit, v[closed], i0, steady, scale, duration)
        t = np.unique(np.concatenate([_refined(sol.t) if circuit.heated else sol.t,
                                      np.linspace(0.0, sol.t[-1], N_SAMPLES)]))
        currents = np.zeros((len(t), len(names)))
        currents[:, closed] = sol.sol(t).T
    driven = tuple(n for n in names if n in voltages)
    return StepResponse(t, currents, names, driven, steady)


def _refined(t: np.ndarray, between: int = SUBSTEPS) -> np.ndarray:
    """The solver's steps t (s) with `between` evenly spaced instants added inside each.

    A heated run's large steps leave the uniform samples sparse over its fast
    electrical rise; these keep linear interpolation of the dense output
    (`times`, reconcile's resampling) within ~1e-5 of the step there.
    """
    fractions = np.arange(between + 1) / (between + 1)
    inner = (t[:-1, None] + np.diff(t)[:, None] * fractions).ravel()
    return np.concatenate([inner, t[-1:]])


@dataclass(frozen=True)
class _Circuit:
    """The closed coils' circuit resistance R + Rs (Ω) over time: cold + ΔR·(1 − e^(−t/τ)) for heated windings."""

    cold: np.ndarray  # Ω, R + Rs at the configured temperature
    rise: np.ndarray  # Ω, ΔR = R_hot − R (0 for a coil that does not heat)
    tau: np.ndarray  # s, thermal time constants (1 where rise is 0)

    @property
    def heated(self) -> bool:
        return bool(np.any(self.rise != 0.0))

    @property
    def hot(self) -> np.ndarray:
        """R_hot + Rs (Ω): what the circuit tends to."""
        return self.cold + self.rise

    def at(self, t: float) -> np.ndarray:
        """R(t) + Rs (Ω) at t (s); exactly `cold` when nothing heats."""
        if not self.heated:
            return self.cold
        return self.cold - self.rise * np.expm1(-t / self.tau)

    def settle_time(self, v: np.ndarray, tol: float) -> float:
        """When (s) every driven quasi-static current V/(R(t) + Rs) is within `tol` (A) of V/(R_hot + Rs); 0 if
        nothing heats.

        |V/(R(t) + Rs) − V/(R_hot + Rs)| <= |V|·ΔR·e^(−t/τ)/((R + Rs)(R_hot + Rs)).
        """
        sag = np.abs(v) * np.abs(self.rise) / (self.cold * self.hot)
        times = [tau * math.log(a / tol) for a, tau in zip(sag, self.tau, strict=True) if a > tol]
        return max(times, default=0.0)


def _circuit(names: tuple[str, ...], r: np.ndarray, rs: np.ndarray, hot: Mapping[str, float],
             tau: Mapping[str, float], closed: np.ndarray) -> _Circuit:
    """The closed coils' `_Circuit` from the per-coil hot resistances (Ω) and thermal time constants (s)."""
    if set(hot) != set(tau):
        odd = sorted(set(hot) ^ set(tau))
        raise MrvalveError(f"give hot_resistance and thermal_time_constant for the same coils, not only for "
                           f"{', '.join(odd)}")
    r_hot = _per_coil(names, hot, math.nan, "hot_resistance")
    taus = _per_coil(names, tau, 1.0, "thermal_time_constant")
    heated = np.isfinite(r_hot)
    for k in np.nonzero(heated)[0]:
        if not r_hot[k] > 0.0:
            raise MrvalveError(f"hot_resistance: coil {names[k]!r} needs a positive resistance, not {r_hot[k]:g} Ω")
        if not (taus[k] > 0.0 and math.isfinite(taus[k])):
            raise MrvalveError(f"thermal_time_constant: coil {names[k]!r} needs a positive time, not {taus[k]:g} s")
    rise = np.where(heated, r_hot - r, 0.0)[closed]
    return _Circuit(r[closed] + rs[closed], rise, np.where(rise != 0.0, taus[closed], 1.0))


Rhs = Callable[[float, np.ndarray], np.ndarray]


def _equations(table: Table, lmat: InductanceFn, closed: np.ndarray, circuit: _Circuit, v: np.ndarray,
               i0: np.ndarray, cold: np.ndarray) -> tuple[Rhs, Rhs | None]:
    """(di/dt, its Jacobian or None) of the closed coils: di/dt = L_d(i)⁻¹·(V − (R(t) + Rs)·i), in A/s.

    Several coils: the table's L_d matrix, interpolated linearly (by hand, see
    `_fast_inductance`), and a finite-difference Jacobian. One (heated) coil: the Hermite L_d of
    `_hermite_inductance`, as the quadrature path uses, so a heated and an
    unheated coil see the same inductance; in scalar arithmetic with the
    exact Jacobian, which makes a 30 s run take a few hundred steps in ~0.3 s.
    """
    lo, hi = _bounds(table)
    if len(closed) > 1:
        full = i0.copy()
        matrix = _fast_inductance(table, lmat)
        block, low, high = np.ix_(closed, closed), lo[closed], hi[closed]

        def rhs(t, y):
            full[closed] = np.clip(y, low, high)
            return np.linalg.solve(matrix(full)[block], v - circuit.at(t) * y)

        return rhs, None
    k = int(closed[0])
    hermite = _hermite_inductance(table, lmat, k, i0)
    if np.any(hermite(np.linspace(min(i0[k], cold[k]), max(i0[k], cold[k]), 2001)) <= 0.0):
        raise MrvalveError(_not_positive(table, k, float(i0[k]), float(cold[k]), float(v[0])))
    inductance = _scalar_piecewise(hermite)
    r0, dr, tau, vk, low, high = (float(circuit.cold[0]), float(circuit.rise[0]), float(circuit.tau[0]),
                                  float(v[0]), float(lo[k]), float(hi[k]))

    def scalar_rhs(t, y):
        r = r0 - dr * math.expm1(-t / tau)
        return np.array([(vk - r * y[0]) / inductance(min(max(y[0], low), high))[0]])

    def jac(t, y):
        r = r0 - dr * math.expm1(-t / tau)
        ell, slope = inductance(min(max(y[0], low), high))
        return np.array([[-r / ell - (vk - r * y[0]) * slope / ell**2]])

    return scalar_rhs, jac


MAX_PLAUSIBLE_VOLTS = 1000.0  # V: a valve coil's supply is tens of volts; a step above this is likely mV


def _not_positive(table: Table, k: int, start: float, steady: float, volts: float) -> str:
    """Why a coil's step cannot be integrated: L_d ≤ 0 between `start` and `steady` (A) at `volts` (V)."""
    name = table.coil_names[k]
    said = (f"the table's incremental inductance of coil {name!r} is not positive between {start:.4g} and "
            f"{steady:.4g} A, the steady current V/R of the {volts:.5g} V step")
    if abs(volts) > MAX_PLAUSIBLE_VOLTS:
        return (f"{said}: {volts:.5g} V is over the {MAX_PLAUSIBLE_VOLTS:g} V a valve coil is driven at and looks "
                f"like mV ({volts / 1e3:.5g} V?); check the step's voltage (its file's sidecar voltage_V, a "
                "V_<coil> column or --step)")
    return f"{said}; the valve is saturated past what the table resolves: check the voltage and the resistance"


def _scalar_piecewise(poly) -> Callable[[float], tuple[float, float]]:
    """(p(x), p'(x)) of a scipy PPoly at a float x, by bisection and Horner (10× faster than calling it).

    Outside its breakpoints the end pieces extrapolate, as PPoly does.
    """
    xs = poly.x.tolist()
    pieces = poly.c.T.tolist()  # per piece, the coefficients of (x − x_j)^m, highest power first
    last = len(xs) - 2

    def value_and_slope(x):
        j = min(max(bisect.bisect_right(xs, x) - 1, 0), last)
        d = x - xs[j]
        value, slope = 0.0, 0.0
        for c in pieces[j]:
            slope = slope * d + value
            value = value * d + c
        return value, slope

    return value_and_slope


def _single_coil(table: Table, lmat: InductanceFn, k: int, r_total: float, i0: np.ndarray, steady: float,
                 scale: float, duration: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(t s, i A) of the only closed coil, by the quadrature t(i) = ∫ L_d(i')/(V − R·i') di'.

    L_d(i) = dλ/di of the cubic Hermite interpolant of the table's λ and
    L_incremental at its nodes (`_hermite_inductance`), sampled on a fine
    grid of currents that crowds towards I∞; between samples L_d is taken
    linear, so each piece integrates in closed form: with w = I∞ − i,
    Δt = [(L0 + b·w0)·ln(w0/w1) − b·(w0 − w1)]/R, b the slope of L_d.
    """
    start = float(i0[k])
    span = steady - start
    axis = table.axes[k]
    nodes = (axis - start) / span
    progress = np.unique(np.concatenate([
        np.linspace(0.0, 0.99, 2000), 1.0 - np.geomspace(1e-2, SETTLE_RTOL * scale / abs(span) * 1e-3, 1000),
        nodes[(nodes > 0.0) & (nodes < 1.0)],
    ]))
    i = start + span * progress
    inductance = _hermite_inductance(table, lmat, k, i0)(i)
    if np.any(inductance <= 0.0):
        raise MrvalveError(_not_positive(table, k, start, steady, steady * r_total))
    w = steady - i
    w0, w1, l0 = w[:-1], w[1:], inductance[:-1]
    slope = np.diff(inductance) / np.diff(i)
    dt = ((l0 + slope * w0) * np.log(w0 / w1) - slope * (w0 - w1)) / r_total
    t = np.concatenate([[0.0], np.cumsum(dt)])
    settled = float(np.interp(SETTLE_RTOL * scale / abs(span), (1.0 - progress)[::-1], t[::-1]))
    if duration is not None and duration <= 0:
        raise MrvalveError(f"duration must be positive, not {duration:g} s")
    t_end = settled if duration is None else float(duration)
    samples = np.unique(np.concatenate([t[t < t_end], np.linspace(0.0, t_end, N_SAMPLES)]))
    return samples, np.interp(samples, t, i, right=steady)


def _hermite_inductance(table: Table, lmat: InductanceFn, k: int, at: np.ndarray) -> Callable:
    """L_d(i_k) (H) along coil k's axis, the other coils at `at` (A): dλ/di of the C¹ cubic through λ and L_d.

    λ(i) of a saturating coil is smooth, but L_d falls steeply through the
    knee; interpolating L_d linearly between 11 nodes puts the step response
    10–20 % off, while the Hermite cubic of λ, which uses the exact L_d at
    the nodes, is within 1 % with 9 nodes (tests/test_response.py).
    """
    axis = table.axes[k]
    name = table.coil_names[k]
    point = at.copy()
    lam, slope = np.empty(len(axis)), np.empty(len(axis))
    flux = grid_interpolator(table.axes, _quantity(table, f"{name}.flux_linkage"))
    for j, current in enumerate(axis):
        point[k] = current
        lam[j] = flux(point.reshape(1, -1))[0]
        slope[j] = lmat(point)[k, k]
    return CubicHermiteSpline(axis, lam, slope).derivative()


def _closed_coils(names: tuple[str, ...], rs: np.ndarray, v: np.ndarray, i0: np.ndarray,
                  voltages: Mapping[str, float]) -> np.ndarray:
    open_ = np.isinf(rs)
    for k in np.nonzero(open_)[0]:
        if names[k] in voltages:
            raise MrvalveError(f"coil {names[k]!r} is open (infinite source resistance) and cannot be driven")
        if i0[k] != 0.0:
            raise MrvalveError(f"coil {names[k]!r} is open (infinite source resistance); its initial current must be 0")
    if open_.all():
        raise MrvalveError("every coil is open (infinite source resistance): there is no circuit to step")
    return np.nonzero(~open_)[0]


def _integrate(table: Table, lmat: InductanceFn, rhs: Rhs, jac: Rhs | None, closed: np.ndarray,
               circuit: _Circuit, v: np.ndarray, i0: np.ndarray, steady: np.ndarray, scale: float,
               duration: float | None) -> OptimizeResult:
    """Integrate the closed coils' currents (A) over time (s) from `_equations`; stop on leaving the table or on
    settling (`lmat`, the table's L_d matrix, bounds the time constant)."""
    lo, hi = _bounds(table)
    events = _range_events(closed, lo, hi)
    if duration is None:
        tol = SETTLE_RTOL * scale
        warm = circuit.settle_time(v, 0.5 * tol)
        settle = _settle_event(steady[closed], tol, warm)
        t_end = CAP_FACTOR * _tau_bound(table, lmat, closed, circuit.cold) + warm
        events = [*events, settle]
    else:
        if duration <= 0:
            raise MrvalveError(f"duration must be positive, not {duration:g} s")
        t_end = float(duration)
    options = {} if jac is None else {"jac": jac}
    rtol, atol = (HEATED_RTOL, HEATED_ATOL_REL) if circuit.heated else (RTOL, ATOL_REL)
    method = SCALAR_METHOD if jac is not None else "Radau"
    sol = solve_ivp(rhs, (0.0, t_end), i0[closed], method=method, dense_output=True, events=events,
                    rtol=rtol, atol=atol * scale, **options)
    if not sol.success:
        raise MrvalveError(f"the step response failed to integrate: {sol.message}")
    _raise_if_left_table(table, sol, closed)
    if duration is None and sol.status != 1:
        raise MrvalveError(f"the currents did not settle within {t_end:g} s; give a duration to run that long anyway")
    return sol


def _range_events(closed: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[Callable]:
    events = []
    for j, k in enumerate(closed):
        for side, bound in ((1.0, lo[k]), (-1.0, hi[k])):
            def leaves(_t, y, j=j, side=side, bound=bound):
                return side * (y[j] - bound)
            leaves.terminal, leaves.direction = True, -1
            events.append(leaves)
    return events


def _settle_event(target: np.ndarray, tol: float, not_before: float = 0.0) -> Callable:
    """Terminal event: every current within `tol` (A) of `target`, and t (s) past `not_before` when that is > 0."""
    def settled(t, y):
        gap = float(np.max(np.abs(y - target))) - tol
        return gap if not_before == 0.0 else max(gap, tol * (not_before - t) / not_before)
    settled.terminal, settled.direction = True, -1
    return settled


def _raise_if_left_table(table: Table, sol: OptimizeResult, closed: np.ndarray) -> None:
    for e, hits in enumerate(sol.t_events[: 2 * len(closed)]):
        if len(hits):
            k = closed[e // 2]
            value = sol.y_events[e][0][e // 2]
            axis = table.axes[k]
            raise MrvalveError(
                f"the current of coil {table.coil_names[k]!r} left the table's range ({axis[0]:g} … {axis[-1]:g} A) "
                f"at t = {hits[0] * 1e3:.4g} ms, reaching {value:.4g} A; {_extend_hint(table, k, value)}, "
                f"or open the coil with an infinite source resistance"
            )


def _extend_hint(table: Table, k: int, value: float) -> str:
    """How to widen coil k's table axis (A) so that it covers `value` with some room."""
    axis, name = table.axes[k], table.coil_names[k]
    span = max(axis[-1] - axis[0], abs(value))
    lo = min(axis[0], value - 0.5 * span) if value < axis[0] else axis[0]
    hi = max(axis[-1], value + 0.1 * span) if value > axis[-1] else axis[-1]
    return f"extend tables.currents.{name} (e.g. {{min: {lo:.3g}, max: {hi:.3g}, steps: 11}}) and rebuild the table"


def _tau_bound(table: Table, lmat: InductanceFn, closed: np.ndarray, r_total: np.ndarray) -> float:
    """Largest eigenvalue of L_d over the table's grid (H) / smallest R + Rs (Ω), in s."""
    largest = 0.0
    for idx in np.ndindex(*table.shape):
        point = np.array([a[i] for a, i in zip(table.axes, idx, strict=True)])
        sub = lmat(point)[np.ix_(closed, closed)]
        largest = max(largest, float(np.max(np.linalg.eigvalsh(sub))))
    if largest <= 0.0:
        raise MrvalveError("the table's incremental inductance is not positive anywhere")
    return largest / float(np.min(r_total))


# -- table access -------------------------------------------------------------------------------
def incremental_inductance(table: Table, currents: Mapping[str, float]) -> np.ndarray:
    """The symmetric incremental inductance matrix ∂λ/∂i (H) at coil currents (A)."""
    point = _per_coil(table.coil_names, currents, None, "currents")
    _check_inside(table, point, "the current")
    return _inductance_function(table)(point)


def _inductance_function(table: Table) -> InductanceFn:
    interp = grid_interpolator(table.axes, _inductance_stack(table))
    return lambda point: interp(np.asarray(point, dtype=float).reshape(1, -1))[0]


def _inductance_stack(table: Table) -> np.ndarray:
    """The L_d matrix (H) at every grid node, shape table.shape + (N, N)."""
    names = table.coil_names
    n = len(names)
    stack = np.zeros(table.shape + (n, n))
    for a in range(n):
        stack[..., a, a] = _quantity(table, f"{names[a]}.L_incremental")
        for b in range(a + 1, n):
            mutual = _mutual(table, names[a], names[b])
            stack[..., a, b] = stack[..., b, a] = mutual
    return stack


def _fast_inductance(table: Table, lmat: InductanceFn) -> InductanceFn:
    """`lmat` (linear interpolation of L_d, extrapolating) at one point, by hand: equal to round-off, ~8× faster.

    Falls back to `lmat` for an axis with a single current.
    """
    axes = [np.asarray(a, dtype=float) for a in table.axes]
    if any(len(a) < 2 for a in axes):
        return lmat
    stack = _inductance_stack(table)
    n = stack.shape[-1]
    flat = stack.reshape(-1, n * n)
    lists = [a.tolist() for a in axes]
    strides = np.cumprod([1] + [len(a) for a in axes[:0:-1]])[::-1].tolist()  # C order of the node index
    corners = list(itertools.product((0, 1), repeat=len(axes)))

    def at(point):
        base, weights = 0, [1.0] * len(corners)
        offsets = [0] * len(corners)
        for d, (grid, x) in enumerate(zip(lists, np.asarray(point, dtype=float).tolist(), strict=True)):
            j = min(max(bisect.bisect_right(grid, x) - 1, 0), len(grid) - 2)
            w = (x - grid[j]) / (grid[j + 1] - grid[j])
            base += j * strides[d]
            for m, corner in enumerate(corners):
                weights[m] *= w if corner[d] else 1.0 - w
                offsets[m] += corner[d] * strides[d]
        return (np.array(weights) @ flat[[base + o for o in offsets]]).reshape(n, n)

    return at


def _mutual(table: Table, a: str, b: str) -> np.ndarray:
    for name in (f"L_incremental[{a},{b}]", f"L_incremental[{b},{a}]"):
        if name in table.quantities:
            return table.quantities[name]
    raise MrvalveError(f"the table has no mutual inductance L_incremental[{a},{b}]; rebuild it with `mrvalve tables`")


def _quantity(table: Table, name: str) -> np.ndarray:
    if name not in table.quantities:
        raise MrvalveError(f"the table has no quantity {name!r} (it has: {', '.join(sorted(table.quantities))})")
    return table.quantities[name]


def along(table: Table, response: StepResponse, quantity: str) -> np.ndarray:
    """A table quantity evaluated at the currents of every sample of a response.

    A scalar quantity (e.g. ``gap.active_H[0]`` in A/m) gives shape (n_t,); a
    probe name (e.g. ``gap``) gives its |H| profile (A/m), shape (n_t, n_z),
    sampled at the probe's heights ``table.profiles[probe][0]`` (m).
    """
    if response.coil_names != table.coil_names:
        raise MrvalveError(f"the response's coils {response.coil_names} are not the table's {table.coil_names}")
    lo, hi = _bounds(table)
    _check_inside(table, response.currents.min(axis=0), "the current")
    _check_inside(table, response.currents.max(axis=0), "the current")
    points = np.clip(response.currents, lo, hi)
    values = table.profiles[quantity][1] if quantity in table.profiles else _quantity(table, quantity)
    return grid_interpolator(table.axes, values)(points)


def time_constant(
    table: Table,
    coil: str,
    current: float | Mapping[str, float],
    resistance: float | None = None,
    source_resistance: float = 0.0,
) -> float:
    """The L/R estimate (s) with the secant inductance λ/i of `coil` at `current` (A).

    This is the figure FEMM users quote. A bare current sets `coil` alone,
    the other coils at 0 A; a mapping sets every coil. `resistance` (Ω)
    defaults to the table's. At zero current the secant becomes the
    incremental inductance.
    """
    k = _index(table.coil_names, coil)
    currents = current if isinstance(current, Mapping) else {coil: float(current)}
    point = _per_coil(table.coil_names, currents, 0.0, "current")
    _check_inside(table, point, "the current")
    r = table.resistance[coil] if resistance is None else float(resistance)
    if point[k] == 0.0:
        inductance = incremental_inductance(table, dict(zip(table.coil_names, point, strict=True)))[k, k]
    else:
        inductance = table.interpolate(f"{coil}.flux_linkage", point) / point[k]
    return float(inductance) / (r + source_resistance)


# -- small helpers ----------------------------------------------------------------------------------
def _index(names: tuple[str, ...], coil: str) -> int:
    if coil not in names:
        raise MrvalveError(f"no coil named {coil!r} (coils: {', '.join(names)})")
    return names.index(coil)


def _per_coil(names: tuple[str, ...], values: Mapping[str, float], default: float | None, what: str) -> np.ndarray:
    unknown = [k for k in values if k not in names]
    if unknown:
        raise MrvalveError(f"{what}: no coil named {', '.join(map(repr, unknown))} (coils: {', '.join(names)})")
    if default is None and any(n not in values for n in names):
        missing = [n for n in names if n not in values]
        raise MrvalveError(f"{what}: give a value for coil(s) {', '.join(missing)}")
    return np.array([float(values.get(n, default)) for n in names])


def _bounds(table: Table) -> tuple[np.ndarray, np.ndarray]:
    lo = np.array([a[0] for a in table.axes])
    hi = np.array([a[-1] for a in table.axes])
    margin = RANGE_MARGIN * (hi - lo) + 1e-12
    return lo - margin, hi + margin


def _check_inside(table: Table, currents: np.ndarray, what: str) -> None:
    lo, hi = _bounds(table)
    for k, value in enumerate(currents):
        if not lo[k] <= value <= hi[k]:
            axis, name = table.axes[k], table.coil_names[k]
            raise MrvalveError(
                f"{what} {value:.4g} A of coil {name!r} lies outside the table ({axis[0]:g} … {axis[-1]:g} A); "
                f"{_extend_hint(table, k, value)}"
            )
