"""What a valve's gap can hold, from the pressure-drop models of `annulus`: the blocking pressure (the
drop at a small flow), the field part's high-flow limit, and the flow at which the field part reaches a
given fraction of that limit."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from .annulus import (
    EXACT_C_HIGH_FLOW,
    GROBLER,
    MODELS,
    THESIS_C,
    YANG_C0,
    Annulus,
    GroblerConstants,
    fixed_c,
    gap_profile,
    pressure_drop,
)
from .rheology import Viscosity, YieldStress, require_finite


def blocking_pressure(
    model: str,
    annulus: Annulus,
    z: ArrayLike,
    h: ArrayLike,
    yield_stress: YieldStress,
    viscosity: float | Viscosity | None = None,
    *,
    q: float = 0.0,
    **options: Any,
) -> float:
    """Total pressure drop (Pa) at the low flow ``q`` (m³/s; default 0, the static yield pressure).

    ``options`` are passed on to `pressure_drop`.  At q = 0 this is the pressure the valve
    holds before fluid flows (see the module text for each model's value).

    Arguments as for `pressure_drop` (``annulus`` in m, ``z`` in m, ``h`` in A/m,
    ``viscosity`` in Pa·s).  With Yang's c the static value is 2.07/g·∫τy dz, with the
    exact Bingham solution 2/g·∫τy dz (docs/data_sources.md §4).

    >>> import math
    >>> gap = Annulus(gap=1e-3, mean_radius=0.1 / (2 * math.pi), length=0.05)
    >>> flat = YieldStress("table", table_h=(0.0, 1e6), table_tau=(20e3, 20e3))
    >>> z, h = [-0.02, 0.0, 0.02], [1e5, 1e5, 1e5]
    >>> round(blocking_pressure("bingham", gap, z, h, flat, 0.1))  # 2.07 · 800 Pa·m / 1 mm
    1656000
    >>> round(blocking_pressure("bingham", gap, z, h, flat, 0.1, c="exact"))  # 2 · 800 / 1 mm
    1600000
    """
    drop = pressure_drop(model, q, annulus, z, h, yield_stress, viscosity, **options)
    return float(drop.total)


def field_limit(
    model: str,
    annulus: Annulus,
    z: ArrayLike,
    h: ArrayLike,
    yield_stress: YieldStress,
    *,
    c: float | str | None = None,
    grobler: GroblerConstants = GROBLER,
    weights: ArrayLike | None = None,
) -> float:
    """Pa: the field-induced part of `pressure_drop` as Q → ∞.

    (c/g)∫τy dz with c = 3.07 for Yang's c, 3 for the exact Bingham solution, the fixed c
    otherwise (and Grobler's factor ½(2 − e^(−qγ̇)) → 1).

    Arguments as for `pressure_drop` (``annulus`` and ``z`` in m, ``h`` in A/m).  The
    high-flow limits of c are those of docs/data_sources.md §4 (Yang et al. 2002 and the
    exact parallel-plate solution) and of Grobler's model (thesis eq. 2.6).

    >>> import math
    >>> gap = Annulus(gap=1e-3, mean_radius=0.1 / (2 * math.pi), length=0.05)
    >>> flat = YieldStress("table", table_h=(0.0, 1e6), table_tau=(20e3, 20e3))
    >>> z, h = [-0.02, 0.0, 0.02], [1e5, 1e5, 1e5]
    >>> round(field_limit("bingham", gap, z, h, flat)), round(field_limit("grobler", gap, z, h, flat))
    (2456000, 1600000)
    """
    if model not in MODELS:
        raise ValueError(f"model: must be one of {', '.join(MODELS)} (got {model!r})")
    h_abs, wts = gap_profile(z, h, weights, annulus)
    integral = float(np.dot(wts, yield_stress(h_abs)))
    if model == "grobler":
        c_value = grobler.c if c is None else fixed_c(c)
    elif model == "shear_thinning":
        c_value = THESIS_C if c is None else fixed_c(c)
    elif c is None or c == "yang":
        c_value = YANG_C0 + 1.0
    elif c == "exact":
        c_value = EXACT_C_HIGH_FLOW
    else:
        c_value = fixed_c(c)
    return c_value / annulus.gap * integral


def field_saturation_flow(
    model: str,
    annulus: Annulus,
    z: ArrayLike,
    h: ArrayLike,
    yield_stress: YieldStress,
    viscosity: float | Viscosity | None = None,
    *,
    fraction: float = 0.95,
    **options: Any,
) -> float:
    """Flow (m³/s) above which the field-induced pressure drop has stopped growing.

    Definition: the smallest Q ≥ 0 at which the field part of `pressure_drop` reaches
    ``fraction`` (default 95 %) of its large-flow limit `field_limit` (for Yang's c, the Q
    where c = 0.95·3.07; for the exact Bingham solution where the effective c = 2.85; for
    Grobler's model where ½(2 − e^(−qγ̇)) = 0.95, i.e. γ̇ = ln(10)/q).  It is 0 when the
    field part already exceeds that at Q = 0 (a fixed c, the shear-thinning model, or no
    field).  All models' field parts grow monotonically with Q, so the crossing is unique;
    it is bracketed by decades of Q and refined with Brent's method to 1e-10 relative.
    ``options`` are passed on to `pressure_drop` (``c``, ``grobler``, ``weights`` ...).

    Arguments and units as for `pressure_drop`; returns Q in m³/s.

    >>> import math
    >>> gap = Annulus(gap=1e-3, mean_radius=0.1 / (2 * math.pi), length=0.05)
    >>> flat = YieldStress("table", table_h=(0.0, 1e6), table_tau=(20e3, 20e3))
    >>> z, h = [-0.02, 0.0, 0.02], [1e5, 1e5, 1e5]
    >>> field_saturation_flow("bingham", gap, z, h, flat, 0.1, c=2.0)  # a fixed c: no growth
    0.0
    >>> q = field_saturation_flow("grobler", gap, z, h, flat)
    >>> from mrvalve.hydraulics.annulus import wall_shear_rate
    >>> round(float(wall_shear_rate(q, gap)), 3)  # ½(2 − e^(−qγ̇)) = 0.95 at γ̇ = ln(10)/1e-3
    2302.585
    """
    fraction = require_finite(fraction, "fraction")
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction: must be in (0, 1) (got {fraction})")
    limit_options = {k: options[k] for k in ("c", "grobler", "weights") if k in options}
    target = fraction * field_limit(model, annulus, z, h, yield_stress, **limit_options)

    def excess(flow: float) -> float:
        drop = pressure_drop(model, flow, annulus, z, h, yield_stress, viscosity, **options)
        return float(drop.field) - target

    if excess(0.0) >= 0.0:
        return 0.0
    lo, hi = 0.0, annulus.width * annulus.gap**2 / 6.0  # start at the flow of γ̇ = 1/s
    for _ in range(40):
        if excess(hi) >= 0.0:
            return float(brentq(excess, lo, hi, rtol=1e-10, xtol=1e-300))
        lo, hi = hi, 10.0 * hi
    raise ValueError("fraction: the field part does not reach this fraction of its limit at any flow")
