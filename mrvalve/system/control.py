"""Semi-active control of the strut's damping coils: skyhook (thesis eqs. 22–23) with its lags.

Skyhook asks for the damper force c_sky·ż_s when ż_s·(ż_s − ż_us) > 0, else the minimum
(Karnopp's semi-active clipping). The force becomes a damping-coil current by inverting the
valve's yield pressure: ΔP = F/A_p → I with ΔP_yield(I) = ΔP on each path's valve (at its
blocking level), clipped to the base setting's current … the coil's supply current. The
command then passes a first-order control delay (`delay`, s) and the valve's own switching
lag (`lag`, s): a first-order lag whose time constant is the evaluator's 63 % time of the
field-induced ΔP after a supply step on the damping coil (`valve_lag`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..design.model import Design
from ..evaluation.gap import gap_annulus
from ..evaluation.spec import EvalSpec
from ..evaluation.stepmodel import StepModel, step_model
from ..hydraulics.annulus import Annulus
from ..tables.table import Table
from .settings import Setting


@dataclass(frozen=True)
class Skyhook:
    """Skyhook on the damping coils of both paths; the blocking coils stay as in `base`."""

    gain: float  # N·s/m, c_sky
    base: Setting  # blocking currents, and the minimum damping currents
    delay: float = 0.0  # s, first-order control delay
    lag: float = 0.0  # s, the valve's switching lag (first order)
    max_current: float = math.inf  # A, the damping coil's supply current


def skyhook_force(gain: float, v_s: float, v_us: float) -> float:
    """N: the semi-active skyhook demand, c_sky·ż_s when ż_s·(ż_s − ż_us) > 0, else 0 (the minimum)."""
    return gain * v_s if v_s * (v_s - v_us) > 0.0 else 0.0


def lag_factor(dt: float, tau: float) -> float:
    """The exact one-step gain 1 − e^(−dt/τ) of a first-order lag (1 without lag)."""
    return 1.0 if tau <= 0.0 else -math.expm1(-dt / tau)


def valve_lag(design: Design, table: Table, coil: str, spec: EvalSpec, model: StepModel | None = None,
              annulus: Annulus | None = None) -> float:
    """s: 63 % time of the field-induced ΔP after a supply step on `coil` alone, as `mrvalve evaluate` reports it.

    `model` (default: the spec's ``response``) says how: lumped integrates the table's λ(i), transient runs
    the eddy-current solver. `annulus` (m) defaults to the spec's gap.
    """
    model = step_model(spec.response) if model is None else model
    annulus = gap_annulus(design, spec.hydraulics.extra_length) if annulus is None else annulus
    return model.pressure_lag(design, table, spec, annulus, design.geometry.probes[0].name, coil)
