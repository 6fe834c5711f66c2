"""Where a model and measurements disagree: noise level, gap figures and systematic regions.

The noise of a measured series is estimated from the data alone: each point
is compared with the straight line through its two neighbours, and the
median of those deviations (scaled for its variance, 1.4826·MAD) gives σ.
A smooth signal's curvature hardly enters when the samples are dense, and
the median ignores the few points at a sharp edge.

A region is systematic when the model's mean residual over it is more than
`Z_SYSTEMATIC` standard errors (σ/√n) from zero: under pure noise that
happens with p ≈ 6e-5 per region, so a report of ~30 regions raises a false
alarm about once in 500 datasets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import singledispatch

import numpy as np

from .measured import FieldCurve, FlowCurve, Measurement, Step

Z_SYSTEMATIC = 4.0
MAD_SCALE = 1.4826
STEP_EDGES = (0.0, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0, 10.0, math.inf)  # s
SLOW_RATIO = 1.15  # timing ratios beyond this are reported as "× slow / fast"


def noise_level(x: np.ndarray, y: np.ndarray) -> float:
    """σ of `y` (its unit) sampled at increasing `x`, from deviations off the neighbours' chords."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) < 3:
        return math.nan
    h1, h2 = np.diff(x)[:-1], np.diff(x)[1:]
    ok = (h1 > 0) & (h2 > 0)
    h1, h2 = h1[ok], h2[ok]
    chord = (h2 * y[:-2][ok] + h1 * y[2:][ok]) / (h1 + h2)
    deviation = y[1:-1][ok] - chord
    factor = np.sqrt(1.0 + (h1**2 + h2**2) / (h1 + h2) ** 2)
    return float(MAD_SCALE * np.median(np.abs(deviation) / factor)) if len(deviation) else math.nan


@singledispatch
def _groups(m: Measurement) -> list[np.ndarray]:
    """Row indices of each series of a measurement, in the order of its x."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@_groups.register
def _(m: Step) -> list[np.ndarray]:
    return [np.arange(len(m.t))]


@_groups.register
def _(m: FlowCurve) -> list[np.ndarray]:
    return _series_by(m, m.currents)


@_groups.register
def _(m: FieldCurve) -> list[np.ndarray]:
    return _series_by(m, np.delete(m.currents, m.varied, axis=1))  # the currents of every other coil


def _series_by(m: FlowCurve | FieldCurve, setting: np.ndarray) -> list[np.ndarray]:
    """Rows with equal `setting` rows, each series sorted by x."""
    _, index = np.unique(setting, axis=0, return_inverse=True)
    x = abscissa(m)
    return [rows[np.argsort(x[rows], kind="stable")]
            for rows in (np.nonzero(index.ravel() == k)[0] for k in range(index.max() + 1))]


@singledispatch
def abscissa(m: Measurement) -> np.ndarray:
    """The x of a measurement's points: flow (m³/s), time (s) or the most-varied coil current (A)."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@abscissa.register
def _(m: FlowCurve) -> np.ndarray:
    return m.flow


@abscissa.register
def _(m: FieldCurve) -> np.ndarray:
    return m.currents[:, m.varied]


@abscissa.register
def _(m: Step) -> np.ndarray:
    return m.t


def observed(m: Measurement) -> np.ndarray:
    """The measured values (Pa, A or A/m)."""
    return m.values


def measurement_noise(m: Measurement) -> float:
    """σ of a measurement (its unit): as given with the data, else pooled over its series from the data.

    A tiny floor keeps exact (noise-free) data usable.
    """
    given = getattr(m, "noise", None)
    if given is not None:
        return float(given)
    y, x = observed(m), abscissa(m)
    deviations = []
    for rows in _groups(m):
        if len(rows) >= 3:
            s = noise_level(x[rows], y[rows])
            if math.isfinite(s):
                deviations.append((s, len(rows)))
    floor = 1e-9 * float(np.max(np.abs(y)) or 1.0)
    if not deviations:
        return floor
    pooled = math.sqrt(sum(s**2 * n for s, n in deviations) / sum(n for _, n in deviations))
    return max(pooled, floor)


@dataclass(frozen=True)
class Gap:
    """Model − data on one measurement (its unit), and relative to its noise."""

    n: int
    rms: float
    max_abs: float
    noise: float
    runs_z: float  # Wald–Wolfowitz runs test of the residual signs: ≪ −3 means long same-sign stretches

    @property
    def normalised(self) -> float:
        """RMS residual over the noise σ: about 1 when the model is within the noise."""
        return self.rms / self.noise


def gap(residual: np.ndarray, noise: float, order: np.ndarray | None = None) -> Gap:
    """The `Gap` of model − data `residual` (its unit) at noise σ `noise`; `order` (by x) is the runs test's."""
    r = np.asarray(residual, dtype=float)
    if order is not None:
        r = r[order]
    return Gap(len(r), float(np.sqrt(np.mean(r**2))), float(np.max(np.abs(r))), noise, runs_z(r))


def runs_z(r: np.ndarray) -> float:
    """z of the number of sign runs of `r` against its expectation under independence."""
    signs = np.sign(r[r != 0])
    n_pos, n_neg = int(np.sum(signs > 0)), int(np.sum(signs < 0))
    n = n_pos + n_neg
    if n_pos == 0 or n_neg == 0 or n < 3:
        return -math.inf if n >= 3 else math.nan
    runs = 1 + int(np.sum(signs[1:] != signs[:-1]))
    mean = 1 + 2 * n_pos * n_neg / n
    var = (mean - 1) * (mean - 2) / (n - 1)
    return float((runs - mean) / math.sqrt(var)) if var > 0 else math.nan


@dataclass(frozen=True)
class Region:
    """A stretch of one measurement where the model is off by more than the noise explains."""

    measurement: str  # file label
    setting: str  # e.g. "I_small = 0.40 A", "" for a single series
    quantity: str  # "flow", "t" or "I_<coil>"
    lo: float  # SI
    hi: float  # SI
    n: int
    relative: float  # mean (model − data) / mean |data|
    z: float  # mean residual over its standard error
    timing: float  # steps: model time to reach the data's values / data time (nan otherwise)
    rows: tuple[int, ...] = ()  # indices of its points in the measurement

    def describe(self) -> str:
        """One line: file, setting, span, how far off (%, and × slow/fast for steps), z and point count."""
        where = _span(self.quantity, self.lo, self.hi)
        setting = f"{self.setting}, " if self.setting else ""
        verdict = f"model {abs(self.relative) * 100:.3g} % {'high' if self.relative > 0 else 'low'}"
        if math.isfinite(self.timing) and (self.timing > SLOW_RATIO or self.timing < 1 / SLOW_RATIO):
            verdict += f", {self.timing:.3g}× slow" if self.timing > 1 else f", {1 / self.timing:.3g}× fast"
        return f"{self.measurement}: {setting}{where}: {verdict} (z = {self.z:.1f}, {self.n} points)"


def _span(quantity: str, lo: float, hi: float) -> str:
    if quantity == "t":
        return f"t {_ms(lo)}–{_ms(hi)} ms"
    if quantity == "flow":
        return f"flow {lo * 1e3:.3g}–{hi * 1e3:.3g} L/s"
    return f"{quantity} {lo:.3g}–{hi:.3g} A"


def _ms(t: float) -> str:
    return f"{t * 1e3:.3g}"


def systematic_regions(m: Measurement, model: np.ndarray, noise: float, coil_names: tuple[str, ...]) -> list[Region]:
    """Regions of `m` where the mean residual model − data is beyond Z_SYSTEMATIC standard errors.

    Each series is cut into bins (time decades for steps, thirds of the range
    otherwise); neighbouring flagged bins of the same sign form one region.
    """
    y, x = observed(m), abscissa(m)
    residual = np.asarray(model) - y
    out: list[Region] = []
    for rows in _groups(m):
        runs: list[list[np.ndarray]] = []
        previous = 0.0
        for b in (rows[b] for b in _bins(m, x[rows])):
            z = _z(residual[b], noise)
            if abs(z) <= Z_SYSTEMATIC:
                previous = 0.0
                continue
            if np.sign(z) == previous:
                runs[-1].append(b)
            else:
                runs.append([b])
            previous = float(np.sign(z))
        setting = _setting(m, rows, coil_names)
        out.extend(_region(m, x, y, residual, model, noise, np.concatenate(r), setting, coil_names) for r in runs)
    return out


def _z(r: np.ndarray, noise: float) -> float:
    return float(np.mean(r) * math.sqrt(len(r)) / noise)


@singledispatch
def _bins(m: Measurement, x: np.ndarray) -> list[np.ndarray]:
    """Index sets (into the sorted series) of its regions: time decades for steps, thirds of the range otherwise."""
    return [part for part in np.array_split(np.arange(len(x)), min(3, max(1, len(x) // 2))) if len(part)]


@_bins.register
def _(m: Step, x: np.ndarray) -> list[np.ndarray]:
    cut = np.searchsorted(x, STEP_EDGES[1:-1], side="left")
    return [np.arange(a, b) for a, b in zip(np.r_[0, cut], np.r_[cut, len(x)], strict=True) if b > a]


def _region(m, x, y, residual, model, noise, rows, setting, coil_names) -> Region:
    scale = float(np.mean(np.abs(y[rows]))) or 1.0
    return Region(
        measurement=m.label,
        setting=setting,
        quantity=_quantity(m, coil_names),
        lo=float(np.min(x[rows])),
        hi=float(np.max(x[rows])),
        n=len(rows),
        relative=float(np.mean(residual[rows]) / scale),
        z=_z(residual[rows], noise),
        timing=_timing(m, rows, model),
        rows=tuple(int(i) for i in rows),
    )


@singledispatch
def _timing(m: Measurement, rows: np.ndarray, model: np.ndarray) -> float:
    """Median of (time the model needs to reach the data's value) / (time the data needed), within `rows`;
    nan but for steps."""
    return math.nan


@_timing.register
def _(m: Step, rows: np.ndarray, model: np.ndarray) -> float:
    y = observed(m)
    start, end = float(model[0]), float(model[-1])
    if end == start:
        return math.nan
    progress = (np.asarray(model) - start) / (end - start)
    if np.any(np.diff(np.maximum.accumulate(progress)) < 0):
        return math.nan
    monotone = np.maximum.accumulate(progress)
    targets = (y[rows] - start) / (end - start)
    ok = (targets > 0.02) & (targets < 0.98) & (m.t[rows] > 0)
    if not np.any(ok):
        return math.nan
    keep = np.concatenate([[True], np.diff(monotone) > 0])
    t_model = np.interp(targets[ok], monotone[keep], m.t[keep])
    return float(np.median(t_model / m.t[rows][ok]))


@singledispatch
def _quantity(m: Measurement, coil_names: tuple[str, ...]) -> str:
    """The name of a measurement's x: "flow", "t" or "I_<coil>"."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@_quantity.register
def _(m: FlowCurve, coil_names: tuple[str, ...]) -> str:
    return "flow"


@_quantity.register
def _(m: FieldCurve, coil_names: tuple[str, ...]) -> str:
    return f"I_{coil_names[m.varied]}"


@_quantity.register
def _(m: Step, coil_names: tuple[str, ...]) -> str:
    return "t"


@singledispatch
def _setting(m: Measurement, rows: np.ndarray, coil_names: tuple[str, ...]) -> str:
    """What a series is taken at ("" for a measurement of one series)."""
    return ""


@_setting.register
def _(m: FlowCurve, rows: np.ndarray, coil_names: tuple[str, ...]) -> str:
    currents = m.currents[rows[0]]
    if not np.any(currents):
        return "off state"
    return ", ".join(f"I_{n} = {i:.3g} A" for n, i in zip(coil_names, currents, strict=True) if i)
