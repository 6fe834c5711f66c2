"""The valve's ΔP(q, I_damping, I_blocking) from the evaluator's own model, and its Bingham inverse q(ΔP).

The map is tabulated once per design: for each blocking-coil level and each damping-coil
current of a grid crowded towards 0 A, the lookup table's |H| profile (`table.profile`) goes through
`evaluation.gap.pressure_drop_for` (the code `mrvalve evaluate` runs) on a flow grid of 0 and
geometric flows up to the strut's largest flow. Between grid points ΔP is linear in flow and in
damping current, so for fixed currents ΔP(q) is piecewise linear, increasing, and starts at the
yield (blocking) pressure ΔP(0⁺). It is odd in q. The inverse is exact on that interpolant:
q(ΔP) = 0 for |ΔP| ≤ ΔP_yield, and the piecewise-linear inverse above, with its sign.

Evaluation in the time loop (`flow_at`) is pure Python on lists: a bisection over the flow grid.
"""

from __future__ import annotations

import bisect
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..base.errors import MrvalveError, MrvalveWarning
from ..design.model import Design
from ..evaluation.gap import gap_annulus, pressure_drop_for
from ..evaluation.spec import EvalSpec
from ..hydraulics.annulus import Annulus
from ..tables.table import Table

MIN_FLOW = 1e-7  # m³/s, the first geometric flow of the grid
FLOW_POINTS = 160  # geometric flows from MIN_FLOW to the largest flow
CURRENT_POINTS = 51  # damping-coil currents from 0 to the coil's largest current, I_max·(k/N)^CURRENT_POWER
CURRENT_POWER = 2.0
ROW_CACHE = 64  # interpolated ΔP rows kept per map


@dataclass(frozen=True)
class ValveMap:
    """ΔP (Pa, ≥ 0) of one valve design on [blocking level][damping current][flow].

    `currents` (A) is the damping coil's grid from 0, crowded towards 0 where τy(I) curves most; `levels` (A) the
    blocking-coil currents tabulated; `flows` (m³/s) starts at 0 (where the value is
    the yield pressure). `scale` is the valve ΔP scale already applied.
    """

    damping_coil: str
    blocking_coil: str
    currents: tuple[float, ...]
    levels: tuple[float, ...]
    flows: tuple[float, ...]
    dp: tuple[tuple[tuple[float, ...], ...], ...]
    yields: tuple[tuple[float, ...], ...]  # Pa [level][current]: the yield pressures, made strictly increasing
    scale: float = 1.0
    _rows: dict = field(default_factory=dict, compare=False, repr=False)  # `_mixed`'s cache

    # -- grid access -------------------------------------------------------------------------
    def level(self, blocking_current: float) -> int:
        """Index of a tabulated blocking-coil current (A)."""
        for k, value in enumerate(self.levels):
            if math.isclose(value, blocking_current, rel_tol=1e-9, abs_tol=1e-12):
                return k
        raise MrvalveError(f"blocking current {blocking_current:g} A is not tabulated "
                           f"(levels {', '.join(f'{v:g}' for v in self.levels)} A)")

    def bracket(self, current: float) -> tuple[int, float]:
        """(row j, weight w) of a damping current (A), clipped to the grid: ΔP = (1−w)·row j + w·row j+1."""
        c = self.currents
        if current <= 0.0:
            return 0, 0.0
        if current >= c[-1]:
            return len(c) - 2, 1.0
        j = bisect.bisect_right(c, current) - 1
        return j, (current - c[j]) / (c[j + 1] - c[j])

    def yield_pressure(self, current: float, level: int) -> float:
        """Pa: ΔP(0⁺), the pressure below which the valve passes no flow."""
        j, w = self.bracket(current)
        rows = self.dp[level]
        return (1.0 - w) * rows[j][0] + w * rows[j + 1][0]

    # -- the time loop's inverse ---------------------------------------------------------------
    def flow_at(self, dp: float, j: int, w: float, level: int, stiffness: float = 0.0) -> tuple[float, float]:
        """(q m³/s, dq/dΔP m³/(s·Pa)) with ΔP_valve(q) + stiffness·q = dp, odd in dp; q = 0 below the yield.

        `stiffness` (Pa·s/m³ ≥ 0) adds a linear term, such as a gas spring's
        pressure rise over the step (n·p/V·dt); it leaves the yield unchanged.
        """
        a, b = self.dp[level][j], self.dp[level][j + 1]
        sign = 1.0 if dp >= 0.0 else -1.0
        target = abs(dp)
        v = 1.0 - w
        if target <= v * a[0] + w * b[0]:
            return 0.0, 0.0
        q = self.flows
        lo, hi = 0, len(q) - 1
        f_hi = v * a[hi] + w * b[hi] + stiffness * q[hi]
        if target >= f_hi:  # beyond the grid: the last segment's slope
            lo = hi - 1
        else:
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if v * a[mid] + w * b[mid] + stiffness * q[mid] <= target:
                    lo = mid
                else:
                    hi = mid
        f_lo = v * a[lo] + w * b[lo] + stiffness * q[lo]
        f_up = v * a[lo + 1] + w * b[lo + 1] + stiffness * q[lo + 1]
        slope = (q[lo + 1] - q[lo]) / (f_up - f_lo)
        return sign * (q[lo] + (target - f_lo) * slope), slope

    def piece(self, dp: float, j: int, w: float, level: int) -> tuple[float, float, float, float]:
        """(q m³/s, dq/dΔP, ΔP_low, ΔP_high Pa): the flow at `dp` (Pa) and the linear piece of q(ΔP) holding it.

        q is linear in ΔP on [ΔP_low, ΔP_high] (signed); below the yield the piece is q = 0 on ±yield.
        """
        row = self._rows.get((j, w, level))
        if row is None:
            row = self._mixed(j, w, level)
        if row is None:  # a current seen once (skyhook): interpolate only where the search looks
            return self._piece_direct(dp, j, w, level)
        target = abs(dp)
        if target <= row[0]:
            return 0.0, 0.0, -row[0], row[0]
        q = self.flows
        lo = min(bisect.bisect_right(row, target), len(row) - 1) - 1
        f_lo, f_up = row[lo], row[lo + 1]
        top = f_up if target < row[-1] else math.inf
        slope = (q[lo + 1] - q[lo]) / (f_up - f_lo)
        flow = q[lo] + (target - f_lo) * slope
        return (flow, slope, f_lo, top) if dp >= 0.0 else (-flow, slope, -top, -f_lo)

    def _piece_direct(self, dp: float, j: int, w: float, level: int) -> tuple[float, float, float, float]:
        a, b = self.dp[level][j], self.dp[level][j + 1]
        v = 1.0 - w
        target = abs(dp)
        y = v * a[0] + w * b[0]
        if target <= y:
            return 0.0, 0.0, -y, y
        q = self.flows
        lo, hi = 0, len(q) - 1
        if target >= v * a[hi] + w * b[hi]:
            lo, top = hi - 1, math.inf
        else:
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if v * a[mid] + w * b[mid] <= target:
                    lo = mid
                else:
                    hi = mid
            top = v * a[lo + 1] + w * b[lo + 1]
        f_lo, f_up = v * a[lo] + w * b[lo], v * a[lo + 1] + w * b[lo + 1]
        slope = (q[lo + 1] - q[lo]) / (f_up - f_lo)
        flow = q[lo] + (target - f_lo) * slope
        return (flow, slope, f_lo, top) if dp >= 0.0 else (-flow, slope, -top, -f_lo)

    def _mixed(self, j: int, w: float, level: int) -> list[float] | None:
        """ΔP(q) on the flow grid at damping-current row j + w, cached (a passive run uses one or two); None
        once the cache is full (a run whose currents vary)."""
        if len(self._rows) >= ROW_CACHE:
            return None
        a, b = self.dp[level][j], self.dp[level][j + 1]
        row = [(1.0 - w) * x + w * y for x, y in zip(a, b, strict=True)] if w else list(a)
        self._rows[(j, w, level)] = row
        return row

    # -- vectorised views (tests, plots) ---------------------------------------------------------
    def pressure(self, flows, current: float, blocking_current: float) -> np.ndarray:
        """ΔP (Pa, odd in q) of flows (m³/s) at a damping current and a tabulated blocking current (A)."""
        row = self._row(current, self.level(blocking_current))
        q = np.asarray(flows, dtype=float)
        grid = np.asarray(self.flows)
        mag = np.interp(np.abs(q), grid, row)
        beyond = np.abs(q) > grid[-1]
        mag[beyond] = row[-1] + (np.abs(q[beyond]) - grid[-1]) * (row[-1] - row[-2]) / (grid[-1] - grid[-2])
        return np.where(q == 0.0, 0.0, np.sign(q) * mag)

    def flow(self, dps, current: float, blocking_current: float) -> np.ndarray:
        """q (m³/s) through the valve at ΔP (Pa): the inverse of `pressure`, zero below the yield."""
        k = self.level(blocking_current)
        j, w = self.bracket(current)
        return np.array([self.flow_at(float(p), j, w, k)[0] for p in np.atleast_1d(dps)])

    def _row(self, current: float, level: int) -> np.ndarray:
        j, w = self.bracket(current)
        rows = self.dp[level]
        return (1.0 - w) * np.asarray(rows[j]) + w * np.asarray(rows[j + 1])

    def yield_curve(self, level: int) -> tuple[np.ndarray, np.ndarray]:
        """(damping currents A, yield pressures Pa) at a blocking level."""
        return np.asarray(self.currents), np.array([row[0] for row in self.dp[level]])

    def current_for_yield(self, dp: float, level: int) -> float:
        """The damping current (A) whose yield pressure is `dp` (Pa), clipped to the grid (0 … largest)."""
        ys = self.yields[level]
        if dp <= ys[0]:
            return self.currents[0]
        if dp >= ys[-1]:
            return self.currents[-1]
        j = bisect.bisect_right(ys, dp) - 1
        w = (dp - ys[j]) / (ys[j + 1] - ys[j])
        return self.currents[j] + w * (self.currents[j + 1] - self.currents[j])


def valve_map(design: Design, table: Table, damping_coil: str, blocking_coil: str, levels: Sequence[float],
              max_flow: float, max_current: float | None = None, scale: float = 1.0, *, spec: EvalSpec,
              annulus: Annulus | None = None, current_points: int = CURRENT_POINTS,
              flow_points: int = FLOW_POINTS) -> ValveMap:
    """Tabulate ΔP of the design's valve for damping currents 0 … `max_current` (A, default the coil's
    operating current) × blocking `levels` (A) × flows 0, MIN_FLOW … `max_flow` (m³/s), times `scale`; ΔP
    by the `spec`'s pressure model in the gap `annulus` (m, default the spec's)."""
    names = [c.name for c in design.geometry.coils]
    kd, kb = names.index(damping_coil), names.index(blocking_coil)
    if max_current is None:
        max_current = design.geometry.coils[kd].operating_current or float(table.axes[kd][-1])
    if max_flow <= MIN_FLOW:
        raise MrvalveError(f"the largest flow {max_flow:g} m³/s must exceed {MIN_FLOW:g} m³/s")
    annulus = gap_annulus(design, spec.hydraulics.extra_length) if annulus is None else annulus
    probe = design.geometry.probes[0].name
    flows = np.concatenate([[0.0], np.geomspace(MIN_FLOW, max_flow, flow_points)])
    currents = max_current * np.linspace(0.0, 1.0, current_points) ** CURRENT_POWER
    dp = []
    for level in levels:
        rows = []
        for i in currents:
            point = [0.0] * len(names)
            point[kd], point[kb] = float(i), float(level)
            z, h = table.profile(probe, point)
            rows.append(tuple(_monotone(scale * pressure_drop_for(spec, annulus, flows, z, h).total, design)))
        dp.append(tuple(rows))
    yields = tuple(tuple((np.maximum.accumulate([row[0] for row in rows]) * (1.0 + 1e-12 * np.arange(len(rows)))
                          + 1e-9 * np.arange(len(rows))).tolist()) for rows in dp)
    return ValveMap(damping_coil, blocking_coil, tuple(currents.tolist()), tuple(float(v) for v in levels),
                    tuple(flows.tolist()), tuple(dp), yields, scale)


def _monotone(dp: np.ndarray, design: Design) -> list[float]:
    """ΔP(q) made strictly increasing (needed for the inverse); warns when the model itself was not."""
    steps = np.diff(dp)
    if np.any(steps <= 0.0):
        warnings.warn(f"{design.source}: the valve's ΔP(q) is not increasing in flow (e.g. hydraulics."
                      "field_loss_flow_lps); the strut uses its increasing envelope", MrvalveWarning, stacklevel=3)
        dp = np.maximum.accumulate(dp)
        dp = dp + 1e-9 * max(float(dp[-1]), 1.0) * np.arange(len(dp)) / len(dp)
    return dp.tolist()


def beyond_map(peak_flow: float, max_flow: float, what: str) -> str | None:
    """One warning line when `peak_flow` (m³/s, the largest |q| a run reached) passes the map's `max_flow`.

    Beyond the grid `flow_at` and `pressure` extrapolate ΔP linearly from the map's last segment: a figure
    the valve model never computed. None within the map. `what` names the run (``soft_0 at 100000 mm/s``).
    """
    if not peak_flow > max_flow:
        return None
    return (f"{what}: the valve flow reaches {peak_flow * 1e3:.4g} L/s, beyond the valve map's "
            f"{max_flow * 1e3:.4g} L/s (3 × piston area × strut.max_velocity_mm_s); ΔP there is extrapolated "
            "linearly, not computed: raise strut.max_velocity_mm_s or slow the input")
