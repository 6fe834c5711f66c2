"""Where a model and measurements disagree: robust residuals, gap figures and systematic regions (the
noise they are measured in is noise.py's).

**Robust residuals.** Whitened residuals r/σ enter the fit and the gap as
Huber pseudo-residuals sign(r)·sqrt(2ρ_H(r)) (`robust_residuals`, c =
`HUBER` = 2.5: 99 % efficient at the Gaussian, while a point 10σ off counts
as 6.6σ and heavy tails stop dominating the sum). Their mean square is
0.998 for Gaussian noise and 1.28 for Student-t(3) at the core scale.

**Systematic regions.** A bin's z is the Huber M-estimate of its mean residual
(clipped at HUBER·σ around the estimate itself, so a 10σ offset still reads
10σ) over its standard error σ·sqrt(inflation/n), where inflation =
(1+ρ)/(1−ρ) is the variance inflation of a mean of AR(1) noise (an upper
bound for short bins). Beyond `Z_SYSTEMATIC` = 4 the bin is systematic: under
the noise model p ≈ 6e-5 per bin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import singledispatch

import numpy as np
from scipy import stats

from .measured import FieldCurve, FlowCurve, Measurement, Step
from .noise import (
    HUBER,
    HUBER_PSI_SD,
    Z_SYSTEMATIC,
    Noise,
    abscissa,
    inflation_of,
    nominal_settings,
    observed,
    series_groups,
    sigma_of,
)

GAP_P = 0.01  # probability that noise alone exceeds `Gap.spread`
STEP_EDGES = (0.0, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0, 3.0, 10.0, math.inf)  # s
SLOW_RATIO = 1.15  # timing ratios beyond this are reported as "× slow / fast"


# -- robust residuals and the gap ------------------------------------------------------------------------
def robust_residuals(r: np.ndarray) -> np.ndarray:
    """Huber pseudo-residuals of whitened residuals `r` (r/σ): sign(r)·sqrt(2ρ_H(r)), c = HUBER.

    r itself within ±HUBER, sign(r)·sqrt(2c|r| − c²) beyond; their squares sum to twice the Huber loss,
    and the map is continuously differentiable, so least squares on them is a Huber fit.
    """
    r = np.asarray(r, dtype=float)
    a = np.abs(r)
    return np.where(a <= HUBER, r, np.sign(r) * np.sqrt(np.maximum(2 * HUBER * a - HUBER**2, 0.0)))


def huber_mean(r: np.ndarray, sigma: float) -> float:
    """Huber M-estimate of the mean of `r` (its unit) at noise σ `sigma`: clipped at HUBER·σ around itself."""
    r = np.asarray(r, dtype=float)
    if not len(r) or not sigma > 0:
        return float(np.mean(r)) if len(r) else math.nan
    mu = float(np.median(r))
    c = HUBER * sigma
    for _ in range(50):
        dev = r - mu
        step = float(np.clip(dev, -c, c).mean())
        mu += step / max(float((np.abs(dev) < c).mean()), 0.5)
        if abs(step) <= 1e-6 * sigma:
            break
    return mu


@dataclass(frozen=True)
class Gap:
    """Model − data on one measurement (its unit), and relative to its noise."""

    n: int
    rms: float  # plain RMS residual, the data's unit
    max_abs: float
    noise: float  # σ
    runs_z: float  # Wald–Wolfowitz runs test of the residual signs: ≪ −3 means long same-sign stretches
    robust: float = math.nan  # RMS of the Huber pseudo-residuals of residual/σ (σ units)
    dof: float = math.inf  # σ's effective degrees of freedom
    inflation: float = 1.0  # of the noise's variance of a mean (its points count as n/inflation)

    @property
    def spread(self) -> float:
        """The normalised gap that noise alone exceeds with probability GAP_P: sqrt of the F quantile with
        n/inflation and σ's dof degrees of freedom (1 for σ known and many points)."""
        return gap_spread(self.n / self.inflation, self.dof)

    @property
    def normalised(self) -> float:
        """The residual over the noise σ, about 1 when the model is within the noise: the RMS of the Huber
        pseudo-residuals (0.999 for Gaussian noise, 1.13 for Student-t(3) at its core scale); plain RMS/σ
        when not recorded."""
        return self.robust if math.isfinite(self.robust) else self.rms / self.noise


def gap(residual: np.ndarray, noise: Noise | float, order: np.ndarray | None = None) -> Gap:
    """The `Gap` of model − data `residual` (its unit) at `noise` (a `Noise` or σ); `order` (by x) is the
    runs test's."""
    r = np.asarray(residual, dtype=float)
    if order is not None:
        r = r[order]
    sigma = sigma_of(noise)
    robust = float(np.sqrt(np.mean(robust_residuals(r / sigma) ** 2))) if len(r) and sigma > 0 else math.nan
    dof = noise.dof if isinstance(noise, Noise) else math.inf
    return Gap(len(r), float(np.sqrt(np.mean(r**2))), float(np.max(np.abs(r))), sigma, runs_z(r), robust, dof,
               inflation_of(noise))


def gap_spread(n_eff: float, dof: float) -> float:
    """sqrt(F⁻¹(1 − GAP_P; n_eff, dof)): the normalised RMS of `n_eff` independent noise points that a σ of
    `dof` degrees of freedom lets noise alone exceed with probability GAP_P."""
    if not n_eff > 0:
        return math.inf
    if not dof > 0:
        return math.inf
    if not math.isfinite(dof) or dof > 1e6:
        return math.sqrt(float(stats.chi2.isf(GAP_P, n_eff)) / n_eff)
    return math.sqrt(float(stats.f.isf(GAP_P, n_eff, dof)))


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


# -- systematic regions -------------------------------------------------------------------------------------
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


def systematic_regions(m: Measurement, model: np.ndarray, noise: Noise | float,
                       coil_names: tuple[str, ...]) -> list[Region]:
    """Regions of `m` where the robust mean residual model − data is beyond Z_SYSTEMATIC standard errors.

    Each series is cut into bins (time decades for steps, thirds of the range
    otherwise); neighbouring flagged bins of the same sign form one region.
    `noise` is a `Noise` (σ and the inflation of a mean) or a white-noise σ.
    """
    y, x = observed(m), abscissa(m)
    residual = np.asarray(model) - y
    limit = noise.z_limit if isinstance(noise, Noise) else Z_SYSTEMATIC
    out: list[Region] = []
    for rows in series_groups(m):
        runs: list[list[np.ndarray]] = []
        previous = 0.0
        for b in (rows[b] for b in _bins(m, x[rows])):
            z = _z(residual[b], noise)
            if abs(z) <= limit:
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


def _z(r: np.ndarray, noise: Noise | float) -> float:
    """Huber mean of `r` over its standard error σ·sqrt(inflation/n)."""
    sigma = sigma_of(noise)
    return float(huber_mean(r, sigma) * math.sqrt(len(r) / inflation_of(noise)) / (sigma * HUBER_PSI_SD))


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
    settings, index = nominal_settings(m)
    currents = settings[index[rows[0]]]
    if not np.any(currents):
        return "off state"
    return ", ".join(f"I_{n} = {i:.3g} A" for n, i in zip(coil_names, currents, strict=True) if i)


@_setting.register
def _(m: FieldCurve, rows: np.ndarray, coil_names: tuple[str, ...]) -> str:
    settings, index = nominal_settings(m)
    currents = settings[index[rows[0]]]
    return ", ".join(f"I_{n} = {i:.3g} A" for n, i in zip(coil_names, currents, strict=True)
                     if math.isfinite(i) and i)
