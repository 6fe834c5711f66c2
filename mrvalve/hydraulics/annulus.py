"""Pressure drop of an MR fluid through an annular gap in flow (valve) mode.

SI units throughout: lengths in m, flow Q in m³/s, pressures in Pa, shear rate in 1/s.

Geometry
--------
The annulus of radial width g and mean radius r_m is treated as a parallel-plate
channel of width w = 2π·r_m (good for g/r_m ≲ 0.1).  Flows are magnitudes (Q ≥ 0); the
pressure drop of reversed flow has the same size.

The field along the gap
-----------------------
The field is given as an |H| profile along the gap: sample heights ``z`` (m) and |H|
there (A/m).  The yield part is integrated along z, ∫τy(H(z))dz, rather than evaluated
at one mean H: τy(H) is concave, so a profile with a dip (beside the non-magnetic spacer)
gives less than its mean H would.  By default the trapezoid rule over the sample points
is used, so the profile covers z[-1] − z[0]; pass ``weights`` (m, one per sample, e.g. the
cell lengths of a midpoint rule) to choose another quadrature.  The covered span must not
exceed ``annulus.length``; over the rest of the flow path only the viscous term acts.

Models (``pressure_drop``)
--------------------------
``"bingham"`` (Phillips, thesis eq. 2.5), with a constant plastic viscosity η:
    ΔP = 12ηQL/(g³w) + (1/g)·∫c·τy(H(z))dz.  ``c`` is a fixed number, ``"yang"`` (default;
    Yang et al. 2002, evaluated with the local τy: c = 2.07 + 12Qη/(12Qη + 0.4wg²τy)) or
    ``"exact"``: the exact plane-Poiseuille Bingham gradient G(z) (docs/data_sources.md §4) is
    integrated along the profile, ΔP = ∫G dz + 12ηQ(L − span)/(g³w); the reported
    viscous part is 12ηQL/(g³w) and the field part the rest.
``"grobler"`` (thesis eq. 2.6):
    ΔP = 12η(γ̇)QL/(g³w) + (c/g)·∫τy dz·½(2 − e^(−q·γ̇)), η(γ̇) = a(pγ̇)^(−k),
    with Grobler's a = 1, p = 1.3e-4, k = 0.51, q = 1e-3, c = 2 (thesis, text after eq. 2.6).
``"shear_thinning"`` (the thesis' final model, eqs. 19–21):
    ΔP = C·4·L·τη/D + (c/g)·∫τy dz, τη = η(γ̇)·γ̇, η = (1.1e-4·γ̇)^(−0.3), c = 0.7, C a
    fitted scale (default 1; not given in the thesis), D = 2g the hydraulic diameter.
    With D = 2g, C = 1 and a Newtonian η it is exactly Phillips' viscous term, 2Lτη/g.

In every model γ̇ = 6Q/(wg²) is the Newtonian wall shear rate (the thesis' γ̇).  Optional
minor losses K·ρ·v²/2, v = Q/(wg), are added to the viscous part (``minor_k`` > 0).

Corrections found by reconciling with measurements (all off by default)
-----------------------------------------------------------------------
* a thinning plastic viscosity in the bingham model (a `Viscosity` of one of
  ``rheology.THINNING_KINDS``: the rational, plateau power-law, Carreau, Cross or eq.-21
  law): η(γ̇) at the wall shear rate of each flow replaces η in the viscous term and in
  Yang's c;
* ``field_loss_flow`` Q_c: the field part falls with flow (chains broken by the flow), by
  `field_loss_factor`: 1/(1 + (Q/Q_c)^m) (``"rational"``, m = 1 by default) or
  exp(−Q/Q_c) (``"exponential"``);
* ``offset``: a constant ΔP0 added to the total (a sensor zero or seal-friction offset).

Zero flow
---------
At Q = 0 the viscous part is 0 and the field part is the static yield (blocking) pressure:
(c/g)∫τy dz for a fixed c; 2.07/g·∫τy dz for Yang's c; 2/g·∫τy dz for the exact solution
(the flow stops when G < 2τy/g everywhere); (c/2g)∫τy dz for Grobler's model (his factor
½(2 − e⁰) = ½); (c/g)∫τy dz for the shear-thinning model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .rheology import THESIS_VISCOSITY, THINNING_KINDS, Viscosity, YieldStress, require_finite, require_positive

MODELS: tuple[str, ...] = ("bingham", "grobler", "shear_thinning")
FIELD_LOSS_FORMS: tuple[str, ...] = ("rational", "exponential")
C_MODES: tuple[str, ...] = ("yang", "exact")

YANG_C0: float = 2.07  # Yang et al. (2002): c = 2.07 + 12Qη/(12Qη + 0.4wg²τy)
YANG_B: float = 0.4
THESIS_C: float = 0.7  # thesis §6.2, fitted yield factor of eq. 19
EXACT_C_HIGH_FLOW: float = 3.0  # exact Bingham: c → 3 as the yield term becomes small


# ---------------------------------------------------------------------------
# validation helpers


def _flows(q: ArrayLike) -> np.ndarray:
    flows = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(flows)):
        raise ValueError("q: flows must be finite")
    if np.any(flows < 0.0):
        raise ValueError("q: flows must be >= 0 m³/s (give magnitudes)")
    return flows


def fixed_c(c: object) -> float:
    value = require_finite(c, "c")
    if value <= 0.0:
        raise ValueError(f"c: must be positive (got {value})")
    return value


def _viscosity(viscosity: float | Viscosity) -> Viscosity:
    if isinstance(viscosity, Viscosity):
        return viscosity
    return Viscosity.newtonian(require_finite(viscosity, "viscosity"))


def _plastic_viscosity(viscosity: float | Viscosity | None) -> float:
    """Constant η (Pa·s) for the bingham model."""
    if viscosity is None:
        raise ValueError("viscosity: the bingham model needs the plastic viscosity (Pa·s)")
    law = _viscosity(viscosity)
    if law.kind == "newtonian":
        return float(law.eta)
    if law.k == 0.0:
        return float(law.a)
    raise ValueError(f"viscosity: the bingham model needs a constant (Newtonian) viscosity or a thinning plastic "
                     f"law ({', '.join(THINNING_KINDS)}), not a {law.kind} law")


@dataclass(frozen=True)
class Annulus:
    """Annular flow gap in the parallel-plate approximation.

    ``gap`` g is the radial width (m), ``mean_radius`` r_m the radius of the gap's
    centre line (m) and ``length`` L the total length the fluid flows through the gap (m),
    which sets the viscous term.  Valid for g/r_m ≲ 0.1.
    """

    gap: float  # m
    mean_radius: float  # m
    length: float  # m

    def __post_init__(self) -> None:
        for name in ("gap", "mean_radius", "length"):
            value = require_finite(getattr(self, name), name)
            if value <= 0.0:
                raise ValueError(f"{name}: must be positive (got {value} m)")
            object.__setattr__(self, name, value)
        if self.gap >= 2.0 * self.mean_radius:
            raise ValueError(f"gap: {self.gap} m leaves no core inside a mean radius of {self.mean_radius} m")

    @property
    def width(self) -> float:
        """m: the channel width w = 2π·r_m."""
        return 2.0 * math.pi * self.mean_radius

    @property
    def hydraulic_diameter(self) -> float:
        """m: D_h = 2g (four times the area over the wetted perimeter of a thin gap)."""
        return 2.0 * self.gap

    @property
    def area(self) -> float:
        """m²: the flow area w·g."""
        return self.width * self.gap


@dataclass(frozen=True)
class GroblerConstants:
    """Constants of Grobler's model (thesis eq. 2.6 and the text after it).

    η(γ̇) = a·(p·γ̇)^(−k) (a in Pa·s, p in s); the yield term is multiplied by
    ½(2 − e^(−q·γ̇)) (q in s) and c.
    """

    a: float = 1.0
    p: float = 1.3e-4
    k: float = 0.51
    q: float = 1e-3
    c: float = 2.0

    def __post_init__(self) -> None:
        for name in ("a", "p", "q", "c"):
            value = require_finite(getattr(self, name), name)
            if value <= 0.0:
                raise ValueError(f"{name}: must be positive (got {value})")
            object.__setattr__(self, name, value)
        Viscosity.power_law(self.a, self.p, self.k)  # validates k

    @property
    def viscosity(self) -> Viscosity:
        """Grobler's power-law viscosity a·(p·γ̇)^(−k)."""
        return Viscosity.power_law(self.a, self.p, self.k)

    def yield_factor(self, shear_rate: ArrayLike) -> np.ndarray:
        """½(2 − e^(−q·γ̇)): ½ at rest, → 1 at high shear rate."""
        rate = np.abs(np.asarray(shear_rate, dtype=float))
        return np.asarray(0.5 * (2.0 - np.exp(-self.q * rate)))


GROBLER: GroblerConstants = GroblerConstants()
"""Grobler's published constants: a = 1, p = 1.3e-4, k = 0.51, q = 1e-3, c = 2."""


@dataclass(frozen=True)
class PressureDrop:
    """Pressure drop per flow (arrays of the shape of ``q``), in Pa.

    ``total`` = ``viscous`` + ``field`` + ``offset``; ``viscous`` includes minor losses.
    """

    total: np.ndarray  # Pa
    viscous: np.ndarray  # Pa
    field: np.ndarray  # Pa, field-induced part
    offset: float = 0.0  # Pa, constant offset (measurement zero or friction)


# ---------------------------------------------------------------------------
# closed forms


def viscous_drop(q: ArrayLike, annulus: Annulus, viscosity_pa_s: float) -> np.ndarray:
    """Newtonian plane-Poiseuille pressure drop 12ηQL/(g³w), in Pa.

    The viscous term of Phillips' equation (thesis eq. 2.5) over the whole gap length.

    Parameters: ``q`` flow Q in m³/s (≥ 0, any shape); ``annulus`` gives g, w = 2π·r_m and
    L = ``annulus.length`` in m; ``viscosity_pa_s`` the (plastic) viscosity η in Pa·s.
    Returns an array of the shape of ``q``, in Pa.

    >>> gap = Annulus(gap=1e-3, mean_radius=0.1 / (2 * math.pi), length=0.05)  # w = 0.1 m
    >>> round(float(viscous_drop(1e-4, gap, 0.1)), 6)  # 12·0.1·1e-4·0.05/(1e-9·0.1)
    60000.0
    """
    q = _flows(q)
    g, w = annulus.gap, annulus.width
    return np.asarray(12.0 * viscosity_pa_s * q * annulus.length / (g**3 * w))


def wall_shear_rate(q: ArrayLike, annulus: Annulus) -> np.ndarray:
    """Newtonian wall shear rate γ̇ = 6Q/(wg²) of plane-Poiseuille flow, in 1/s.

    The shear rate the thesis uses in its viscosity law (thesis eq. 21).  ``q`` is the
    flow in m³/s (≥ 0, any shape), g and w = 2π·r_m come from ``annulus`` (m).  Returns
    an array of the shape of ``q``, in 1/s.

    >>> gap = Annulus(gap=1e-3, mean_radius=0.1 / (2 * math.pi), length=0.05)  # w = 0.1 m
    >>> round(float(wall_shear_rate(1e-4, gap)), 6)  # 6·1e-4/(0.1·1e-6)
    6000.0
    """
    q = _flows(q)
    return np.asarray(6.0 * q / (annulus.width * annulus.gap**2))


def bingham_gradient_exact(q: ArrayLike, tau_y: ArrayLike, annulus_gap: float, width: float, eta: float) -> np.ndarray:
    """Pressure gradient G (Pa/m) of plane-Poiseuille Bingham flow, exact.

    Solves Q = (w g³ G/12η)·(1 − 3δ/2 + δ³/2), δ = 2τy/(gG) ≤ 1 for G, broadcasting over
    ``q`` (m³/s, ≥ 0) and ``tau_y`` (Pa, ≥ 0); g = ``annulus_gap`` (m), w = ``width`` (m),
    η = ``eta`` (Pa·s).  With G0 = 2τy/g and a = Gn/G0, Gn = 12ηQ/(wg³) the Newtonian
    gradient, δ solves the depressed cubic δ³ − (3 + 2a)δ + 2 = 0; its root in (0, 1] is
    taken in trigonometric form and G = G0/δ is written through the other two roots
    (Vieta), which keeps full precision from a → 0 (G → 2τy/g, no flow below it) to
    a → ∞ (G → Gn, the Newtonian limit).  τy = 0 gives G = Gn exactly.

    Source: the exact parallel-plate Bingham solution of docs/data_sources.md §4 (used by
    ``pressure_drop(..., c="exact")``).  Returns an array of the broadcast shape of ``q``
    and ``tau_y``, in Pa/m.

    >>> G = bingham_gradient_exact([0.0, 1e-4], 20e3, 1e-3, 0.1, 0.1)
    >>> [round(float(x)) for x in G]  # at Q = 0 the static yield gradient 2τy/g
    [40000000, 46222129]
    >>> float(bingham_gradient_exact(1e-4, 0.0, 1e-3, 0.1, 0.1))  # τy = 0: 12ηQ/(wg³)
    1200000.0
    """
    q = _flows(q)
    tau = np.asarray(tau_y, dtype=float)
    if np.any(tau < 0.0):
        raise ValueError("tau_y: must be >= 0")
    g, w, eta = (require_positive(v, name)
                 for v, name in ((annulus_gap, "annulus_gap"), (width, "width"), (eta, "eta")))
    g_newton = 12.0 * eta * q / (w * g**3)
    q_b, tau_b = np.broadcast_arrays(g_newton, tau)
    out = np.array(q_b, dtype=float)  # τy = 0: Newtonian
    yielding = tau_b > 0.0
    if np.any(yielding):
        t = tau_b[yielding]
        a = q_b[yielding] * g / (2.0 * t)
        one_minus_x = -np.expm1(-1.5 * np.log1p(2.0 * a / 3.0))  # 1 − (3/(3+2a))^1.5, accurately
        beta = np.arcsin(np.sqrt(0.5 * one_minus_x))
        theta = math.pi / 3.0 - 2.0 * beta / 3.0
        # roots m·cos(θ) and m·cos(θ + 2π/3), m² = 4(3 + 2a)/3; δ = −2/(their product)
        product = np.cos(theta) * np.cos(theta + 2.0 * math.pi / 3.0)  # < 0
        out[yielding] = -(2.0 * t / g) * (2.0 / 3.0) * (3.0 + 2.0 * a) * product
    return out


def yang_coefficient(q: ArrayLike, tau_y: ArrayLike, annulus: Annulus, eta: float) -> np.ndarray:
    """Yang et al.'s yield coefficient c = 2.07 + 12Qη/(12Qη + 0.4wg²τy), dimensionless.

    The closed-form c of Phillips' equation (thesis eq. 2.5) from Yang, Spencer, Carlson &
    Sain (2002); see docs/data_sources.md §4 for the source and its accuracy against the
    exact solution (within about ±2 % in ΔP).  ``q`` is the flow in m³/s (≥ 0), ``tau_y``
    the yield stress in Pa, both broadcast; g and w from ``annulus`` (m); ``eta`` the
    plastic viscosity in Pa·s.  Returns an array of the broadcast shape.

    c → 3.07 when the yield term is small and → 2.07 when it dominates (or at Q = 0).
    Where τy = 0 and Q = 0 (0/0) the limit of a vanishing yield term, 3.07, is returned.

    >>> gap = Annulus(gap=1e-3, mean_radius=0.1 / (2 * math.pi), length=0.05)
    >>> [round(float(c), 4) for c in yang_coefficient([0.0, 1e-4], 20e3, gap, 0.1)]
    [2.07, 2.2004]
    >>> float(yang_coefficient(1e-4, 0.0, gap, 0.1))
    3.07
    """
    q = _flows(q)
    tau = np.asarray(tau_y, dtype=float)
    viscous = 12.0 * q * eta
    plastic = YANG_B * annulus.width * annulus.gap**2 * tau
    denominator = viscous + plastic
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(denominator > 0.0, viscous / np.where(denominator > 0.0, denominator, 1.0), 1.0)
    return np.asarray(YANG_C0 + ratio)


# ---------------------------------------------------------------------------
# the field profile


def trapezoid_weights(z: ArrayLike) -> np.ndarray:
    """Trapezoid-rule weights (m) for samples at increasing heights ``z`` (m).

    >>> trapezoid_weights([0.0, 1e-3, 3e-3]).tolist()
    [0.0005, 0.0015, 0.001]
    """
    z = np.asarray(z, dtype=float)
    if z.ndim != 1 or z.size < 2:
        raise ValueError("z: need a 1-D array of at least 2 heights")
    dz = np.diff(z)
    if np.any(dz <= 0.0):
        raise ValueError("z: heights must increase strictly")
    weights = np.zeros(z.size)
    weights[:-1] += 0.5 * dz
    weights[1:] += 0.5 * dz
    return weights


def gap_profile(
    z: ArrayLike, h: ArrayLike, weights: ArrayLike | None, annulus: Annulus | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(|H| samples in A/m, quadrature weights in m) of a validated profile.

    With ``annulus`` the span the weights cover must not exceed its length."""
    h = np.abs(np.asarray(h, dtype=float))
    z = np.asarray(z, dtype=float)
    if h.ndim != 1 or h.shape != z.shape:
        raise ValueError(f"h: must be 1-D with one value per height (z has shape {z.shape}, h {h.shape})")
    if not np.all(np.isfinite(h)):
        raise ValueError("h: must be finite")
    if weights is None:
        wts = trapezoid_weights(z)
    else:
        wts = np.asarray(weights, dtype=float)
        if wts.shape != z.shape:
            raise ValueError(f"weights: need one per height (got shape {wts.shape}, z has {z.shape})")
        if np.any(wts < 0.0) or not np.all(np.isfinite(wts)):
            raise ValueError("weights: must be finite and >= 0 m")
    span = float(wts.sum())
    if annulus is not None and span > annulus.length * (1.0 + 1e-9):
        raise ValueError(f"z: the profile spans {span:.6g} m, more than annulus.length = {annulus.length:.6g} m")
    return h, wts


def yield_integral(z: ArrayLike, h: ArrayLike, yield_stress: YieldStress, weights: ArrayLike | None = None) -> float:
    """The yield integral ∫τy(|H(z)|)dz along the gap, in Pa·m.

    ``z`` are sample heights in m (strictly increasing), ``h`` the field there in A/m
    (signs are ignored), ``yield_stress`` the τy(H) curve (Pa).  The trapezoid rule over
    ``z`` is used unless ``weights`` (m, one per sample) are given.  Divided by g and
    multiplied by c it is the field term of Phillips' equation (thesis eq. 2.5) with
    τy·L replaced by the integral along the profile.

    >>> flat = YieldStress("table", table_h=(0.0, 1e6), table_tau=(20e3, 20e3))  # 20 kPa
    >>> yield_integral([-0.02, 0.0, 0.02], [1e5, 1e5, 1e5], flat)  # 20 kPa × 40 mm
    800.0
    """
    h_abs, wts = gap_profile(z, h, weights)
    return float(np.dot(wts, yield_stress(h_abs)))


# ---------------------------------------------------------------------------
# the models


def pressure_drop(
    model: str,
    q: ArrayLike,
    annulus: Annulus,
    z: ArrayLike,
    h: ArrayLike,
    yield_stress: YieldStress,
    viscosity: float | Viscosity | None = None,
    *,
    c: float | str | None = None,
    grobler: GroblerConstants = GROBLER,
    scale_C: float = 1.0,
    minor_k: float = 0.0,
    density: float | None = None,
    weights: ArrayLike | None = None,
    field_loss_flow: float | None = None,
    field_loss_form: str = "rational",
    field_loss_exponent: float = 1.0,
    offset: float = 0.0,
) -> PressureDrop:
    """Pressure drop (Pa) of flows ``q`` (m³/s, ≥ 0) through ``annulus`` with the field profile (z, h).

    ``model`` is ``"bingham"``, ``"grobler"`` or ``"shear_thinning"`` (see the module text).
    ``viscosity`` is the fluid's plastic viscosity η in Pa·s (a number) or a `Viscosity`
    law.  The bingham model needs a constant η (a number or a Newtonian `Viscosity`) or a
    thinning plastic viscosity (`Viscosity.is_plastic_law`).  The
    grobler and shear_thinning models carry their own law (Grobler's power law from
    ``grobler``; the thesis' eq. 21): they ignore a plain number or ``None`` and use
    their law unless a `Viscosity` instance is passed, which replaces it.  ``c`` defaults
    per model: "yang" for bingham (also a number or "exact"), ``grobler.c`` = 2 for
    grobler, 0.7 for shear_thinning.  ``scale_C`` is the thesis' fitted scale C of eq. 19 (shear_thinning
    only).  ``minor_k`` (sum of the minor-loss coefficients K) with ``density`` (kg/m³)
    adds K·ρ·v²/2, v = Q/(wg), to the viscous part.  ``weights`` (m) replace the trapezoid
    rule over ``z``.  ``field_loss_flow`` Q_c (m³/s) multiplies the field part by
    `field_loss_factor` of ``field_loss_form`` and ``field_loss_exponent`` (1/(1 + Q/Q_c) by
    default); ``offset`` (Pa) is added to the total.

    Equations: Phillips (thesis eq. 2.5) with Yang's or the exact c (docs/data_sources.md
    §4), Grobler (thesis eq. 2.6), the thesis' final model (eqs. 19–21); minor losses as in
    `minor_loss`.  Returns a `PressureDrop` whose arrays have the shape of ``q``, in Pa.

    >>> gap = Annulus(gap=1e-3, mean_radius=0.1 / (2 * math.pi), length=0.05)
    >>> flat = YieldStress("table", table_h=(0.0, 1e6), table_tau=(20e3, 20e3))
    >>> z, h = [-0.02, 0.0, 0.02], [1e5, 1e5, 1e5]  # 40 mm of the 50 mm gap in the field
    >>> drop = pressure_drop("bingham", 1e-4, gap, z, h, flat, 0.1, c=2.0)
    >>> round(float(drop.viscous)), round(float(drop.field))  # 12ηQL/(g³w), c/g·∫τy dz
    (60000, 1600000)
    """
    if model not in MODELS:
        raise ValueError(f"model: must be one of {', '.join(MODELS)} (got {model!r})")
    flows = _flows(q)
    h_abs, wts = gap_profile(z, h, weights, annulus)
    tau = yield_stress(h_abs)  # Pa at each sample
    scale_C = require_finite(scale_C, "scale_C")
    if model != "shear_thinning" and scale_C != 1.0:
        raise ValueError(f"scale_C: only the shear_thinning model has a fitted scale C (got {scale_C} for {model})")
    if scale_C <= 0.0:
        raise ValueError(f"scale_C: must be positive (got {scale_C})")
    g, L = annulus.gap, annulus.length
    rate = wall_shear_rate(flows, annulus)

    if model == "bingham" and _plastic_law(viscosity):
        viscous = 2.0 * L / g * viscosity.stress(rate)
    elif model == "bingham":
        viscous = viscous_drop(flows, annulus, _plastic_viscosity(viscosity))
    elif model == "grobler":
        law = viscosity if isinstance(viscosity, Viscosity) else grobler.viscosity
        viscous = 2.0 * L / g * law.stress(rate)  # = 12 η(γ̇) Q L/(g³w)
    else:
        law = viscosity if isinstance(viscosity, Viscosity) else THESIS_VISCOSITY
        viscous = scale_C * 4.0 * L * law.stress(rate) / annulus.hydraulic_diameter
    field = _field_part(model, flows, rate, tau, wts, annulus, viscosity, c, grobler)

    viscous = viscous + minor_loss(flows, annulus, minor_k, density)
    if field_loss_flow:
        field = field * field_loss_factor(flows, field_loss_flow, field_loss_form, field_loss_exponent)
    offset = require_finite(offset, "offset")
    return PressureDrop(total=np.asarray(viscous + field + offset), viscous=np.asarray(viscous),
                        field=np.asarray(field), offset=offset)


def field_loss_factor(q: ArrayLike, flow: float, form: str = "rational", exponent: float = 1.0) -> np.ndarray:
    """The fraction of the field-induced drop left at flows ``q`` (m³/s) by chains broken by the flow.

    ``form`` ``"rational"``: 1/(1 + (Q/Q_c)^m), m = ``exponent`` > 0 (m = 1: 1/(1 + Q/Q_c));
    ``"exponential"``: exp(−Q/Q_c) (``exponent`` must stay 1).  Q_c = ``flow`` in m³/s.
    Both are 1 at Q = 0 and fall as 1 − Q/Q_c at Q ≪ Q_c (for m = 1).

    >>> field_loss_factor([0.0, 1e-4], 1e-4).tolist(), round(float(field_loss_factor(1e-4, 1e-4, "exponential")), 6)
    ([1.0, 0.5], 0.367879)
    """
    q = _flows(q)
    q_c = require_positive(flow, "field_loss_flow")
    m = require_positive(exponent, "field_loss_exponent")
    if form == "exponential":
        if m != 1.0:
            raise ValueError(f"field_loss_exponent: only for the rational form (got {m} with exponential)")
        return np.exp(-q / q_c)
    if form != "rational":
        raise ValueError(f"field_loss_form: must be one of {', '.join(FIELD_LOSS_FORMS)} (got {form!r})")
    ratio = q / q_c
    return 1.0 / (1.0 + (ratio if m == 1.0 else ratio**m))


def field_drops(
    model: str,
    q: float,
    annulus: Annulus,
    z: ArrayLike,
    profiles: ArrayLike,
    yield_stress: YieldStress,
    viscosity: float | Viscosity | None = None,
    *,
    c: float | str | None = None,
    grobler: GroblerConstants = GROBLER,
    weights: ArrayLike | None = None,
    field_loss_flow: float | None = None,
    field_loss_form: str = "rational",
    field_loss_exponent: float = 1.0,
) -> np.ndarray:
    """The field-induced drop (Pa) at one flow ``q`` (m³/s) for each |H| profile, in one pass.

    ``profiles`` (A/m) has one profile per row, sampled at the heights ``z`` (m). Row k
    gives ``pressure_drop(model, q, annulus, z, profiles[k], …).field[0]`` (to round-off);
    the other arguments are `pressure_drop`'s. The step responses read the field drop of
    hundreds of profiles, which one call per profile spent most of its time validating.
    """
    if model not in MODELS:
        raise ValueError(f"model: must be one of {', '.join(MODELS)} (got {model!r})")
    flows = _flows(np.atleast_1d(q))
    rows = np.abs(np.asarray(profiles, dtype=float))
    if flows.shape != (1,) or rows.ndim != 2 or len(rows) == 0:
        raise ValueError(f"give one flow and a 2-D array of profiles (got q {flows.shape}, profiles {rows.shape})")
    if not np.all(np.isfinite(rows)):
        raise ValueError("profiles: must be finite")
    _, wts = gap_profile(z, rows[0], weights, annulus)
    tau = yield_stress(rows)
    rate = wall_shear_rate(flows, annulus)
    if model == "bingham" and c == "exact":  # the exact gradient solves per profile
        field = np.concatenate([_field_part(model, flows, rate, t, wts, annulus, viscosity, c, grobler) for t in tau])
    else:
        field = _field_part(model, flows, rate, tau, wts, annulus, viscosity, c, grobler)
    if field_loss_flow:
        field = field * field_loss_factor(flows, field_loss_flow, field_loss_form, field_loss_exponent)
    return np.asarray(field, dtype=float).reshape(len(rows))


def _plastic_law(viscosity: float | Viscosity | None) -> bool:
    return isinstance(viscosity, Viscosity) and viscosity.is_plastic_law


def _field_part(model: str, flows: np.ndarray, rate: np.ndarray, tau: np.ndarray, wts: np.ndarray,
                annulus: Annulus, viscosity: float | Viscosity | None, c: float | str | None,
                grobler: GroblerConstants) -> np.ndarray:
    """The field-induced drop (Pa) of each flow for the yield stresses ``tau`` (Pa) at the heights of ``wts`` (m).

    ``tau`` of shape (n_z,) gives one value per flow; of shape (P, n_z) with one flow, one per profile.
    ``rate`` is the wall shear rate of each flow (1/s).
    """
    if model == "bingham":
        mode = "yang" if c is None else c
        if _plastic_law(viscosity):
            eta_q = viscosity(rate)  # η at each flow's wall shear rate; Q·η → 0 at Q = 0 even where η(0) = ∞
            return _bingham_field(flows, tau, wts, annulus, np.where(np.isfinite(eta_q), eta_q, 1.0), mode)
        return _bingham_field(flows, tau, wts, annulus, _plastic_viscosity(viscosity), mode)
    if model == "grobler":
        c_value = grobler.c if c is None else fixed_c(c)
        return c_value / annulus.gap * (tau @ wts) * grobler.yield_factor(rate)
    c_value = THESIS_C if c is None else fixed_c(c)
    return _spread(c_value / annulus.gap * (tau @ wts), flows)


def _spread(value: float | np.ndarray, flows: np.ndarray) -> np.ndarray:
    """A drop that does not depend on the flow, over the flows (and profiles) it applies to."""
    return np.array(np.broadcast_to(value, np.broadcast_shapes(flows.shape, np.shape(value))))


def _bingham_field(
    flows: np.ndarray, tau: np.ndarray, wts: np.ndarray, annulus: Annulus, eta: float | np.ndarray,
    c: float | str,
) -> np.ndarray:
    """Field part (Pa) of the bingham model for each flow; ``eta`` (Pa·s) is one value or one per flow."""
    g = annulus.gap
    if isinstance(c, str):
        if c not in C_MODES:
            raise ValueError(f"c: must be a number or one of {', '.join(C_MODES)} (got {c!r})")
        eta_q = np.broadcast_to(np.asarray(eta, dtype=float), flows.shape)[..., None]
        if c == "yang":
            local_c = yang_coefficient(flows[..., None], tau, annulus, eta_q)
            return np.asarray(np.sum(local_c * tau * wts, axis=-1) / g)
        gradient = np.empty(flows.shape + tau.shape)
        for idx in np.ndindex(flows.shape):
            gradient[idx] = bingham_gradient_exact(flows[idx], tau, g, annulus.width, float(eta_q[idx][0]))
        g_newton = 12.0 * eta_q * flows[..., None] / (annulus.width * g**3)
        return np.asarray(np.sum((gradient - g_newton) * wts, axis=-1))
    return _spread(fixed_c(c) / g * (tau @ wts), flows)


def minor_loss(q: ArrayLike, annulus: Annulus, minor_k: float, density: float | None) -> np.ndarray:
    """Minor losses K·ρ·v²/2 in Pa, with v = Q/(wg) the mean gap velocity.

    ``q`` flow in m³/s (≥ 0), ``annulus`` gives the flow area w·g (m²), ``minor_k`` the sum
    of the loss coefficients K (≥ 0, dimensionless; values in docs/data_sources.md §4),
    ``density`` ρ in kg/m³ (needed when ``minor_k`` > 0).  Returns an array of the shape
    of ``q`` in Pa; zeros when ``minor_k`` = 0.

    >>> gap = Annulus(gap=1e-3, mean_radius=0.1 / (2 * math.pi), length=0.05)
    >>> round(float(minor_loss(1e-4, gap, 1.0, 3050.0)), 6)  # v = 1 m/s: ½·3050·1²
    1525.0
    """
    q = _flows(q)
    k = require_finite(minor_k, "minor_k")
    if k < 0.0:
        raise ValueError(f"minor_k: must be >= 0 (got {k})")
    if k == 0.0:
        return np.zeros(q.shape)
    if density is None:
        raise ValueError("density: needed (kg/m³) when minor_k > 0")
    rho = require_finite(density, "density")
    if rho <= 0.0:
        raise ValueError(f"density: must be positive (got {rho} kg/m³)")
    v = q / annulus.area
    return np.asarray(0.5 * k * rho * v**2)


__all__ = [
    "Annulus",
    "GROBLER",
    "GroblerConstants",
    "PressureDrop",
    "bingham_gradient_exact",
    "field_drops",
    "field_loss_factor",
    "minor_loss",
    "pressure_drop",
    "trapezoid_weights",
    "viscous_drop",
    "wall_shear_rate",
    "yang_coefficient",
    "yield_integral",
]
