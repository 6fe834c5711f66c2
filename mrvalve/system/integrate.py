"""Adaptive integration of a hybrid (mode-switching) ODE with located events: Bogacki–Shampine 3(2).

A `Hybrid` system has a mode (any value) and, in each mode, a right-hand side and guard functions.
An event is a guard moving between its sides (≥ 0, < 0) over a step. The step is then cut at the event, which is located
to `EVENT_TIME_TOL` on the step's cubic Hermite interpolant, and the system's `jump` gives the state
and mode after it (the same mode for a kink, e.g. a tyre leaving the road; another for a switch,
e.g. the strut sticking). Steps restart after every event, so the third-order scheme never steps
over a kink or a switch.

Guards are dimensionless (scaled by the system). After a kink the guard is not watched again until it
has moved `DEADBAND` away from zero, so a solution that lingers on a kink (a valve held just at its
yield) is stepped by the error control alone instead of chattering through events.

Error control is per step, on the embedded second-order solution: max_i |e_i| / (tol·scale_i) ≤ 1,
with a fixed absolute `scale` per component (an infinite scale leaves a component, such as an energy
tally, out of the control). Outputs are sampled at given times from the Hermite interpolant, which is
third-order accurate like the steps.

Pure Python on lists of floats: the systems here have a handful of states, for which numpy's per-call
overhead would dominate.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from ..base.errors import MrvalveError

EVENT_TIME_TOL = 1e-8  # s: an event's bracket is narrowed to this (a state error of order this times a jump in rate)
MAX_EVENT_ITERATIONS = 60
SAFETY, GROW, SHRINK = 0.9, 4.0, 0.2  # step-size controller
MIN_STEP = 1e-12  # s
ZENO_EVENTS = 1000  # events within ZENO_SPAN s of each other: the switching chatters
ZENO_SPAN = 1e-6
DEADBAND = 1e-6  # a kink's guard, once located, is watched again after it moves this far from 0


class Hybrid(Protocol):
    """A mode-switching ODE y' = f(t, y; mode) with guards g(t, y; mode) whose sign changes are events."""

    def derivative(self, t: float, y: list[float], mode: Any) -> list[float]: ...

    def guards(self, t: float, y: list[float], mode: Any) -> list[float]: ...

    def jump(self, t: float, y: list[float], mode: Any, index: int) -> tuple[list[float], Any]:
        """The state and mode just after guard `index` changed sign at t (y is the state there)."""


@dataclass(frozen=True)
class Event:
    t: float  # s
    index: int  # the guard
    mode: Any  # the mode after it


@dataclass(frozen=True)
class Trajectory:
    """States at the sample times (one list per sample), the events, and the work done."""

    samples: list[list[float]]
    modes: list[Any]  # the mode at each sample
    events: tuple[Event, ...]
    steps: int
    rejected: int
    evaluations: int


def integrate(system: Hybrid, y0: Sequence[float], mode: Any, t_end: float, tol: float, scale: Sequence[float],
              sample_times: Sequence[float], max_step: float = math.inf, first_step: float = 1e-4) -> Trajectory:
    """Integrate `system` from t = 0, state `y0`, in `mode`, to `t_end` (s); sample at `sample_times` (s, sorted)."""
    inv = [0.0 if not math.isfinite(s) else 1.0 / (tol * s) for s in scale]
    t, y = 0.0, list(y0)
    f = system.derivative(t, y, mode)
    g = system.guards(t, y, mode)
    h = min(first_step, max_step, t_end)
    samples: list[list[float]] = []
    modes: list[Any] = []
    events: list[Event] = []
    k = 0  # next sample
    n_samples = len(sample_times)
    while k < n_samples and sample_times[k] <= 0.0:
        samples.append(list(y))
        modes.append(mode)
        k += 1
    steps = rejected = 0
    evals = 1
    armed = [True] * len(g)
    while t < t_end:
        h = min(h, max_step, t_end - t)
        if h < MIN_STEP:
            if t_end - t < MIN_STEP:
                break
            raise MrvalveError(f"the integration step fell below {MIN_STEP:g} s at t = {t:.6g} s (mode {mode!r})")
        y1, f1, err = _step(system, t, y, f, h, mode, inv)
        evals += 3
        if err > 1.0:
            rejected += 1
            h *= max(SHRINK, SAFETY * err ** (-1 / 3))
            continue
        steps += 1
        t1 = t + h
        g1 = system.guards(t1, y1, mode)
        for i, b in enumerate(g1):
            if not armed[i] and abs(b) > DEADBAND:
                armed[i] = True
        hit = _first_event(system, t, y, f, t1, y1, f1, g, g1, mode, armed)
        if hit is None:
            k = _sample(samples, modes, mode, sample_times, k, t, y, f, t1, y1, f1)
            t, y, f, g = t1, y1, f1, g1
        else:
            te, index = hit
            k = _sample(samples, modes, mode, sample_times, k, t, y, f, t1, y1, f1, until=te)
            ye = _hermite(t, y, f, t1, y1, f1, te)
            ye, new = system.jump(te, ye, mode, index)
            events.append(Event(te, index, new))
            _check_zeno(events)
            t, y = te, ye
            f = system.derivative(t, y, new)
            g = system.guards(t, y, new)
            evals += 1
            if new == mode:
                armed[index] = False
            else:
                armed = [True] * len(g)
            mode = new
        h *= min(GROW, SAFETY * err ** (-1 / 3)) if err > 0.0 else GROW
    while k < n_samples:  # samples at t_end within rounding
        samples.append(list(y))
        modes.append(mode)
        k += 1
    return Trajectory(samples, modes, tuple(events), steps, rejected, evals)


def _step(system: Hybrid, t: float, y: list[float], f: list[float], h: float, mode: Any,
          inv: list[float]) -> tuple[list[float], list[float], float]:
    """One Bogacki–Shampine step: (y(t+h), f there, the error norm)."""
    y2 = [a + 0.5 * h * b for a, b in zip(y, f, strict=True)]
    k2 = system.derivative(t + 0.5 * h, y2, mode)
    y3 = [a + 0.75 * h * b for a, b in zip(y, k2, strict=True)]
    k3 = system.derivative(t + 0.75 * h, y3, mode)
    y1 = [a + h * (2 / 9 * b + 1 / 3 * c + 4 / 9 * d) for a, b, c, d in zip(y, f, k2, k3, strict=True)]
    k4 = system.derivative(t + h, y1, mode)
    err = 0.0
    for b, c, d, e, w in zip(f, k2, k3, k4, inv, strict=True):
        if w:
            err = max(err, abs(h * (-5 / 72 * b + 1 / 12 * c + 1 / 9 * d - 1 / 8 * e)) * w)
    return y1, k4, err


def _hermite(t0: float, y0: list[float], f0: list[float], t1: float, y1: list[float], f1: list[float],
             t: float) -> list[float]:
    """The cubic Hermite interpolant of the step at t."""
    h = t1 - t0
    s = (t - t0) / h
    h10, h01, h11 = h * s * (1 - s) ** 2, s * s * (3 - 2 * s), h * s * s * (s - 1)
    return [a + h01 * (c - a) + h10 * b + h11 * d for a, b, c, d in zip(y0, f0, y1, f1, strict=True)]


def _crossed(a: float, b: float) -> bool:
    """Whether a guard moved between its sides, ≥ 0 and < 0 (a guard at 0 has not left the ≥ 0 side)."""
    return (a >= 0.0) != (b >= 0.0)


def _first_event(system: Hybrid, t0, y0, f0, t1, y1, f1, g0, g1, mode, armed) -> tuple[float, int] | None:
    """(t just past the earliest side change, its guard) within the step, or None.

    The guards that changed side are ordered by their linear root estimate; the first is located, and any
    other that had already changed side by then is located before it in turn.
    """
    step = (t0, y0, f0, t1, y1, f1)
    pending = [(i, a, b) for i, (a, b) in enumerate(zip(g0, g1, strict=True)) if armed[i] and _crossed(a, b)]
    lo, hi = t0, t1
    best: tuple[float, int] | None = None
    located: set[int] = set()
    while pending:
        pending.sort(key=lambda c: c[1] / (c[1] - c[2]) if c[1] != c[2] else 0.0)
        i, a, b = pending[0]
        te = _locate(system, i, step, lo, hi, a, b, mode)
        best = (te, i)
        located.add(i)
        gm = system.guards(te, _hermite(*step, te), mode)
        pending = [(j, g0[j], gm[j]) for j in range(len(g0))
                   if armed[j] and j not in located and _crossed(g0[j], gm[j])]
        hi = te
    return best


def _locate(system: Hybrid, i: int, step: tuple, lo: float, hi: float, g_lo: float, g_hi: float, mode) -> float:
    """The right end of a bracket ≤ EVENT_TIME_TOL wide around guard i's root in [lo, hi] (Illinois regula falsi)."""
    side = 0
    for _ in range(MAX_EVENT_ITERATIONS):
        if hi - lo <= EVENT_TIME_TOL:
            break
        tm = hi - g_hi * (hi - lo) / (g_hi - g_lo) if g_hi != g_lo else 0.5 * (lo + hi)
        if not lo < tm < hi:
            tm = 0.5 * (lo + hi)
        gm = system.guards(tm, _hermite(*step, tm), mode)[i]
        if _crossed(g_lo, gm):
            hi, g_hi = tm, gm
            if side == -1:
                g_lo *= 0.5
            side = -1
        else:
            lo, g_lo = tm, gm
            if side == 1:
                g_hi *= 0.5
            side = 1
    return hi


def _sample(samples, modes, mode, times, k, t0, y0, f0, t1, y1, f1, until: float | None = None) -> int:
    """Append the samples in (t0, t1] (or (t0, until]) from the step's interpolant; the next sample's index."""
    end = t1 if until is None else until
    n = len(times)
    while k < n and times[k] <= end:
        samples.append(_hermite(t0, y0, f0, t1, y1, f1, times[k]))
        modes.append(mode)
        k += 1
    return k


def _check_zeno(events: list[Event]) -> None:
    if len(events) > ZENO_EVENTS and events[-1].t - events[-1 - ZENO_EVENTS].t < ZENO_SPAN:
        raise MrvalveError(f"{ZENO_EVENTS} events within {ZENO_SPAN:g} s at t = {events[-1].t:.6g} s: the "
                           f"switching chatters (last mode {events[-1].mode!r})")
