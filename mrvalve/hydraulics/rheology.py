"""MR-fluid rheology: field-induced yield stress and (shear-thinning) viscosity.

SI units throughout: H in A/m, stresses in Pa, shear rate in 1/s, viscosity in Pa·s.

Yield stress
------------
``YieldStress`` gives τy(|H|) either from Carlson's empirical fit (thesis eq. 2.3) or
from a datasheet table, optionally multiplied by a ``scale``.  The thesis scaled the
LORD MRF-132 curve "by trial and error" until it saturated at 40 kPa (its §6.2);
``scaled_to_saturate_at(40e3)`` reproduces that step.

Viscosity
---------
``Viscosity`` is Newtonian (the plastic viscosity of the Bingham model), a power law
η = a·(p·γ̇)^(−k), or one of the thinning plastic viscosities the bingham model accepts
(``THINNING_KINDS``; η0 = ``eta``, γ̇c = ``onset``, k the index):

* ``thinning``: η0·(1 + γ̇/γ̇c)^(−k), Newtonian below γ̇c and a power law well above it;
* ``plateau``: η0·min(1, (γ̇/γ̇c)^(−k)), a power law with a Newtonian plateau below γ̇c;
* ``carreau``: η0·(1 + (γ̇/γ̇c)²)^(−k/2) (Carreau, with k = 1 − n of his index n);
* ``cross``: η∞ + (η0 − η∞)/(1 + (γ̇/γ̇c)^k), η∞ = ``eta_inf`` (Cross, 0 ≤ η∞ < η0);
* ``eq21``: a·(p·γ̇)^(−k), the thesis' eq. 21 (p = 1.1e-4 s, k = 0.3) with a fitted scale a.

For k < 1 each gives a shear stress η·γ̇ that grows with γ̇.
Two published power laws are provided:

* ``GROBLER_VISCOSITY``: a = 1 Pa·s, p = 1.3e-4 s, k = 0.51 (thesis eq. 2.6, the constants
  printed right after it);
* ``THESIS_VISCOSITY``: η = (1.1e-4·γ̇)^(−0.3), i.e. a = 1 Pa·s, p = 1.1e-4 s, k = 0.3
  (thesis eq. 21).

A power law diverges at γ̇ = 0, but its stress η·γ̇ = a·p^(−k)·γ̇^(1−k) tends to 0 for k < 1;
``Viscosity.stress`` returns that limit, so pressure drops stay finite at zero flow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import PchipInterpolator

CARLSON_K: float = 271700.0
"""Pa.  Carlson's yield-stress constant.  The thesis prints 27170 in eq. 2.3, but with
φ = 0.32 that saturates at only 4.8 kPa, ten times below MRF-132DG's ≈ 48 kPa datasheet
plateau (thesis Table 2.1).  The literature value 271700 gives 47.9 kPa, which matches the
datasheet and its spot points (docs/data_sources.md §2b, §2c), so it is used here."""

CARLSON_PHI_EXPONENT: float = 1.5239
CARLSON_H_RATE: float = 6.33e-6  # m/A, the argument scale of tanh in eq. 2.3
CARRIER_CONSTANTS: dict[str, float] = {"hydrocarbon": 1.0, "water": 1.16, "silicone": 0.95}
"""Carlson's carrier-fluid factor C (thesis text after eq. 2.3; docs/data_sources.md §2b)."""

PHI_MAX: float = 0.6  # upper bound of the iron volume fraction accepted (near random close packing)

YIELD_KINDS: tuple[str, ...] = ("carlson", "table")
THINNING_KINDS: tuple[str, ...] = ("thinning", "plateau", "carreau", "cross", "eq21")
"""The η(γ̇) laws that replace the plastic viscosity of the bingham model."""
VISCOSITY_KINDS: tuple[str, ...] = ("newtonian", "power_law") + THINNING_KINDS
THESIS_P: float = 1.1e-4  # s, thesis eq. 21
THESIS_K: float = 0.3  # thesis eq. 21


def require_finite(value: object, name: str) -> float:
    """``value`` as a finite float; raises ValueError naming the parameter ``name`` otherwise.

    Accepts anything ``float()`` accepts (numbers, numeric strings).  The message starts
    with ``name`` so that config errors point at the offending key.

    >>> require_finite("2.5", "eta")
    2.5
    >>> require_finite(float("nan"), "eta")
    Traceback (most recent call last):
        ...
    ValueError: eta: must be finite (got nan)
    >>> require_finite(None, "eta")
    Traceback (most recent call last):
        ...
    ValueError: eta: must be a number (got None)
    """
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a number (got {value!r})") from None
    if not math.isfinite(x):
        raise ValueError(f"{name}: must be finite (got {x})")
    return x


def require_positive(value: object, name: str) -> float:
    """``value`` as a finite float > 0; raises ValueError naming ``name`` otherwise.

    As `require_finite`, plus the check ``value > 0``.

    >>> require_positive(0.112, "eta")
    0.112
    >>> require_positive(0, "eta")
    Traceback (most recent call last):
        ...
    ValueError: eta: must be positive (got 0.0)
    """
    x = require_finite(value, name)
    if x <= 0.0:
        raise ValueError(f"{name}: must be positive (got {x})")
    return x


def _check_phi(phi: object, name: str = "phi") -> float:
    x = require_finite(phi, name)
    if not 0.0 < x < PHI_MAX:
        raise ValueError(f"{name}: must be in (0, {PHI_MAX}) (got {x})")
    return x


def carlson_saturation(phi: float, carrier: float = 1.0) -> float:
    """Saturation yield stress C·K·φ^1.5239 of Carlson's fit, in Pa.

    The H → ∞ limit of thesis eq. 2.3 with K = 271700 Pa (docs/data_sources.md §2b).
    ``phi`` is the iron volume fraction (0 < φ < 0.6), ``carrier`` the carrier factor C
    (> 0; 1.0 hydrocarbon, 1.16 water, 0.95 silicone).

    >>> round(carlson_saturation(0.32))  # MRF-132DG: 47.9 kPa
    47862
    """
    phi = _check_phi(phi)
    carrier = require_positive(carrier, "carrier")
    return carrier * CARLSON_K * phi**CARLSON_PHI_EXPONENT


def carlson_yield_stress(h: ArrayLike, phi: float, carrier: float = 1.0) -> np.ndarray:
    """Carlson's empirical yield stress (thesis eq. 2.3, with K = 271700), in Pa.

    τy = C·K·φ^1.5239·tanh(6.33e-6·|H|), H in A/m (τy is even in H), φ the iron volume
    fraction, C the carrier factor (1.0 hydrocarbon, 1.16 water, 0.95 silicone).

    Parameters: ``h`` field strength in A/m (any shape), ``phi`` in (0, 0.6), ``carrier``
    C > 0.  Returns τy in Pa, an array of the shape of ``h``.  The form and the constant
    K = 271700 Pa (the thesis prints 27170) are discussed in docs/data_sources.md §2b,
    whose check table this reproduces.

    >>> [round(float(x) / 1e3, 2) for x in carlson_yield_stress([0.0, 1e5, -2e5], 0.32)]  # kPa
    [0.0, 26.81, 40.81]
    """
    tau_sat = carlson_saturation(phi, carrier)
    h = np.abs(np.asarray(h, dtype=float))
    return np.asarray(tau_sat * np.tanh(CARLSON_H_RATE * h))


@dataclass(frozen=True)
class YieldStress:
    """τy(|H|) in Pa: Carlson's fit or a datasheet table, times ``scale``.

    ``kind="carlson"`` needs ``phi`` (and optionally ``carrier``).  ``kind="table"`` needs
    ``table_h`` (A/m, strictly increasing, ≥ 0) and ``table_tau`` (Pa, non-decreasing, ≥ 0);
    the table is interpolated with a monotone PCHIP curve in H and held constant at the
    last value beyond the last point.  If the table does not start at H = 0, the point
    (0, 0) is put in front of it.  τy is even in H.
    """

    kind: str  # "carlson" | "table"
    phi: float | None = None
    carrier: float = 1.0
    table_h: tuple[float, ...] = ()  # A/m
    table_tau: tuple[float, ...] = ()  # Pa
    scale: float = 1.0
    _curve: PchipInterpolator | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if self.kind not in YIELD_KINDS:
            raise ValueError(f"kind: must be one of {', '.join(YIELD_KINDS)} (got {self.kind!r})")
        object.__setattr__(self, "scale", require_positive(self.scale, "scale"))
        object.__setattr__(self, "carrier", require_positive(self.carrier, "carrier"))
        if self.kind == "carlson":
            if self.phi is None:
                raise ValueError("phi: required for kind 'carlson'")
            if self.table_h or self.table_tau:
                raise ValueError("table_h: only for kind 'table'")
            object.__setattr__(self, "phi", _check_phi(self.phi))
            return
        if self.phi is not None:
            raise ValueError("phi: only for kind 'carlson'")
        h, tau = _normalise_table(self.table_h, self.table_tau)
        object.__setattr__(self, "table_h", h)
        object.__setattr__(self, "table_tau", tau)
        object.__setattr__(self, "_curve", PchipInterpolator(np.array(h), np.array(tau), extrapolate=False))

    def __call__(self, h: ArrayLike) -> np.ndarray:
        """τy in Pa at field strength ``h`` (A/m, any shape; τy is even in H).

        >>> round(float(YieldStress("carlson", phi=0.32).scaled_to_saturate_at(40e3)(1e7)))
        40000
        """
        if self._curve is None:
            return np.asarray(self.scale * carlson_yield_stress(h, self.phi, self.carrier))
        a = np.abs(np.asarray(h, dtype=float))
        h_last = self.table_h[-1]
        inside = self._curve(np.minimum(a, h_last))
        return np.asarray(self.scale * np.where(a < h_last, inside, self.table_tau[-1]))

    @property
    def saturation(self) -> float:
        """Pa: the curve's value as H → ∞, after ``scale``."""
        if self.kind == "carlson":
            return self.scale * carlson_saturation(self.phi, self.carrier)
        return self.scale * self.table_tau[-1]

    def scaled_to_saturate_at(self, tau_sat: float) -> YieldStress:
        """The same curve with ``scale`` set so that it saturates at ``tau_sat`` (Pa).

        The thesis scaled its MRF-132 curve to saturate at 40 kPa (its §6.2, Fig. 6.3).
        """
        tau_sat = require_positive(tau_sat, "tau_sat")
        unscaled = self.saturation / self.scale
        if unscaled <= 0.0:
            raise ValueError("table_tau: a curve that is zero everywhere cannot be scaled")
        return replace(self, scale=tau_sat / unscaled)


def _normalise_table(table_h: object, table_tau: object) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Validated (H, τ) tuples of floats, with (0, 0) put in front when H starts above 0."""
    try:
        h = [require_finite(x, "table_h") for x in table_h]  # type: ignore[union-attr]
        tau = [require_finite(x, "table_tau") for x in table_tau]  # type: ignore[union-attr]
    except TypeError:
        raise ValueError("table_h: table_h and table_tau must be sequences of numbers") from None
    if len(h) != len(tau):
        raise ValueError(f"table_h: {len(h)} values but table_tau has {len(tau)}")
    if len(h) < 2:
        raise ValueError(f"table_h: need at least 2 points (got {len(h)})")
    if h[0] < 0.0:
        raise ValueError(f"table_h: must be >= 0 A/m (got {h[0]})")
    if any(b <= a for a, b in zip(h, h[1:], strict=False)):
        raise ValueError("table_h: must increase strictly")
    if tau[0] < 0.0:
        raise ValueError(f"table_tau: must be >= 0 Pa (got {tau[0]})")
    if any(b < a for a, b in zip(tau, tau[1:], strict=False)):
        raise ValueError("table_tau: must not decrease")
    if h[0] > 0.0:
        h.insert(0, 0.0)
        tau.insert(0, 0.0)
    return tuple(h), tuple(tau)


@dataclass(frozen=True)
class Viscosity:
    """Viscosity η(γ̇) in Pa·s as a function of shear rate γ̇ in 1/s.

    ``kind="newtonian"``: η = ``eta`` (constant; the plastic viscosity of a Bingham fluid).
    ``kind="power_law"``: η = a·(p·γ̇)^(−k), a in Pa·s, p in s, 0 ≤ k < 1 (the defaults are
    Grobler's constants, thesis eq. 2.6).
    The thinning kinds (``THINNING_KINDS``, see the module text) take eta = η0 in Pa·s,
    onset = γ̇c in 1/s and 0 ≤ k < 1; ``cross`` also ``eta_inf`` = η∞ (Pa·s, 0 ≤ η∞ < η0);
    ``eq21`` takes a (Pa·s), p (s) and k like a power law.
    A power law's η is infinite at γ̇ = 0 for k > 0; use ``stress``
    for η·γ̇, which is finite there.
    """

    kind: str  # "newtonian" | "power_law" | one of THINNING_KINDS
    eta: float | None = None  # Pa·s
    a: float = 1.0  # Pa·s
    p: float = 1.3e-4  # s
    k: float = 0.51
    onset: float | None = None  # 1/s, the onset kinds only
    eta_inf: float | None = None  # Pa·s, cross only

    def __post_init__(self) -> None:
        if self.kind not in VISCOSITY_KINDS:
            raise ValueError(f"kind: must be one of {', '.join(VISCOSITY_KINDS)} (got {self.kind!r})")
        if self.eta_inf is not None and self.kind != "cross":
            raise ValueError("eta_inf: only for kind 'cross'")
        if self.kind in _ONSET_KINDS:
            self._check_onset_law()
            return
        if self.onset is not None:
            raise ValueError(f"onset: only for kinds {', '.join(_ONSET_KINDS)}")
        if self.kind == "newtonian":
            if self.eta is None:
                raise ValueError("eta: required for kind 'newtonian'")
            object.__setattr__(self, "eta", require_positive(self.eta, "eta"))
            return
        if self.eta is not None:
            raise ValueError(f"eta: only for kind 'newtonian' (a {self.kind} law uses a, p, k)")
        object.__setattr__(self, "a", require_positive(self.a, "a"))
        object.__setattr__(self, "p", require_positive(self.p, "p"))
        object.__setattr__(self, "k", _thinning_index(self.k))

    def _check_onset_law(self) -> None:
        object.__setattr__(self, "eta", require_positive(self.eta, "eta"))
        object.__setattr__(self, "onset", require_positive(self.onset, "onset"))
        object.__setattr__(self, "k", _thinning_index(self.k))
        if self.kind == "cross":
            eta_inf = require_finite(0.0 if self.eta_inf is None else self.eta_inf, "eta_inf")
            if not 0.0 <= eta_inf < self.eta:
                raise ValueError(f"eta_inf: must be in [0, eta = {self.eta}) Pa·s (got {eta_inf})")
            object.__setattr__(self, "eta_inf", eta_inf)

    @classmethod
    def newtonian(cls, eta: float) -> Viscosity:
        """Constant viscosity ``eta`` in Pa·s: the plastic viscosity of the Bingham model (thesis eq. 2.2).

        >>> Viscosity.newtonian(0.112)([0.0, 1e3]).tolist()
        [0.112, 0.112]
        """
        return cls("newtonian", eta=eta)

    @classmethod
    def power_law(cls, a: float, p: float, k: float) -> Viscosity:
        """η = a·(p·γ̇)^(−k): a in Pa·s, p in s, k dimensionless (0 ≤ k < 1).

        The form of Grobler's law (thesis eq. 2.6) and of the thesis' eq. 21.

        >>> float(Viscosity.power_law(1.0, 1e-4, 0.5)(1e4))  # 1·(1e-4·1e4)^−0.5 Pa·s
        1.0
        """
        return cls("power_law", a=a, p=p, k=k)

    @classmethod
    def thinning(cls, eta: float, onset: float, k: float) -> Viscosity:
        """η = eta·(1 + γ̇/onset)^(−k): eta in Pa·s, onset in 1/s, k dimensionless (0 ≤ k < 1).

        Not from the thesis: a correction found by reconciling with measurements, Newtonian
        (η = eta) well below the onset shear rate and a power law well above it.

        >>> law = Viscosity.thinning(0.112, 2e4, 0.3)
        >>> float(law(0.0)), round(float(law(2e4)), 6)  # eta, then eta·2^−0.3
        (0.112, 0.090972)
        """
        return cls("thinning", eta=eta, onset=onset, k=k)

    @classmethod
    def plateau(cls, eta: float, onset: float, k: float) -> Viscosity:
        """η = eta·min(1, (γ̇/onset)^(−k)): a power law above `onset` (1/s), Newtonian eta (Pa·s) below.

        >>> law = Viscosity.plateau(0.1, 1e3, 0.5)
        >>> float(law(500.0)), float(law(4e3))  # the plateau, then 0.1·4^−0.5
        (0.1, 0.05)
        """
        return cls("plateau", eta=eta, onset=onset, k=k)

    @classmethod
    def carreau(cls, eta: float, onset: float, k: float) -> Viscosity:
        """Carreau's η = eta·(1 + (γ̇/onset)²)^(−k/2): eta in Pa·s, onset in 1/s, 0 ≤ k < 1.

        >>> round(float(Viscosity.carreau(0.1, 1e3, 0.5)(1e3)), 6)  # 0.1·2^−0.25
        0.08409
        """
        return cls("carreau", eta=eta, onset=onset, k=k)

    @classmethod
    def cross(cls, eta: float, onset: float, k: float, eta_inf: float = 0.0) -> Viscosity:
        """Cross's η = eta_inf + (eta − eta_inf)/(1 + (γ̇/onset)^k): Pa·s, onset in 1/s, 0 ≤ k < 1.

        >>> float(Viscosity.cross(0.1, 1e3, 0.5, eta_inf=0.02)(1e3))  # 0.02 + 0.08/2
        0.06
        """
        return cls("cross", eta=eta, onset=onset, k=k, eta_inf=eta_inf)

    @classmethod
    def eq21(cls, a: float = 1.0, p: float = THESIS_P, k: float = THESIS_K) -> Viscosity:
        """The thesis' eq. 21, η = a·(p·γ̇)^(−k) with a fitted scale a (Pa·s), as a bingham plastic viscosity.

        a = 1 Pa·s, p = 1.1e-4 s, k = 0.3 is the thesis' law (`THESIS_VISCOSITY`).

        >>> round(float(Viscosity.eq21(0.1)(1e4)), 6)  # 0.1·(1.1)^−0.3
        0.097181
        """
        return cls("eq21", a=a, p=p, k=k)

    @property
    def is_newtonian(self) -> bool:
        """True when η does not depend on the shear rate."""
        return self.kind == "newtonian" or self.k == 0.0

    @property
    def is_plastic_law(self) -> bool:
        """True for the laws that replace the bingham model's plastic viscosity (`THINNING_KINDS`)."""
        return self.kind in THINNING_KINDS

    def __call__(self, shear_rate: ArrayLike) -> np.ndarray:
        """η in Pa·s at shear rate ``shear_rate`` (1/s, any shape; magnitudes are used).

        Returns an array of the shape of ``shear_rate``; a power law gives inf at γ̇ = 0.

        >>> round(float(THESIS_VISCOSITY(1e4)), 4)  # thesis eq. 21: (1.1e-4·1e4)^−0.3
        0.9718
        """
        rate = np.abs(np.asarray(shear_rate, dtype=float))
        if self.kind == "newtonian":
            return np.full(rate.shape, self.eta)
        if self.kind in _ONSET_KINDS:
            return np.asarray(_ONSET_LAWS[self.kind](self, rate / self.onset))
        with np.errstate(divide="ignore"):
            return np.asarray(self.a * (self.p * rate) ** (-self.k))

    def stress(self, shear_rate: ArrayLike) -> np.ndarray:
        """Viscous shear stress τη = η(γ̇)·γ̇ in Pa (thesis eq. 20); 0 at γ̇ = 0.

        ``shear_rate`` in 1/s (any shape; magnitudes are used).  For a power law it is
        evaluated as a·p^(−k)·γ̇^(1−k), which is finite at γ̇ = 0.

        >>> Viscosity.newtonian(0.112).stress([0.0, 1e3]).tolist()
        [0.0, 112.0]
        >>> float(THESIS_VISCOSITY.stress(0.0))
        0.0
        """
        rate = np.abs(np.asarray(shear_rate, dtype=float))
        if self.kind not in ("power_law", "eq21"):
            return np.asarray(self(rate) * rate)
        return np.asarray(self.a * self.p ** (-self.k) * rate ** (1.0 - self.k))


def _cross(law: Viscosity, x: np.ndarray) -> np.ndarray:
    return law.eta_inf + (law.eta - law.eta_inf) / (1.0 + x**law.k)


_ONSET_LAWS = {  # η of each onset kind at x = γ̇/γ̇c
    "thinning": lambda law, x: law.eta * (1.0 + x) ** (-law.k),
    "plateau": lambda law, x: law.eta * np.maximum(x, 1.0) ** (-law.k),
    "carreau": lambda law, x: law.eta * (1.0 + x * x) ** (-0.5 * law.k),
    "cross": _cross,
}
_ONSET_KINDS: tuple[str, ...] = tuple(_ONSET_LAWS)


def _thinning_index(value: object) -> float:
    k = require_finite(value, "k")
    if not 0.0 <= k < 1.0:
        raise ValueError(f"k: must be in [0, 1) so that the stress grows with shear rate (got {k})")
    return k


GROBLER_VISCOSITY: Viscosity = Viscosity.power_law(a=1.0, p=1.3e-4, k=0.51)
"""Grobler's shear-thinning law, thesis eq. 2.6 (a = 1, p = 1.3e-4, k = 0.51, printed after it)."""

THESIS_VISCOSITY: Viscosity = Viscosity.power_law(a=1.0, p=1.1e-4, k=0.3)
"""The thesis' final shear-thinning law, eq. 21: η = (1.1e-4·γ̇)^(−0.3)."""
