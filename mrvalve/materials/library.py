"""Magnetic materials: B-H curves, reluctivity tables and the built-in library.

SI units throughout: H in A/m, B in T, reluctivity nu = H/B in m/H, energy density
in J/m^3, conductivity in S/m.

Nonlinear curves
----------------
B(H) is a monotone piecewise-cubic Hermite curve through the given points, with the
interior slopes of scipy's ``PchipInterpolator`` (Fritsch-Carlson/Butland), computed by
`mrvalve.base.hermite`, which equals scipy bit for bit without importing scipy.interpolate.  Two
end slopes are set by rule rather than by PCHIP's one-sided formula:

* at H = 0 the slope is at least half the secant slope of the first segment (PCHIP's
  formula can return 0 there, e.g. for the annealed ingot-iron curve, which would make
  nu(0) infinite);
* at the last point the slope is mu0, so the curve joins the straight extension
  B = B_last + mu0 (H - H_last) with a continuous slope.

Both choices keep the curve monotone (they stay inside the Fritsch-Carlson region).

Digitised curves
----------------
A curve read off a datasheet may wiggle (B decreasing a little) or have a segment whose slope
is below mu0 near saturation.  ``material_from_spec`` repairs such a curve by default (FEMM
does too) and warns (``MrvalveWarning``); ``strict: true`` refuses it instead.  `repair_bh` is
the least-squares projection onto the curves whose every segment has dB >= mu0 dH: with H
fixed, that is an isotonic regression of the magnetisation term M = B - mu0 H (nondecreasing,
M >= 0 so the fixed origin is kept), solved exactly by pool-adjacent-violators.  Only the
points of a violating run move; every other point is kept bit for bit.  A curve is refused
rather than repaired when a point would move by more than ``REPAIR_MAX_SHIFT`` (5 %) of its
given B, or when it has negative, non-finite or non-increasing H, a remanence point (0, B > 0)
or no point besides (0, 0).  The moved points are kept in ``Material.bh_repairs``.

For the solver, nu = H/B is tabulated against b2 = |B|^2 on a few thousand knots
(log-spaced in H from H_1/1000 to the last point, then along the extension up to
|B| = 20 T) and treated as piecewise linear in b2, constant beyond the last knot.
``reluctivity``, ``energy_density`` and ``h_of_b`` all derive from that one table, so
d(energy_density)/d(b2) = nu/2 holds exactly and the Newton Jacobian built from
d nu/d b2 is the exact derivative of the discrete model.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np
import yaml
from numpy.typing import ArrayLike

from ..base.errors import MrvalveWarning
from ..base.hermite import HermiteCurve, pchip_slopes
from ..base.units import MU0

KINDS: tuple[str, ...] = ("steel", "fluid", "nonmagnetic", "air")

_B_TABLE_TOP = 20.0  # T, |B| reached by the last table knot
_N_CURVE = 8000  # knots on the tabulated part of the curve
_N_EXTENSION = 1000  # knots on the mu0-slope extension
_SLOPE_RTOL = 1e-9  # tolerance of the "slope >= mu0" data check
REPAIR_MAX_SHIFT = 0.05  # largest repair of a B-H point, as a fraction of its given B
_REPAIR_NAMED = 8  # moved points listed by name in the repair warning
_CARLSON_H_MAX = 2.0e6  # A/m
_CARLSON_N = 200

_MAGNETIC_KEYS = ("bh", "mu_r", "carlson")
_FLUID_KEYS = ("viscosity_pa_s", "density_kg_m3", "carrier_constant")
_SPEC_KEYS = ("like", "kind", "conductivity", "source", "strict", *_MAGNETIC_KEYS, *_FLUID_KEYS)

BhPoints = tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class _CurveTable:
    """Precomputed data of one nonlinear curve (arrays are read-only)."""

    spline: HermiteCurve  # B(H) on [0, h_last]
    h_last: float  # A/m
    b_last: float  # T
    b2: np.ndarray  # knots in T^2, b2[0] = 0
    nu: np.ndarray  # m/H at the knots
    slope: np.ndarray  # d nu/d b2 of the segment starting at each knot (0 after the last)
    energy: np.ndarray  # J/m^3 at the knots


@dataclass(frozen=True)
class BhRepair:
    """One B-H point moved by `repair_bh`: its index in the list as given, H [A/m], B given and used [T]."""

    index: int
    h: float
    b_given: float
    b_used: float

    @property
    def shift(self) -> float:
        """B used - B given [T]."""
        return self.b_used - self.b_given

    def as_dict(self) -> dict[str, int | float]:
        """Plain numbers for table metadata: index, H_Apm, B_given_T, B_used_T, shift_T."""
        return {"index": self.index, "H_Apm": self.h, "B_given_T": self.b_given, "B_used_T": self.b_used,
                "shift_T": self.shift}


@dataclass(frozen=True)
class Material:
    """A magnetic material: linear (``mu_r``) or nonlinear (``bh_points``).

    ``bh_points`` are (H [A/m], B [T]) pairs starting at (0, 0) (prepended if absent);
    ``extras`` holds further named numbers (fluid viscosity, density, Carlson phi...);
    ``bh_repairs`` records the points `repair_bh` moved to give ``bh_points`` (empty if none).
    """

    name: str
    kind: str
    conductivity: float
    source: str
    mu_r: float | None = None
    bh_points: tuple[tuple[float, float], ...] | None = None
    extras: tuple[tuple[str, float], ...] = ()
    bh_repairs: tuple[BhRepair, ...] = ()
    _table: _CurveTable | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"kind: must be one of {', '.join(KINDS)} (got {self.kind!r})")
        sigma = _number(self.conductivity, "conductivity")
        if sigma < 0.0:
            raise ValueError(f"conductivity: must be >= 0 S/m (got {sigma})")
        object.__setattr__(self, "conductivity", sigma)
        object.__setattr__(self, "extras", _normalise_extras(self.extras))
        if (self.mu_r is None) == (self.bh_points is None):
            raise ValueError("mu_r/bh: give exactly one of mu_r (linear) or bh points")
        object.__setattr__(self, "bh_repairs", tuple(self.bh_repairs))
        if self.bh_repairs and self.bh_points is None:
            raise ValueError("bh_repairs: only a B-H curve can have been repaired")
        if self.mu_r is not None:
            mu_r = _number(self.mu_r, "mu_r")
            if mu_r <= 0.0:
                raise ValueError(f"mu_r: must be positive (got {mu_r})")
            object.__setattr__(self, "mu_r", mu_r)
            return
        points = _normalise_bh(self.bh_points)
        object.__setattr__(self, "bh_points", points)
        object.__setattr__(self, "_table", _build_table(points))

    @property
    def is_linear(self) -> bool:
        """True for a constant-permeability material."""
        return self.mu_r is not None

    @property
    def is_magnetic(self) -> bool:
        """True for core steels (kind == "steel")."""
        return self.kind == "steel"

    def extra(self, key: str, default: float | None = None) -> float | None:
        """Named extra number (e.g. "viscosity_pa_s", "phi"), or ``default``."""
        return dict(self.extras).get(key, default)

    @property
    def nu_table(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the (b2 [T^2], nu [m/H]) knots; empty arrays for linear materials."""
        if self._table is None:
            return np.empty(0), np.empty(0)
        return self._table.b2.copy(), self._table.nu.copy()

    def b_of_h(self, h: ArrayLike) -> np.ndarray:
        """B [T] from H [A/m] on the PCHIP curve (odd in H; slope mu0 past the last point).

        ``h`` may have any shape; the result has the same shape.  A linear material gives
        B = mu0 mu_r H (thesis eqs. 2.15-2.16).  The curve passes through the tabulated
        points; where they come from, and how the curve is drawn between and beyond them,
        is in docs/data_sources.md §1b.

        >>> steel = load_library()["steel_1018"]
        >>> [round(float(b), 3) for b in steel.b_of_h([795.8, -795.8, 418300.0])]
        [0.925, -0.925, 2.556]
        """
        h = np.asarray(h, dtype=float)
        if self._table is None:
            return np.asarray(MU0 * self.mu_r * h)
        t = self._table
        a = np.abs(h)
        inside = t.spline(np.minimum(a, t.h_last))
        b = np.where(a <= t.h_last, inside, t.b_last + MU0 * (a - t.h_last))
        return np.asarray(np.sign(h) * b)

    def h_of_b(self, b: ArrayLike) -> np.ndarray:
        """H [A/m] from B [T] as used by the solver: h = nu(b^2) * b (odd in B).

        ``b`` may have any shape.  This inverts the solver's piecewise-linear nu(b2) table,
        so it matches `b_of_h` at the table knots (and closely in between).

        >>> round(float(load_library()["steel_1018"].h_of_b(0.925)), 3)  # a tabulated point
        795.8
        """
        b = np.asarray(b, dtype=float)
        nu, _ = self.reluctivity(b * b)
        return np.asarray(nu * b)

    def reluctivity(self, b2: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(nu [m/H], d nu/d b2 [m/(H T^2)]) at b2 = |B|^2 [T^2].

        nu is piecewise linear in b2 between table knots; the derivative is the slope
        of the segment containing b2 (the right-hand one at a knot), 0 past the last knot.
        A linear material gives nu = 1/(mu0 mu_r) and a zero derivative.  The table is
        built from the B-H curve of `b_of_h` (module docstring); ``b2`` may have any shape.

        >>> core = Material("core", "steel", 0.0, "example", mu_r=1000.0)
        >>> nu, dnu = core.reluctivity(1.0)
        >>> round(float(nu), 4), float(dnu)  # 1/(mu0 * 1000) m/H
        (795.7747, 0.0)
        """
        b2 = np.asarray(b2, dtype=float)
        if self._table is None:
            return np.full(b2.shape, self._nu_linear()), np.zeros(b2.shape)
        t = self._table
        x, k = self._locate(b2)
        slope = t.slope[k]
        return np.asarray(t.nu[k] + slope * (x - t.b2[k])), np.asarray(slope)

    def energy_density(self, b2: ArrayLike) -> np.ndarray:
        """Stored energy density [J/m^3], integral_0^B H dB = 0.5 integral_0^b2 nu dt.

        Exact integral of the piecewise-linear nu(b2) of ``reluctivity``, so its
        derivative with respect to b2 is nu/2.  ``b2`` = |B|^2 in T^2 (any shape; negative
        values count as 0).  For a linear material it is B^2/(2 mu0 mu_r).

        >>> core = Material("core", "steel", 0.0, "example", mu_r=1000.0)
        >>> round(float(core.energy_density(1.0)), 4)  # 1 T: 1/(2 mu0 * 1000) J/m^3
        397.8874
        """
        b2 = np.asarray(b2, dtype=float)
        if self._table is None:
            return np.asarray(0.5 * self._nu_linear() * np.maximum(b2, 0.0))
        t = self._table
        x, k = self._locate(b2)
        dx = x - t.b2[k]
        return np.asarray(t.energy[k] + 0.5 * dx * (t.nu[k] + 0.5 * t.slope[k] * dx))

    def energy_and_reluctivity(self, b2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(`energy_density`, nu, d nu/d b2) at b2 = |B|^2 [T^2] with one table search (the solver's inner loop)."""
        b2 = np.asarray(b2, dtype=float)
        if self._table is None:
            nu = self._nu_linear()
            return 0.5 * nu * np.maximum(b2, 0.0), np.full(b2.shape, nu), np.zeros(b2.shape)
        t = self._table
        x, k = self._locate(b2)
        dx = x - t.b2[k]
        slope = t.slope[k]
        return t.energy[k] + 0.5 * dx * (t.nu[k] + 0.5 * slope * dx), t.nu[k] + slope * dx, slope

    def mu_r_secant(self, b: ArrayLike) -> np.ndarray:
        """Secant relative permeability B/(mu0 H) at flux density b [T] (any shape).

        mu_r = mu/mu0 with mu = B/H (thesis eqs. 2.15-2.16), from the solver's table; the
        mu_r values of docs/data_sources.md §1a are of this kind.

        >>> round(float(load_library()["steel_1018"].mu_r_secant(0.925)))  # 0.925 T at 795.8 A/m
        925
        """
        b = np.asarray(b, dtype=float)
        nu, _ = self.reluctivity(b * b)
        return np.asarray(1.0 / (MU0 * nu))

    def mu_r_differential(self, b: ArrayLike) -> np.ndarray:
        """Differential relative permeability (dB/dH)/mu0 at flux density b [T].

        Slope of the smooth PCHIP curve at H = h_of_b(b) (1 past the last point).  The
        solver's piecewise-linear table has the same slope only to within a few percent
        (its derivative is piecewise), so Jacobians should use ``reluctivity`` instead.
        This is the mu_r to use in the eddy-current time constants of docs/data_sources.md §5b.

        >>> steel = load_library()["steel_1018"]
        >>> float(steel.mu_r_differential(3.0))  # above the last point: slope mu0
        1.0
        """
        b = np.asarray(b, dtype=float)
        if self._table is None:
            return np.full(b.shape, float(self.mu_r))
        t = self._table
        h = np.abs(self.h_of_b(b))
        slope = np.where(h < t.h_last, t.spline(np.minimum(h, t.h_last), 1), MU0)
        return np.asarray(slope / MU0)

    def _nu_linear(self) -> float:
        return 1.0 / (MU0 * self.mu_r)

    def _locate(self, b2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Clip b2 at 0 and find the index of the table segment that holds it."""
        x = np.maximum(b2, 0.0)
        k = np.searchsorted(self._table.b2, x, side="right") - 1
        return x, k


def _number(value: Any, key: str) -> float:
    """A finite float from a number or numeric string, else ValueError naming ``key``."""
    if isinstance(value, bool) or value is None:
        raise ValueError(f"{key}: expected a number (got {value!r})")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{key}: expected a number (got {value!r})") from None
    if not math.isfinite(x):
        raise ValueError(f"{key}: must be finite (got {value!r})")
    return x


def _normalise_extras(extras: Any) -> tuple[tuple[str, float], ...]:
    items = extras.items() if isinstance(extras, dict) else extras
    return tuple(sorted((str(k), _number(v, str(k))) for k, v in items))


def _normalise_bh(points: Any) -> BhPoints:
    """Check a B-H point list and return it as float pairs starting at (0, 0).

    Errors name the offending entry as given, e.g. "bh[3]: B must increase".
    """
    full, offset = _checked_pairs(points)
    problem = _monotone_problem(full, offset)
    if problem is not None:
        raise ValueError(problem)
    return full


def _checked_pairs(points: Any) -> tuple[BhPoints, int]:
    """(float pairs starting at (0, 0), offset of a given index in them: 1 if (0, 0) was prepended).

    Checks what no repair can mend: the list's form, finite non-negative numbers, remanence,
    a point besides (0, 0) and strictly increasing H.
    """
    if isinstance(points, str | bytes) or not hasattr(points, "__len__"):
        raise ValueError("bh: expected a list of [H, B] pairs")
    pairs = [_bh_pair(p, i) for i, p in enumerate(points)]
    if pairs and pairs[0][0] == 0.0 and pairs[0][1] != 0.0:
        raise ValueError("bh[0]: curve must start at (0, 0); remanence is not supported")
    offset = 0 if pairs and pairs[0] == (0.0, 0.0) else 1
    full = tuple(pairs) if offset == 0 else ((0.0, 0.0), *pairs)
    if len(full) < 2:
        raise ValueError("bh: needs at least one point besides (0, 0)")
    for j in range(1, len(full)):
        if full[j][0] <= full[j - 1][0]:
            raise ValueError(f"bh[{j - offset}]: H must increase (H = {full[j][0]} after {full[j - 1][0]} A/m)")
    return full, offset


def _monotone_problem(full: BhPoints, offset: int) -> str | None:
    """The first point where B does not increase with a slope >= mu0, as an error message, or None."""
    for j in range(1, len(full)):
        (h_prev, b_prev), (h, b) = full[j - 1], full[j]
        if b <= b_prev:
            return f"bh[{j - offset}]: B must increase (B = {b} after {b_prev} T)"
        slope = (b - b_prev) / (h - h_prev)
        if slope < MU0 * (1.0 - _SLOPE_RTOL):
            return (f"bh[{j - offset}]: slope dB/dH = {slope / MU0:.4f} mu0 from the previous point is "
                    "below mu0 (the magnetisation would decrease)")
    return None


def repair_bh(points: Any) -> tuple[BhPoints, tuple[BhRepair, ...]]:
    """(B-H points made monotone with every slope >= mu0, the points moved): the least-squares repair.

    ``points`` are [H A/m, B T] pairs as for ``Material.bh_points``.  A curve that passes the
    strict check comes back unchanged (bit for bit) with no repairs.  Otherwise B is replaced by
    the closest curve (sum of squared B changes, H fixed) with B - mu0 H nondecreasing and >= 0,
    by pool-adjacent-violators.  ValueError, naming the entry as given, for what cannot be
    repaired: bad form, negative or non-finite numbers, H not increasing, remanence, no point
    besides (0, 0), or a repair moving a point by more than REPAIR_MAX_SHIFT of its given B.

    >>> pts, moved = repair_bh([[100, 0.5], [1000, 1.5], [2000, 1.49], [1e5, 1.9]])
    >>> [(r.index, round(r.b_used, 5)) for r in moved]
    [(1, 1.49437), (2, 1.49563)]
    """
    full, offset = _checked_pairs(points)
    problem = _monotone_problem(full, offset)
    if problem is None:
        return full, ()
    h = np.array([p[0] for p in full])
    b = np.array([p[1] for p in full])
    m = b - MU0 * h
    fit = np.concatenate([[0.0], np.maximum(_isotonic(m[1:]), 0.0)])
    moved = np.flatnonzero(fit != m)
    b_used = b.copy()
    b_used[moved] = b[moved] + (fit[moved] - m[moved])
    repairs = tuple(BhRepair(int(j) - offset, float(h[j]), float(b[j]), float(b_used[j])) for j in moved)
    _refuse_large(repairs, problem)
    return tuple((float(x), float(y)) for x, y in zip(h, b_used, strict=True)), repairs


def _isotonic(y: np.ndarray) -> np.ndarray:
    """The nondecreasing sequence closest to ``y`` in least squares (pool-adjacent-violators)."""
    means: list[float] = []
    counts: list[int] = []
    for value in y:
        means.append(float(value))
        counts.append(1)
        while len(means) > 1 and means[-2] > means[-1]:
            n = counts[-2] + counts[-1]
            means[-2:] = [(means[-2] * counts[-2] + means[-1] * counts[-1]) / n]
            counts[-2:] = [n]
    return np.repeat(means, counts)


def _refuse_large(repairs: tuple[BhRepair, ...], problem: str) -> None:
    """ValueError (the strict check's message, then why) if a repair moves a point too far."""
    worst = max(repairs, key=_relative_shift)
    rel = _relative_shift(worst)
    if rel > REPAIR_MAX_SHIFT:
        raise ValueError(
            f"{problem}; too far off to repair: the least-squares repair would move bh[{worst.index}] by "
            f"{worst.shift:+.4g} T ({_percent(rel)} of its B; at most {_percent(REPAIR_MAX_SHIFT)} is repaired)"
        )


def _relative_shift(r: BhRepair) -> float:
    return abs(r.shift) / r.b_given if r.b_given > 0.0 else math.inf


def _percent(x: float) -> str:
    return f"{100 * x:.3g} %" if math.isfinite(x) else "infinitely much"


def repair_message(name: str, repairs: tuple[BhRepair, ...], where: str | None = None) -> str:
    """The one-line warning of a repaired curve: the material and each moved point's shift in T."""
    listed = ", ".join(f"bh[{r.index}] {r.shift:+.3g} T" for r in repairs[:_REPAIR_NAMED])
    if len(repairs) > _REPAIR_NAMED:
        listed += f", and {len(repairs) - _REPAIR_NAMED} more"
    worst = max(_relative_shift(r) for r in repairs)
    prefix = f"{where}: " if where else ""
    return (f"{prefix}materials.{name}.bh: B-H curve repaired to be monotone with slope >= mu0 (least-squares "
            f"change of B): moved {listed} (largest {_percent(worst)} of B); set strict: true to refuse it instead")


def _bh_pair(p: Any, i: int) -> tuple[float, float]:
    if isinstance(p, str | bytes) or not hasattr(p, "__len__") or len(p) != 2:
        raise ValueError(f"bh[{i}]: expected a pair [H, B] (got {p!r})")
    h = _number(p[0], f"bh[{i}]")
    b = _number(p[1], f"bh[{i}]")
    if h < 0.0 or b < 0.0:
        raise ValueError(f"bh[{i}]: H and B must be non-negative (got [{h}, {b}])")
    return h, b


def _hermite_curve(h: np.ndarray, b: np.ndarray) -> HermiteCurve:
    """Monotone cubic B(H): PCHIP interior slopes, end slopes as in the module docstring."""
    d = pchip_slopes(h, b)
    d[0] = max(d[0], 0.5 * b[1] / h[1])
    d[-1] = MU0
    return HermiteCurve.through(h, b, d)


def _build_table(points: tuple[tuple[float, float], ...]) -> _CurveTable:
    """Dense nu(b2) knots, segment slopes and cumulative energy for one curve."""
    h_pts = np.array([p[0] for p in points])
    b_pts = np.array([p[1] for p in points])
    spline = _hermite_curve(h_pts, b_pts)
    h_last, b_last = float(h_pts[-1]), float(b_pts[-1])
    h_log = np.geomspace(h_pts[1] / 1000, h_last, _N_CURVE)
    h_curve = np.unique(np.concatenate([h_log, h_pts[1:]]))
    h_top = h_last + max(_B_TABLE_TOP - b_last, b_last) / MU0
    h_ext = np.geomspace(h_last, h_top, _N_EXTENSION)[1:]
    h = np.concatenate([h_curve, h_ext])
    b = np.concatenate([spline(h_curve), b_last + MU0 * (h_ext - h_last)])
    b2 = np.concatenate([[0.0], b * b])
    nu = np.concatenate([[1.0 / float(spline(0.0, 1))], h / b])
    db2 = np.diff(b2)
    if np.any(db2 <= 0.0):
        raise ValueError("bh: curve could not be tabulated (B not strictly increasing)")
    slope = np.append(np.diff(nu) / db2, 0.0)
    # h = nu*b must increase on every segment: d h/d b = nu + 2 b2 slope, checked at both ends
    seg = slope[:-1]
    if np.any(nu[:-1] + 2 * b2[:-1] * seg <= 0) or np.any(nu[1:] + 2 * b2[1:] * seg <= 0):
        raise ValueError("bh: curve too steep to tabulate monotonically; add points")
    energy = np.concatenate([[0.0], np.cumsum(0.25 * (nu[:-1] + nu[1:]) * db2)])
    for arr in (b2, nu, slope, energy):
        arr.setflags(write=False)
    return _CurveTable(spline, h_last, b_last, b2, nu, slope, energy)


def carlson_b_of_h(h: ArrayLike, phi: float) -> np.ndarray:
    """Carlson's empirical MR-fluid B(H) (thesis eq. 2.4), B in T from H in A/m.

    B = 1.91 phi^1.133 (1 - exp(-10.97 mu0 H)) + mu0 H, phi = iron volume fraction.
    ``h`` may have any shape (the formula is meant for H >= 0); ``phi`` is not checked
    here (`carlson_bh_points` checks it).  Source status and check values of the fit:
    docs/data_sources.md §2b.

    >>> [round(float(b), 3) for b in carlson_b_of_h([0.0, 1e5, 5e5], 0.32)]  # MRF-132DG
    [0.0, 0.519, 1.153]
    """
    h = np.asarray(h, dtype=float)
    return 1.91 * phi**1.133 * (1.0 - np.exp(-10.97 * MU0 * h)) + MU0 * h


def carlson_bh_points(phi: float) -> tuple[tuple[float, float], ...]:
    """(H [A/m], B [T]) samples of Carlson's B(H): (0, 0) and 200 log-spaced H up to 2 MA/m.

    The B-H points of the library's fluids (``carlson: {phi: ...}``), from
    `carlson_b_of_h` (thesis eq. 2.4) at H = 0 and 10 A/m ... 2 MA/m; ``phi`` in (0, 1).

    >>> points = carlson_bh_points(0.32)
    >>> len(points), points[0], points[-1][0]
    (201, (0.0, 0.0), 2000000.0)
    """
    phi = _number(phi, "carlson.phi")
    if not 0.0 < phi < 1.0:
        raise ValueError(f"carlson.phi: iron volume fraction must be in (0, 1) (got {phi})")
    h = np.concatenate([[0.0], np.geomspace(10.0, _CARLSON_H_MAX, _CARLSON_N)])
    b = carlson_b_of_h(h, phi)
    return tuple((float(x), float(y)) for x, y in zip(h, b, strict=True))


def _parse_carlson(value: Any) -> tuple[tuple[tuple[float, float], ...], float]:
    if not isinstance(value, dict):
        raise ValueError("carlson: expected a mapping such as {phi: 0.32}")
    for key in value:
        if key != "phi":
            raise ValueError(f"carlson.{key}: unknown key (only phi is allowed)")
    if "phi" not in value:
        raise ValueError("carlson.phi: missing iron volume fraction")
    phi = _number(value["phi"], "carlson.phi")
    return carlson_bh_points(phi), phi


def _default_kind(magnetic_key: str, mu_r: float | None) -> str:
    if magnetic_key == "carlson":
        return "fluid"
    if magnetic_key == "mu_r" and mu_r is not None and mu_r < 10.0:
        return "nonmagnetic"
    return "steel"


def material_from_spec(
    name: str, spec: dict, base: dict[str, Material] | None = None, *, where: str | None = None
) -> Material:
    """Build a Material from a config mapping.

    Magnetic data: one of ``bh: [[H, B], ...]`` (A/m, T), ``mu_r: x`` or
    ``carlson: {phi: x}``, or ``like: other_id`` (copied from ``base``, default the
    built-in library) with any keys overridden.  Optional: ``kind``, ``conductivity``
    (S/m), ``source`` and the fluid numbers ``viscosity_pa_s``, ``density_kg_m3``,
    ``carrier_constant``.  Without ``kind``: bh -> steel, carlson -> fluid, mu_r -> steel
    if mu_r >= 10 else nonmagnetic.  Errors are ValueErrors that start with the offending
    sub-key, e.g. "bh[3]: B must increase ...".

    A ``bh`` curve that wiggles or has a slope below mu0 is repaired (`repair_bh`) with a
    ``MrvalveWarning`` (prefixed by ``where``, e.g. "file:line"); ``strict: true`` refuses it.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"expected a mapping of material properties (got {type(spec).__name__})")
    for key in spec:
        if key not in _SPEC_KEYS:
            raise ValueError(f"{key}: unknown material key (allowed: {', '.join(_SPEC_KEYS)})")
    given = [k for k in _MAGNETIC_KEYS if k in spec]
    if len(given) > 1:
        raise ValueError(f"{'/'.join(given)}: give only one of bh, mu_r, carlson")
    parent = _parent(spec["like"], base) if "like" in spec else None
    if not given and parent is None:
        raise ValueError("bh: no magnetic data; give one of bh, mu_r, carlson or like")

    extras = dict(parent.extras) if parent is not None else {}
    mu_r, bh, repairs = _magnetic(name, spec, given, parent, extras, where)
    for key in _FLUID_KEYS:
        if key in spec:
            extras[key] = _positive(spec[key], key)

    if "kind" in spec:
        kind = spec["kind"]
    elif parent is not None:
        kind = parent.kind
    else:
        kind = _default_kind(given[0], mu_r)
    sigma = spec.get("conductivity", parent.conductivity if parent is not None else 0.0)
    source = spec.get("source")
    if source is None:
        source = f"like {spec['like']}: {parent.source}" if parent is not None else "user config"
    if not isinstance(source, str):
        raise ValueError("source: expected a string")
    extras_items = tuple(extras.items())
    return Material(name, kind, sigma, source, mu_r=mu_r, bh_points=bh, extras=extras_items, bh_repairs=repairs)


def _parent(like: Any, base: dict[str, Material] | None) -> Material:
    library = load_library() if base is None else base
    if not isinstance(like, str) or like not in library:
        known = ", ".join(sorted(library))
        raise ValueError(f"like: unknown material {like!r} (known: {known})")
    return library[like]


def _magnetic(
    name: str, spec: dict, given: list[str], parent: Material | None, extras: dict[str, float], where: str | None
) -> tuple[float | None, BhPoints | None, tuple[BhRepair, ...]]:
    """(mu_r, bh_points, bh_repairs) from the spec's one magnetic key, else from its parent."""
    strict = _strict(spec)
    if not given:
        if strict and parent.bh_repairs:
            raise ValueError(f"strict: the B-H curve of {spec['like']} was repaired; strict: true refuses it")
        return parent.mu_r, parent.bh_points, parent.bh_repairs
    extras.pop("phi", None)
    key, value = given[0], spec[given[0]]
    if key == "mu_r":
        return _positive(value, "mu_r"), None, ()
    if key == "carlson":
        points, extras["phi"] = _parse_carlson(value)
        return None, points, ()
    if strict:
        return None, _normalise_bh(value), ()
    points, repairs = repair_bh(value)
    if repairs:
        warnings.warn(repair_message(name, repairs, where), MrvalveWarning, stacklevel=3)
    return None, points, repairs


def _strict(spec: dict) -> bool:
    strict = spec.get("strict", False)
    if not isinstance(strict, bool):
        raise ValueError(f"strict: expected true or false (got {strict!r})")
    return strict


def _positive(value: Any, key: str) -> float:
    x = _number(value, key)
    if x <= 0.0:
        raise ValueError(f"{key}: must be positive (got {x})")
    return x


def load_library() -> dict[str, Material]:
    """The built-in materials of mrvalve/data/materials.yaml, keyed by id (a fresh dict each call)."""
    return dict(_parsed_library())


@functools.cache
def _parsed_library() -> dict[str, Material]:
    """The library parsed once per process (materials are frozen; callers get copies of the mapping)."""
    text = (resources.files("mrvalve") / "data" / "materials.yaml").read_text("utf-8")
    entries = yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))["materials"]  # libyaml if there
    library: dict[str, Material] = {}
    for name, spec in entries.items():
        try:
            library[name] = material_from_spec(name, spec, base=library)
        except ValueError as exc:
            raise ValueError(f"materials.yaml: materials.{name}.{exc}") from exc
    return library
