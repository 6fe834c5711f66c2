"""The library of physical effects a valve model may be missing.

Each effect is a named, parametrised change of the config (config units, as
a user would write it), with a physical meaning, plausible bounds and the
kinds of measurement it can change. Reconciliation (reconcile.py) fits them
to data; the fitted config is an ordinary config that `solve`, `evaluate` and
`sweep` read.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..materials import MU0
from .measured import CurrentStep, FieldCurve, FlowCurve, PressureStep

STATIC_FLOW = FlowCurve.kind
CURRENT_STEP = CurrentStep.kind
FIELD = FieldCurve.kind
PRESSURE_STEP = PressureStep.kind
STEPS = frozenset({CURRENT_STEP, PRESSURE_STEP})
PRESSURES = frozenset({STATIC_FLOW, PRESSURE_STEP})


@dataclass(frozen=True)
class Parameter:
    """One fitted number: config units, bounds, and whether it is fitted in log space."""

    name: str
    unit: str
    lower: float
    upper: float
    initial: float
    log: bool = False

    def to_fit(self, value: float) -> float:
        """`value` (config units) in fitting space: its log when `log`."""
        return math.log(value) if self.log else value

    def from_fit(self, u: float) -> float:
        """The config-unit value of fitting-space `u`."""
        return float(math.exp(u) if self.log else u)

    @property
    def fit_bounds(self) -> tuple[float, float]:
        """(lower, upper) in fitting space."""
        return self.to_fit(self.lower), self.to_fit(self.upper)


Apply = Callable[[dict, Mapping[str, float], Design], dict]


@dataclass(frozen=True)
class Effect:
    """A missing physical effect: its parameters and how it changes a config."""

    id: str
    meaning: str
    parameters: tuple[Parameter, ...]
    touches: frozenset[str]  # measurement kinds it changes
    apply: Apply  # (raw config, parameter values, base design) → new raw config
    magnetic: bool = False  # changes the field solution (new lookup tables)
    applies: Callable[[Design], str | None] = lambda design: None  # why it cannot apply, or None

    def configured(self, raw: dict, values: Mapping[str, float], design: Design) -> dict:
        """A copy of `raw` with this effect switched on at `values`."""
        return self.apply(copy.deepcopy(raw), values, design)


def _section(raw: dict, *path: str) -> dict:
    node = raw
    for key in path:
        node = node.setdefault(key, {})
    return node


def _add(section: dict, key: str, value: float) -> None:
    section[key] = float(section.get(key) or 0.0) + float(value)


# -- hydraulics --------------------------------------------------------------------------
def _shear_thinning(raw, v, design):
    _section(raw, "fluid")["shear_thinning"] = {"onset_per_s": v["onset_per_s"], "index": v["index"]}
    return raw


def _bingham_only(design: Design) -> str | None:
    model = (design.raw.get("hydraulics") or {}).get("model", "bingham")
    if model != "bingham":
        return f"hydraulics model {model} carries its own viscosity law"
    if (design.raw.get("fluid") or {}).get("shear_thinning"):
        return "the fluid already shear-thins in the config"
    return None


def _minor_losses(raw, v, design):
    _add(_section(raw, "hydraulics"), "minor_loss_k", v["K"])
    return raw


def _yield_scale(raw, v, design):
    ys = _section(raw, "fluid", "yield_stress")
    if "saturate_at" in ys:
        ys["saturate_at"] = float(ys["saturate_at"]) * v["scale"]
    else:
        ys["scale"] = float(ys.get("scale", 1.0)) * v["scale"]
    return raw


def _field_loss(raw, v, design):
    _section(raw, "hydraulics")["field_loss_flow_lps"] = v["Q_c_lps"]
    return raw


def _no_field_loss(design: Design) -> str | None:
    has = (design.raw.get("hydraulics") or {}).get("field_loss_flow_lps")
    return "the config already has a field loss with flow" if has else None


def _offset(raw, v, design):
    _add(_section(raw, "hydraulics"), "offset_bar", v["dp0_bar"])
    return raw


def _compressibility(raw, v, design):
    _add(_section(raw, "hydraulics"), "compliance_ml_per_bar", v["C_ml_per_bar"])
    return raw


def _chain_formation(raw, v, design):
    _add(_section(raw, "fluid"), "chain_time_ms", v["tau_ms"])
    return raw


# -- coils ------------------------------------------------------------------------------
def _coil_heating(raw, v, design):
    for coil in raw.get("coils", []):
        coil["temperature_C"] = float(coil.get("temperature_C", 20.0)) + v["dT_K"]
    return raw


def _source_resistance(raw, v, design):
    for coil in raw.get("coils", []):
        _add(coil.setdefault("supply", {}), "source_resistance", v["R_s_ohm"])
    return raw


# -- magnetics --------------------------------------------------------------------------
def _linear_steels(design: Design) -> list[str]:
    names = {r.material for r in design.geometry.regions}
    return sorted(n for n in names if design.materials[n].kind == "steel" and design.materials[n].is_linear)


def _needs_linear_steel(design: Design) -> str | None:
    return None if _linear_steels(design) else "every steel part already has a saturating B–H curve"


def saturating_bh(mu_r: float, j_sat: float, points: int = 60) -> list[list[float]]:
    """B–H points (A/m, T) of B = μ0H + Js·(2/π)·atan(π·μ0(μr − 1)H/(2Js)).

    The initial slope is the linear material's μ0μr; the polarisation
    saturates at `j_sat` (T), so B tends to Js + μ0H.
    """
    a = math.pi * MU0 * (mu_r - 1.0) / (2.0 * j_sat)
    h = np.concatenate([[0.0], np.geomspace(1e-2 / a, 2e6, points - 1)])
    b = MU0 * h + j_sat * (2.0 / math.pi) * np.arctan(a * h)
    return [[float(x), float(y)] for x, y in zip(h, b, strict=True)]


def _core_saturation(raw, v, design):
    materials = _section(raw, "materials")
    for name in _linear_steels(design):
        spec = dict(materials.get(name) or {"like": name})
        spec.pop("mu_r", None)
        spec["bh"] = saturating_bh(design.materials[name].mu_r, v["J_sat_T"])
        materials[name] = spec
    return raw


def _eddy_currents(raw, v, design):
    response = _section(raw, "response")
    response["model"] = "transient"
    response["steel_conductivity_MS_m"] = v["sigma_MS_m"]
    return raw


def _lumped_response(design: Design) -> str | None:
    model = (design.raw.get("response") or {}).get("model", "lumped")
    return "the config already uses the eddy-current (transient) response" if model == "transient" else None


EFFECTS: dict[str, Effect] = {e.id: e for e in (
    Effect("shear_thinning", "the plastic viscosity falls with shear rate: η = η0 (1 + γ̇/γ̇c)^(−n)",
           (Parameter("onset_per_s", "1/s", 1e3, 1e6, 3e4, log=True), Parameter("index", "", 0.02, 0.8, 0.3)),
           PRESSURES, _shear_thinning, applies=_bingham_only),
    Effect("minor_losses", "entrance, exit and bend losses K·ρv²/2 on top of the gap's viscous drop",
           (Parameter("K", "", 0.0, 40.0, 2.0),), PRESSURES, _minor_losses),
    Effect("yield_stress_scale", "the fluid is weaker or stronger than its τy(H) curve (saturation level × scale)",
           (Parameter("scale", "", 0.2, 3.0, 1.0, log=True),), PRESSURES, _yield_scale),
    Effect("flow_field_loss", "the field-induced drop falls with flow, ΔP_f/(1 + Q/Q_c): chains broken by the flow",
           (Parameter("Q_c_lps", "L/s", 0.02, 20.0, 0.5, log=True),), PRESSURES, _field_loss,
           applies=_no_field_loss),
    Effect("core_saturation", "the steel saturates: B = μ0H + Js·(2/π)atan(…) where the model had a linear μr",
           (Parameter("J_sat_T", "T", 0.6, 2.4, 1.6),), frozenset({STATIC_FLOW, FIELD}) | STEPS,
           _core_saturation, magnetic=True, applies=_needs_linear_steel),
    Effect("eddy_currents", "induced currents in the solid steel: a fast initial current rise and a lagging field",
           (Parameter("sigma_MS_m", "MS/m", 0.2, 30.0, 3.0, log=True),), STEPS, _eddy_currents,
           applies=_lumped_response),
    Effect("coil_heating", "the coils run warmer than configured: R = R20·(1 + α(T − 20 °C)), α = 0.393 %/K",
           (Parameter("dT_K", "K", 0.0, 200.0, 20.0),), STEPS, _coil_heating),
    Effect("source_resistance", "the driver and leads add a series resistance to every coil's circuit",
           (Parameter("R_s_ohm", "Ω", 0.0, 30.0, 1.0),), STEPS, _source_resistance),
    Effect("fluid_compressibility", "the fluid upstream is compressible: C = V/β lags the pressure build-up",
           (Parameter("C_ml_per_bar", "mL/bar", 1e-4, 10.0, 0.02, log=True),), frozenset({PRESSURE_STEP}),
           _compressibility),
    Effect("chain_formation", "the fluid's chains need time to form: τy lags the field with time constant τ",
           (Parameter("tau_ms", "ms", 0.05, 100.0, 2.0, log=True),), frozenset({PRESSURE_STEP}), _chain_formation),
    Effect("friction_offset", "a constant offset on every pressure reading (sensor zero, seal friction)",
           (Parameter("dp0_bar", "bar", -20.0, 20.0, 0.0),), PRESSURES, _offset),
)}

