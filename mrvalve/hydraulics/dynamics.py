"""How the pressure drop follows the field after a switch, at constant flow.

The quasi-static field-induced drop ΔP_f(t) is what the valve would show if
the fluid and the hydraulics kept up with the field at every instant. Two
lags sit between it and a pressure gauge (both off by default):

* chain formation — the particle chains of the fluid need time to form and
  break: the field-induced stress follows its static value with a
  first-order lag τ_f (a fluid property, a few ms for carbonyl-iron fluids), or with two
  (`chain_lag`): a fast τ_f and a slow τ_s carrying the fraction a, so a step gives
  1 − (1 − a)e^(−t/τ_f) − a·e^(−t/τ_s);
* compliance — the pump pushes a constant flow Q into a volume V of fluid
  with bulk modulus β upstream of the valve, C = V/β, so
  C·dP/dt = Q − Q_valve(P). Linearised about the quasi-static drop P_s(t),
  Q_valve ≈ Q + (P − P_s)/(∂ΔP/∂Q), which gives a first-order lag with the
  state-dependent time constant τ_c(t) = C·∂ΔP/∂Q(t): slow where the valve's
  ΔP–Q curve is steep (a strong field with Yang's c).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def first_order_lag(t: ArrayLike, target: ArrayLike, tau: ArrayLike | float) -> np.ndarray:
    """y with τ·dy/dt = u − y, y(t0) = u(t0), for u piecewise linear between the samples.

    `t` in s (increasing), `target` u and the result in any unit, `tau` in s
    (a number or one value per sample; each interval uses the mean of its
    ends). Exact for piecewise-linear u and piecewise-constant τ; τ = 0 gives u.
    """
    t = np.asarray(t, dtype=float)
    u = np.asarray(target, dtype=float)
    taus = np.broadcast_to(np.asarray(tau, dtype=float), t.shape)
    y = np.empty_like(u)
    y[0] = u[0]
    for k in range(len(t) - 1):
        h = t[k + 1] - t[k]
        tk = 0.5 * (taus[k] + taus[k + 1])
        if tk <= 0.0 or h <= 0.0:
            y[k + 1] = u[k + 1]
            continue
        slope = (u[k + 1] - u[k]) / h
        decay = np.exp(-h / tk)
        y[k + 1] = u[k + 1] - slope * tk + (y[k] - u[k] + slope * tk) * decay
    return y


def chain_lag(t: ArrayLike, target: ArrayLike, fast: float, slow: float = 0.0,
              slow_fraction: float = 0.0) -> np.ndarray:
    """(1 − a)·lag(u, τ_f) + a·lag(u, τ_s): `target` u through two parallel first-order lags.

    `t` in s; `fast` τ_f and `slow` τ_s in s (0: no lag); `slow_fraction` a in [0, 1].
    Exact for piecewise-linear u (each `first_order_lag` is); a = 0 is the single lag τ_f.
    """
    if not 0.0 <= slow_fraction <= 1.0:
        raise ValueError(f"slow_fraction: must be in [0, 1] (got {slow_fraction})")
    fast_part = first_order_lag(t, target, fast)
    if slow_fraction == 0.0:
        return fast_part
    return (1.0 - slow_fraction) * fast_part + slow_fraction * first_order_lag(t, target, slow)


def pressure_build_up(
    t: ArrayLike,
    field_dp: ArrayLike,
    slope: ArrayLike | float,
    chain_time: float = 0.0,
    compliance: float = 0.0,
    chain_slow_time: float = 0.0,
    chain_slow_fraction: float = 0.0,
) -> np.ndarray:
    """Field-induced ΔP (Pa) a gauge sees after the switch, from the quasi-static one `field_dp` (Pa).

    `t` in s; `slope` ∂ΔP/∂Q of the whole valve at the flow (Pa·s/m³, per
    sample or one value); `chain_time` τ_f in s, with the slow chain lag `chain_slow_time`
    τ_s (s) of fraction `chain_slow_fraction` (`chain_lag`); `compliance` C = V/β in m³/Pa.
    The viscous part is constant at constant flow, so lagging the total is
    lagging the field part.
    """
    if chain_time > 0.0 or chain_slow_fraction > 0.0:
        chained = chain_lag(t, field_dp, chain_time, chain_slow_time, chain_slow_fraction)
    else:
        chained = np.asarray(field_dp, dtype=float)
    if compliance <= 0.0:
        return chained
    return first_order_lag(t, chained, compliance * np.asarray(slope, dtype=float))
