"""Noise of rig measurements, from the data alone: σ and ρ per measurement, pooled over its series.

**Noise σ and ρ** (`noise_model`) come from the data alone (or σ from the
file's sidecar, `given`), per measurement, pooled over its series:

- Each point of a series (sorted by x) is compared with the cubic Lagrange
  interpolant through its two neighbours on each side (any spacing; the
  fourth difference on a uniform grid). Local polynomials up to cubic
  cancel, so the curvature of a 12-point ΔP–flow sweep does not leak in.
  Series of fewer than 7 points use the chord through the two neighbours.
  Each deviation d = Σ wⱼ yⱼ is normalised by its standard deviation under
  the noise model, σ·sqrt(wᵀ T(ρ) w) with T(ρ)ⱼₖ = ρ^|j−k| (AR(1) along the
  sample order; 1 + Σℓ² for white noise).
- σ is a Huber M-scale of the normalised deviations (proposal 2, cut-off
  `SCALE_C` = 1.5, consistent at the Gaussian; 72 % efficient, against 37 %
  for 1.4826·MAD), started from the MAD.
- ρ is estimated only on series of ≥ `MIN_RHO_POINTS` points, from the
  residuals of a least-squares cubic through the 21 points around each
  point (Huber-clipped): their lag-1 correlation is, under AR(1), a known
  increasing function of ρ (computed exactly for the actual weights and
  spacing), inverted numerically. The 5-point differences cannot serve: their
  lag-1 correlation is −0.80 at ρ = 0 and −0.76 at 0.5. ρ is clipped to
  [0, `RHO_MAX`] and applies to every series of the measurement; with σ given,
  ρ is still estimated. On 240 samples of ρ = 0.5 it scatters ±0.14 (5–95 %),
  which carries into σ (±20 %); at noise below ~0.05 % of a sharp signal's
  range the signal leaks in and ρ, σ read high (conservative for the tests).
- *Gaussian-core scale*: for non-Gaussian noise σ estimates the σ at which
  the noise clipped at `HUBER`·σ has the second moment of Gaussian noise
  clipped alike (the M-scale with c = HUBER). For Student-t(3) of scale s
  that is 1.365 s (its standard deviation is 1.732 s, 1.4826·MAD 1.134 s).
  The cut-off 1.5 of the difference scale is chosen so that it meets this
  (within 2 %) although differences are lighter-tailed than the noise itself.

**Series.** The rows of a ΔP–flow or field file are grouped by *nominal*
coil current (`nominal_settings`): per coil, sorted currents closer than
max(`CURRENT_TOLERANCE` × the coil's largest |I| in the file,
`CURRENT_TOLERANCE_MIN`) form one setting, so a logged current with ripple
does not split a sweep into one-point series.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import singledispatch

import numpy as np
from scipy import stats
from scipy.optimize import brentq

from .measured import FieldCurve, FlowCurve, Measurement, Step

Z_SYSTEMATIC = 4.0
_P_SYSTEMATIC = math.erfc(Z_SYSTEMATIC / math.sqrt(2))  # its two-sided normal probability (6.3e-5)
M_SCALE_EFFICIENCY = 0.72  # of the Huber M-scale (c = SCALE_C) at the Gaussian: its dof per independent square
MAX_OVERLAP = 400  # deviations per series sampled for σ's degrees of freedom
MAD_SCALE = 1.4826  # σ / median |x| for Gaussian x
HUBER = 2.5  # Huber cut-off of whitened residuals (σ units): fit, gap and region means
SCALE_C = 1.5  # cut-off of the M-scale of the differences (σ units)
RHO_MAX = 0.95
MIN_RHO_POINTS = 30  # shortest series on which ρ is estimated
MIN_CUBIC_POINTS = 7  # shortest series whose differences cancel cubics (shorter: chords)
RHO_HALF_WINDOW = 10  # ρ from residuals of local cubics through 2·10 + 1 points
CURRENT_TOLERANCE = 0.03  # of a coil's largest |I| in the file: currents closer are one nominal setting
CURRENT_TOLERANCE_MIN = 2e-3  # A


def _clipped_moment(c: float) -> float:
    """E[min(Z², c²)] for a standard normal Z."""
    phi = math.exp(-0.5 * c * c) / math.sqrt(2 * math.pi)
    tail = 0.5 * math.erfc(c / math.sqrt(2))
    return (1 - 2 * tail) - 2 * c * phi + 2 * c * c * tail


_KAPPA = _clipped_moment(SCALE_C)
HUBER_PSI_SD = math.sqrt(_clipped_moment(HUBER)) / math.erf(HUBER / math.sqrt(2))  # sd(ψ)/E ψ' at the Gaussian


@dataclass(frozen=True)
class Noise:
    """The noise model of one measurement: σ (its SI unit), lag-1 autocorrelation ρ along the series order."""

    sigma: float  # marginal standard deviation (the Gaussian-core scale for heavy tails), SI unit of the data
    rho: float = 0.0  # AR(1) lag-1 autocorrelation, in [0, RHO_MAX]; 0 when not estimable
    inflation: float = 1.0  # variance of a mean of n points × n / σ²: (1 + ρ)/(1 − ρ)
    given: bool = False  # σ came with the data
    assumed: str = ""  # one sentence for the report
    dof: float = math.inf  # σ's effective degrees of freedom (its estimate's σ²·χ²_ν/ν); inf when given

    @property
    def z_limit(self) -> float:
        """|z| beyond which a bin is systematic: the Student-t quantile with σ's `dof` at the two-sided
        probability of Z_SYSTEMATIC under the normal (σ known), so a low σ of a short record raises no alarm."""
        return z_limit(self.dof)


# -- differences ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Differences:
    """Deviations d = Σ wⱼ y[idxⱼ] of points from their neighbours' interpolant, with what they need under AR(1)."""

    d: np.ndarray  # (m,) deviations, the data's unit
    w: np.ndarray  # (m, 5) weights (zero-padded for chords)
    lag: np.ndarray  # (m, 5, 5) |index differences| between the stencil's samples
    at: np.ndarray  # (m, 5) the samples' indices in their series (0 where the weight is)

    def variance(self, rho: float) -> np.ndarray:
        """Var(d)/σ² of each deviation under AR(1) noise of lag-1 correlation `rho`."""
        return np.einsum("ij,ik,ijk->i", self.w, self.w, rho**self.lag)

    def join(self, other: _Differences) -> _Differences:
        return _Differences(np.r_[self.d, other.d], np.vstack([self.w, other.w]), np.vstack([self.lag, other.lag]),
                            np.vstack([self.at, other.at]))

    def subset(self, keep: np.ndarray) -> _Differences:
        return _Differences(self.d[keep], self.w[keep], self.lag[keep], self.at[keep])

    def overlap(self, n: int, rho: float) -> float:
        """Σᵢⱼ corr(dᵢ, dⱼ)² of these deviations of one series of `n` samples under AR(1) `rho` (m for
        independent ones): their squares count as m²/Σ corr² independent ones. Long series are sampled."""
        m = len(self.d)
        if m == 0:
            return 0.0
        take = np.linspace(0, m - 1, min(m, MAX_OVERLAP)).round().astype(int)
        weights = np.zeros((len(take), n))
        np.add.at(weights, (np.repeat(np.arange(len(take)), 5), self.at[take].ravel()), self.w[take].ravel())
        lags = np.abs(np.subtract.outer(np.arange(n), np.arange(n)))
        cov = weights @ (rho**lags if rho > 0 else np.eye(n)) @ weights.T
        sd = np.sqrt(np.diag(cov))
        return float(np.sum((cov / np.outer(sd, sd)) ** 2)) * m / len(take)


def _stencils(x: np.ndarray, y: np.ndarray, stride: int = 1) -> _Differences:
    """Each point's deviation from the Lagrange interpolant through its neighbours `stride` samples apart:
    two on each side (cubic) for series of ≥ MIN_CUBIC_POINTS, else one (chord); chords also where
    repeated abscissae leave no cubic; and the differences of replicates (samples at one x)."""
    cubic = _lagrange(x, y, stride, (-2, -1, 1, 2)) if len(x) >= MIN_CUBIC_POINTS else None
    chord = _lagrange(x, y, stride, (-1, 1))
    if cubic is None:
        diffs = chord[0]
    else:
        diffs, centres = cubic
        missing = np.isin(chord[1], np.arange(2 * stride, len(x) - 2 * stride)) & ~np.isin(chord[1], centres)
        diffs = diffs.join(chord[0].subset(missing))
    return diffs.join(_replicates(x, y)) if stride == 1 else diffs


def _lagrange(x: np.ndarray, y: np.ndarray, stride: int, offsets: tuple[int, ...]) -> tuple[_Differences, np.ndarray]:
    """Deviations at every centre whose neighbours (`offsets` × `stride`) exist and are distinct; and the centres."""
    n, reach = len(x), stride * max(offsets)
    centres = np.arange(reach, n - reach)
    at = centres[:, None] + stride * np.asarray(offsets)[None, :]
    nodes = x[at] if len(centres) else np.zeros((0, len(offsets)))
    ok = np.all(np.diff(nodes, axis=1) > 0, axis=1)
    centres, at, nodes = centres[ok], at[ok], nodes[ok]
    x0 = x[centres]
    ell = np.ones_like(nodes)
    for j in range(len(offsets)):
        for k in range(len(offsets)):
            if k != j:
                ell[:, j] *= (x0 - nodes[:, k]) / (nodes[:, j] - nodes[:, k])
    d = y[centres] - np.sum(ell * y[at], axis=1)
    w = np.zeros((len(centres), 5))
    where = np.zeros((len(centres), 5))
    w[:, 0], where[:, 0] = 1.0, centres
    w[:, 1:1 + len(offsets)], where[:, 1:1 + len(offsets)] = -ell, at
    return _Differences(d, w, np.abs(where[:, :, None] - where[:, None, :]), where.astype(int)), centres


def _replicates(x: np.ndarray, y: np.ndarray) -> _Differences:
    """Differences of neighbouring samples at the same x (repeated set points): y₂ − y₁, free of the signal."""
    i = np.nonzero(np.diff(x) == 0)[0]
    w = np.zeros((len(i), 5))
    where = np.zeros((len(i), 5))
    w[:, 0], w[:, 1] = 1.0, -1.0
    where[:, 0], where[:, 1] = i + 1, i
    return _Differences(y[i + 1] - y[i], w, np.abs(where[:, :, None] - where[:, None, :]), where.astype(int))


def _m_scale(u: np.ndarray, c: float = SCALE_C) -> float:
    """Huber's proposal-2 M-scale of `u` (consistent for Gaussian u), from the MAD; nan for no data."""
    u = np.abs(u[np.isfinite(u)])
    if not len(u):
        return math.nan
    s = MAD_SCALE * float(np.median(u))
    if s <= 0:
        s = float(np.mean(u))
        if s <= 0:
            return 0.0
    kappa = _clipped_moment(c) if c != SCALE_C else _KAPPA
    u2 = u * u
    for _ in range(60):
        new = s * math.sqrt(float(np.mean(np.minimum(u2 / (s * s), c * c))) / kappa)
        if abs(new - s) <= 1e-5 * s:
            return new
        s = new
    return s


def noise_level(x: np.ndarray, y: np.ndarray) -> float:
    """σ of `y` (its unit) sampled at increasing `x`, white noise assumed (see the module text)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if len(x) < 3:
        return math.nan
    diffs = _stencils(x, y)
    return _m_scale(diffs.d / np.sqrt(diffs.variance(0.0))) if len(diffs.d) else math.nan


def _local_cubic(x: np.ndarray, y: np.ndarray, half: int = RHO_HALF_WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """Residuals of each point from the least-squares cubic through the 2·half + 1 points around it, and their
    weights on those points ((m,), (m, 2·half + 1))."""
    n = len(x)
    centres = np.arange(half, n - half)
    at = centres[:, None] + np.arange(-half, half + 1)[None, :]
    u = x[at] - x[centres][:, None]
    u = u / np.maximum(np.ptp(u, axis=1), 1e-300)[:, None]
    basis = u[:, :, None] ** np.arange(4)[None, None, :]  # (m, width, 4)
    gram = np.transpose(basis, (0, 2, 1)) @ basis
    coef = np.linalg.solve(gram, np.broadcast_to(np.eye(4)[:, :1], (len(centres), 4, 1)))
    a = -(basis @ coef)[:, :, 0]  # minus the fitted value at the centre, on each point
    a[:, half] += 1.0
    return np.einsum("ij,ij->i", a, y[at]), a


def _toeplitz_polynomial(m: np.ndarray, shift: int = 0) -> np.ndarray:
    """Coefficients c_L of Σⱼₖ m[j, k] ρ^|j − k − shift| = Σ_L c_L ρ^L."""
    j, k = np.indices(m.shape)
    return np.bincount(np.abs(j - k - shift).ravel(), weights=m.ravel(), minlength=m.shape[0] + 1)


def _rho(x: np.ndarray, y: np.ndarray, rows: list[np.ndarray]) -> float:
    """Lag-1 autocorrelation of AR(1) noise matching that of the (Huber-clipped) local-cubic residuals of the
    series `rows`, pooled (see the module text)."""
    parts = [_local_cubic(x[r], y[r]) for r in rows if len(r) >= MIN_RHO_POINTS]
    parts = [(e, a) for e, a in parts if len(e) >= 8]
    if not parts:
        return 0.0
    norm = [np.sqrt(np.sum(a * a, axis=1)) for _, a in parts]
    u = [e / v for (e, _), v in zip(parts, norm, strict=True)]
    s = _m_scale(np.concatenate(u))
    if not s > 0:
        return 0.0
    psi = [np.clip(ui, -HUBER * s, HUBER * s) for ui in u]
    observed = (sum(float(np.dot(p[:-1], p[1:])) for p in psi)
                / math.sqrt(sum(float(np.dot(p[:-1], p[:-1])) for p in psi)
                            * sum(float(np.dot(p[1:], p[1:])) for p in psi)))
    w = [a / v[:, None] for (_, a), v in zip(parts, norm, strict=True)]  # unit white-noise variance
    early = _toeplitz_polynomial(sum(wi[:-1].T @ wi[:-1] for wi in w))
    late = _toeplitz_polynomial(sum(wi[1:].T @ wi[1:] for wi in w))
    cross = _toeplitz_polynomial(sum(wi[:-1].T @ wi[1:] for wi in w), 1)
    powers = np.arange(len(cross))

    def excess(rho: float) -> float:  # AR(1)'s lag-1 correlation of the residuals minus the observed one
        p = rho**powers
        return float(cross @ p) / math.sqrt(float(early @ p) * float(late @ p)) - observed

    if excess(0.0) >= 0:
        return 0.0
    if excess(RHO_MAX) <= 0:
        return RHO_MAX
    return float(brentq(excess, 0.0, RHO_MAX, xtol=1e-4))


# -- the noise of a measurement ----------------------------------------------------------------------
def noise_model(m: Measurement) -> Noise:
    """σ, ρ and the inflation of a mean for `m` (see the module text); σ as given with the data if it is.

    A tiny floor (1e-9 of the largest |value|) keeps exact, noise-free data usable; there ρ = 0.
    """
    y, x = observed(m), abscissa(m)
    series = [rows for rows in series_groups(m) if len(rows) >= 3]
    diffs = [_stencils(x[rows], y[rows]) for rows in series]
    pooled = _join(diffs)
    long = [rows for rows in series if len(rows) >= MIN_RHO_POINTS]
    rho: float | None = _rho(x, y, long) if long else 0.0
    r = rho or 0.0
    sigma = _m_scale(pooled.d / np.sqrt(pooled.variance(r))) if len(pooled.d) else math.nan
    dof = _dof(diffs, [len(rows) for rows in series], r)
    floor = 1e-9 * ((float(np.max(np.abs(y))) if len(y) else 0.0) or 1.0)
    given = getattr(m, "noise", None)
    at_floor = not (math.isfinite(sigma) and sigma > floor)
    if at_floor:
        r = 0.0
    if given is not None:
        sigma = float(given)
    elif at_floor:
        sigma = floor
    inflation = (1 + r) / (1 - r)
    dof = math.inf if given is not None else dof
    return Noise(sigma, r, inflation, given is not None,
                 _assumed(given is not None, at_floor, series, long, rho, r, inflation, dof), dof)


def _dof(diffs: list[_Differences], sizes: list[int], rho: float) -> float:
    """Effective degrees of freedom of σ pooled from the deviations `diffs` of series of `sizes` samples:
    M_SCALE_EFFICIENCY × m²/Σ corr² (overlapping stencils share samples; series are independent)."""
    m = sum(len(d.d) for d in diffs)
    overlap = sum(d.overlap(n, rho) for d, n in zip(diffs, sizes, strict=True))
    return M_SCALE_EFFICIENCY * m * m / overlap if overlap > 0 else 0.0


def z_limit(dof: float) -> float:
    """Student-t quantile (σ's `dof` degrees of freedom) at the two-sided probability of Z_SYSTEMATIC under the
    normal; Z_SYSTEMATIC for a σ known exactly, inf for none (dof ≤ 0)."""
    if not dof > 0:
        return math.inf
    if not math.isfinite(dof) or dof > 1e6:
        return Z_SYSTEMATIC
    return float(stats.t.isf(_P_SYSTEMATIC / 2, dof))


def _join(diffs: list[_Differences]) -> _Differences:
    out = _Differences(np.zeros(0), np.zeros((0, 5)), np.zeros((0, 5, 5)), np.zeros((0, 5), dtype=int))
    for d in diffs:
        out = out.join(d)
    return out


def _assumed(given: bool, at_floor: bool, series: list[np.ndarray], long: list[np.ndarray], rho: float | None,
             r: float, inflation: float, dof: float) -> str:
    """The report's sentence on how σ and ρ were obtained."""
    points = sum(len(s) for s in series)
    cubic = any(len(s) >= MIN_CUBIC_POINTS for s in series)
    how = "cubic local differences (4th order)" if cubic else "chord (2nd-order) differences"
    of = f"{points} points in {len(series)} series"
    if given:
        text = "σ given with the data"
    elif at_floor:
        text = f"no noise in the data ({of}): σ at the numerical floor"
    else:
        text = f"σ from {how} of {of} ({dof:.3g} degrees of freedom: a bin is systematic beyond |z| = " \
               f"{z_limit(dof):.3g})"
    if not long:
        text += f", ρ = 0 (no series of ≥ {MIN_RHO_POINTS} points)"
    elif rho is None:
        text += ", ρ = 0 (the signal dominates the stride-2 differences)"
    elif r > 0:
        text += f", AR(1) ρ = {r:.2f} (a mean of n points counts as n/{inflation:.2g})"
    else:
        text += ", white (ρ = 0)"
    return text + f", residuals beyond {HUBER:g} σ down-weighted (Huber)"


def measurement_noise(m: Measurement) -> float:
    """σ of a measurement (its unit): `noise_model(m).sigma`."""
    return noise_model(m).sigma


def sigma_of(noise: Noise | float) -> float:
    return noise.sigma if isinstance(noise, Noise) else float(noise)


def inflation_of(noise: Noise | float) -> float:
    return noise.inflation if isinstance(noise, Noise) else 1.0


def series_correlation(m: Measurement, r: np.ndarray) -> float:
    """Lag-1 autocorrelation of residuals `r` of `m` along each of its series in x order, pooled, clipped to
    [0, RHO_MAX]; 0 with fewer than 3 points in every series."""
    num = den = 0.0
    for rows in series_groups(m):
        e = np.asarray(r, dtype=float)[rows]  # not centred: an offset along a series is a correlation too
        if len(e) < 3:
            continue
        num += float(np.dot(e[:-1], e[1:]))
        den += float(np.dot(e, e))
    return float(np.clip(num / den, 0.0, RHO_MAX)) if den > 0 else 0.0


# -- series ------------------------------------------------------------------------------------------
@singledispatch
def series_groups(m: Measurement) -> list[np.ndarray]:
    """Row indices of each series of a measurement, in the order of its x."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@series_groups.register
def _(m: Step) -> list[np.ndarray]:
    return [np.arange(len(m.t))]


@series_groups.register
def _(m: FlowCurve) -> list[np.ndarray]:
    return _series_by(m)


@series_groups.register
def _(m: FieldCurve) -> list[np.ndarray]:
    return _series_by(m)


def _series_by(m: FlowCurve | FieldCurve) -> list[np.ndarray]:
    """Rows of each nominal setting (`nominal_settings`), each series sorted by x."""
    _, index = nominal_settings(m)
    x = abscissa(m)
    return [rows[np.argsort(x[rows], kind="stable")]
            for rows in (np.nonzero(index == k)[0] for k in range(int(index.max()) + 1 if len(index) else 0))]


def nominal_settings(m: FlowCurve | FieldCurve) -> tuple[np.ndarray, np.ndarray]:
    """The nominal coil currents of each series of `m`: ((k, n_coils) A, each row's setting index (n,)).

    Per coil, sorted currents closer than max(CURRENT_TOLERANCE × its largest |I| in the file,
    CURRENT_TOLERANCE_MIN) are one nominal current, their mean (0 when that is within the
    tolerance of 0: the off state); a cluster wider than twice the tolerance is cut, so a slow
    ramp does not chain into one setting. A field curve's varied coil is its abscissa, not a setting:
    its column is nan.
    """
    currents = np.asarray(m.currents, dtype=float)
    n, n_coils = currents.shape
    skip = m.varied if isinstance(m, FieldCurve) else -1
    labels = np.zeros((n, n_coils), dtype=int)
    nominal: list[np.ndarray] = []
    for c in range(n_coils):
        if c == skip:
            nominal.append(np.array([math.nan]))
            continue
        labels[:, c], values = _clusters(currents[:, c])
        nominal.append(values)
    keys, index = np.unique(labels, axis=0, return_inverse=True)
    settings = np.array([[nominal[c][k[c]] for c in range(n_coils)] for k in keys]).reshape(len(keys), n_coils)
    return settings, np.asarray(index).ravel()


def _clusters(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each value's cluster (0, 1, … in increasing order) and each cluster's nominal value (see nominal_settings)."""
    if not len(values):
        return np.zeros(0, dtype=int), np.zeros(0)
    tol = max(CURRENT_TOLERANCE * float(np.max(np.abs(values))), CURRENT_TOLERANCE_MIN)
    order = np.argsort(values, kind="stable")
    ordered = values[order]
    cluster = np.zeros(len(values), dtype=int)
    first = ordered[0]
    for k in range(1, len(ordered)):
        new = ordered[k] - ordered[k - 1] >= tol or ordered[k] - first >= 2 * tol
        cluster[k] = cluster[k - 1] + new
        first = ordered[k] if new else first
    labels = np.empty(len(values), dtype=int)
    labels[order] = cluster
    means = np.array([float(np.mean(ordered[cluster == k])) for k in range(cluster[-1] + 1)])
    return labels, np.where(np.abs(means) < tol, 0.0, means)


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
