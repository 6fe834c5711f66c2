"""The library of physical effects a valve model may be missing.

Each effect is a named, parametrised change of the config (config units, as
a user would write it), with a physical meaning, plausible bounds and the
kinds of measurement it can change. Where the physics admits several common
forms, each form is its own effect (its own id) of one *family*: shear
thinning (rational, power law with a plateau, Carreau, Cross, the thesis'
eq. 21), the field loss with flow (rational, rational with an exponent,
exponential) and chain formation (one or two time constants). `FAMILIES`
lists the forms of each family; reconciliation compares them by BIC. Reconciliation (reconcile.py) fits them
to data; the fitted config is an ordinary config that `solve`, `evaluate` and
`sweep` read.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..design.model import Design
from ..materials.library import MU0
from . import sensors
from .measured import CurrentStep, FieldCurve, FlowCurve, Measurement, PressureStep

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
Observe = Callable[[Measurement, np.ndarray, Mapping[str, float]], np.ndarray]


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
    family: str = ""  # the family of forms it belongs to ("": its own id)
    form: str = ""  # short label of its functional form within the family, for the report
    observe: Observe | None = None  # sensor-side: (measurement, prediction SI, values) → what the sensor reads
    costly: bool = False  # each prediction integrates a stiff ODE for long: fitted from one start, fewer steps

    @property
    def family_id(self) -> str:
        """The id of its family: `family`, or its own id."""
        return self.family or self.id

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


def _thinning_form(form: str, *names: str) -> Apply:
    def apply(raw, v, design):
        _section(raw, "fluid")["shear_thinning"] = {"form": form, **{n: v[n] for n in names}}
        return raw
    return apply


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


def _field_loss_exponent(raw, v, design):
    hydraulics = _section(raw, "hydraulics")
    hydraulics.update(field_loss_flow_lps=v["Q_c_lps"], field_loss_form="rational", field_loss_exponent=v["m"])
    return raw


def _field_loss_exponential(raw, v, design):
    hydraulics = _section(raw, "hydraulics")
    hydraulics.update(field_loss_flow_lps=v["Q_c_lps"], field_loss_form="exponential")
    hydraulics.pop("field_loss_exponent", None)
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


def _two_time_chains(raw, v, design):
    fluid = _section(raw, "fluid")
    _add(fluid, "chain_time_ms", v["tau_ms"])
    fluid["chain_slow_time_ms"] = v["tau_ms"] * v["slow_ratio"]
    fluid["chain_slow_fraction"] = v["slow_fraction"]
    return raw


def _no_slow_chain(design: Design) -> str | None:
    has = (design.raw.get("fluid") or {}).get("chain_slow_fraction")
    return "the config already has a slow chain lag" if has else None


# -- coils ------------------------------------------------------------------------------
def _coil_heating(raw, v, design):
    for coil in raw.get("coils", []):
        coil["temperature_C"] = float(coil.get("temperature_C", 20.0)) + v["dT_K"]
    return raw


def _coil_warming(raw, v, design):
    for coil in raw.get("coils", []):
        heating = coil.setdefault("heating", {})
        heating["rise_K"] = float(heating.get("rise_K", 0.0)) + v["rise_K"]
        heating["time_constant_s"] = v["tau_s"]
    return raw


def _unheated(design: Design) -> str | None:
    return "a coil already warms with a time constant in the config" if any(
        "heating" in coil for coil in design.raw.get("coils", [])) else None


def _source_resistance(raw, v, design):
    for coil in raw.get("coils", []):
        _add(coil.setdefault("supply", {}), "source_resistance", v["R_s_ohm"])
    return raw


# -- sensors (the reading, not the valve) ---------------------------------------------------
def _unchanged(raw, v, design):
    return raw


def _sensor_effects(kind: str, channel: str) -> tuple[Effect, ...]:
    """Dead time and first-order lag of one channel's sensor (family "<channel>_sensor")."""
    family = f"{channel}_sensor"
    return (
        Effect(f"{channel}_sensor_dead_time", f"the {channel} reading lags the valve by a dead time τd (sensor, "
               "filter, logger or a late trigger)", (Parameter("delay_ms", "ms", 0.01, 50.0, 1.0, log=True),),
               frozenset({kind}), _unchanged, family=family, form="dead time",
               observe=lambda m, y, v: sensors.dead_time(m, y, v["delay_ms"] * 1e-3)),
        Effect(f"{channel}_sensor_lag", f"the {channel} reading follows the valve through a first-order lag τs "
               "(sensor or filter bandwidth)", (Parameter("tau_ms", "ms", 0.01, 50.0, 1.0, log=True),),
               frozenset({kind}), _unchanged, family=family, form="first-order lag",
               observe=lambda m, y, v: sensors.lag(m, y, v["tau_ms"] * 1e-3)),
    )


def _calibration_effects() -> tuple[Effect, ...]:
    """Gain and offset errors of the rig's pressure, current and flow sensors: the reading, not the valve."""
    def g(initial: float = 1.0) -> Parameter:
        return Parameter("gain", "", 0.7, 1.4, initial, log=True)

    return (
        Effect("pressure_sensor_gain", "the pressure reading is g × the true ΔP (transducer or amplifier "
               "calibration): the off state and the field part scale together", (g(),), PRESSURES, _unchanged,
               observe=lambda m, y, v: sensors.gain(m, y, v["gain"])),
        Effect("current_sensor_gain", "the current reading is g × the true current (shunt or clamp calibration): "
               "the whole step scales, its timing does not", (g(),), frozenset({CURRENT_STEP}), _unchanged,
               form="gain", observe=lambda m, y, v: sensors.gain(m, y, v["gain"])),
        Effect("current_sensor_gain_offset", "the current reading is g × the true current + a zero offset",
               (g(), Parameter("offset_mA", "mA", -500.0, 500.0, 0.0)), frozenset({CURRENT_STEP}), _unchanged,
               family="current_sensor_gain", form="gain and offset",
               observe=lambda m, y, v: sensors.gain(m, y, v["gain"], v["offset_mA"] * 1e-3)),
        Effect("flow_meter_gain", "the flow meter reads g × the true flow, so each ΔP was set at flow/g; on the "
               "off state alone this looks like a viscosity error (ΔP ∝ ηQ), and the field part tells them apart",
               (g(),), frozenset({STATIC_FLOW}), _unchanged,
               observe=lambda m, y, v: sensors.flow_gain(m, y, v["gain"])),
    )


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
    """Every conductor but the windings scales with the steel's σ, so the effect switches off at its lower bound
    (an aluminium spacer at its library 35 MS/m would otherwise keep a shorted turn). A material whose
    conductivity is a `reconcile.free` parameter keeps its own."""
    response = _section(raw, "response")
    response["model"] = "transient"
    response["steel_conductivity_MS_m"] = v["sigma_MS_m"]
    steel = _steel_conductivity(design)
    if steel <= 0.0:
        return raw
    free = set((design.raw.get("reconcile") or {}).get("free") or {})
    materials = _section(raw, "materials")
    for name, sigma in _other_conductors(design).items():
        if f"materials.{name}.conductivity" in free:
            continue
        spec = materials.setdefault(name, {"like": name})
        spec["conductivity"] = sigma * v["sigma_MS_m"] * 1e6 / steel
    return raw


def _steel_conductivity(design: Design) -> float:
    """σ (S/m) of the design's first steel part: what the effect's steel σ is a multiple of."""
    for r in design.geometry.regions:
        m = design.materials[r.material]
        if m.kind == "steel":
            return float(m.conductivity)
    return 0.0


def _other_conductors(design: Design) -> dict[str, float]:
    """Conducting materials (S/m) of the non-steel, non-winding regions, by material name."""
    windings = {w.region for c in design.geometry.coils for w in c.windings}
    out = {}
    for r in design.geometry.regions:
        m = design.materials[r.material]
        if r.name not in windings and m.kind != "steel" and m.conductivity > 0:
            out[r.material] = float(m.conductivity)
    return out


def _lumped_response(design: Design) -> str | None:
    model = (design.raw.get("response") or {}).get("model", "lumped")
    return "the config already uses the eddy-current (transient) response" if model == "transient" else None


def _onset() -> Parameter:
    return Parameter("onset_per_s", "1/s", 1e3, 1e6, 3e4, log=True)


def _index(upper: float = 0.8, initial: float = 0.3) -> Parameter:
    return Parameter("index", "", 0.02, upper, initial)


_Q_C = Parameter("Q_c_lps", "L/s", 0.02, 20.0, 0.5, log=True)

_FAMILY_FORMS = (
    Effect("shear_thinning_power_law", "the plastic viscosity follows a power law above an onset shear rate, "
           "η = η0·min(1, (γ̇/γ̇c)^(−n)): Newtonian η0 below γ̇c",
           (_onset(), _index()), PRESSURES, _thinning_form("power_law", "onset_per_s", "index"),
           applies=_bingham_only, family="shear_thinning", form="power_law"),
    Effect("shear_thinning_carreau", "the plastic viscosity falls with shear rate as Carreau's law, "
           "η = η0 (1 + (γ̇/γ̇c)²)^(−n/2)",
           (_onset(), _index(0.9)), PRESSURES, _thinning_form("carreau", "onset_per_s", "index"),
           applies=_bingham_only, family="shear_thinning", form="carreau"),
    Effect("shear_thinning_cross", "the plastic viscosity falls with shear rate as Cross's law, "
           "η = η∞ + (η0 − η∞)/(1 + (γ̇/γ̇c)^m), η∞ = r·η0",
           (_onset(), Parameter("index", "", 0.1, 0.99, 0.6),
            Parameter("infinite_shear_ratio", "", 1e-3, 0.9, 0.1, log=True)),
           PRESSURES, _thinning_form("cross", "onset_per_s", "index", "infinite_shear_ratio"),
           applies=_bingham_only, family="shear_thinning", form="cross"),
    Effect("shear_thinning_thesis", "the plastic viscosity is the thesis' eq. 21 law with a fitted scale, "
           "η = C·(1.1e-4·γ̇)^(−0.3) (C in Pa·s)",
           (Parameter("scale", "Pa·s", 0.01, 2.0, 0.1, log=True),), PRESSURES, _thinning_form("thesis", "scale"),
           applies=_bingham_only, family="shear_thinning", form="thesis"),
    Effect("flow_field_loss_exponent", "the field-induced drop falls with flow, ΔP_f/(1 + (Q/Q_c)^m): "
           "chains broken by the flow, m shaping the fall",
           (_Q_C, Parameter("m", "", 0.3, 3.0, 1.0, log=True)), PRESSURES, _field_loss_exponent,
           applies=_no_field_loss, family="flow_field_loss", form="rational_exponent"),
    Effect("flow_field_loss_exponential", "the field-induced drop falls exponentially with flow, "
           "ΔP_f·exp(−Q/Q_c): chains broken by the flow",
           (_Q_C,), PRESSURES, _field_loss_exponential, applies=_no_field_loss, family="flow_field_loss",
           form="exponential"),
    Effect("chain_formation_two_time", "the fluid's chains form on two time scales: τy follows the field as "
           "1 − (1−a)e^(−t/τ) − a·e^(−t/τs) after a step, τs = ratio·τ",
           (Parameter("tau_ms", "ms", 0.05, 100.0, 2.0, log=True),
            Parameter("slow_ratio", "", 1.5, 300.0, 10.0, log=True),
            Parameter("slow_fraction", "", 0.02, 0.95, 0.3)),
           frozenset({PRESSURE_STEP}), _two_time_chains, applies=_no_slow_chain, family="chain_formation",
           form="two_time"),
)


EFFECTS: dict[str, Effect] = {e.id: e for e in (
    Effect("shear_thinning", "the plastic viscosity falls with shear rate: η = η0 (1 + γ̇/γ̇c)^(−n)",
           (Parameter("onset_per_s", "1/s", 1e3, 1e6, 3e4, log=True), Parameter("index", "", 0.02, 0.8, 0.3)),
           PRESSURES, _shear_thinning, applies=_bingham_only, form="rational"),
    Effect("minor_losses", "entrance, exit and bend losses K·ρv²/2 on top of the gap's viscous drop",
           (Parameter("K", "", 0.0, 40.0, 2.0),), PRESSURES, _minor_losses),
    Effect("yield_stress_scale", "the fluid is weaker or stronger than its τy(H) curve (saturation level × scale)",
           (Parameter("scale", "", 0.2, 3.0, 1.0, log=True),), PRESSURES, _yield_scale),
    Effect("flow_field_loss", "the field-induced drop falls with flow, ΔP_f/(1 + Q/Q_c): chains broken by the flow",
           (_Q_C,), PRESSURES, _field_loss, applies=_no_field_loss, form="rational"),
    Effect("core_saturation", "the steel saturates: B = μ0H + Js·(2/π)atan(…) where the model had a linear μr",
           (Parameter("J_sat_T", "T", 0.6, 2.4, 1.6),), frozenset({STATIC_FLOW, FIELD}) | STEPS,
           _core_saturation, magnetic=True, applies=_needs_linear_steel),
    Effect("eddy_currents", "induced currents in the solid steel: a fast initial current rise and a lagging field",
           (Parameter("sigma_MS_m", "MS/m", 0.2, 30.0, 3.0, log=True),), STEPS, _eddy_currents,
           applies=_lumped_response),
    Effect("coil_heating", "the coils run warmer than configured: R = R20·(1 + α(T − 20 °C)), α = 0.393 %/K",
           (Parameter("dT_K", "K", 0.0, 200.0, 20.0),), STEPS, _coil_heating, form="constant"),
    Effect("coil_heating_transient", "the coils warm during the step: R(t) follows T0 + ΔT·(1 − e^(−t/τ)), so the "
           "current sags after its rise", (Parameter("rise_K", "K", 0.0, 200.0, 20.0),
                                          Parameter("tau_s", "s", 0.02, 1000.0, 10.0, log=True)),
           STEPS, _coil_warming, applies=_unheated, family="coil_heating", form="thermal lag", costly=True),
    Effect("source_resistance", "the driver and leads add a series resistance to every coil's circuit",
           (Parameter("R_s_ohm", "Ω", 0.0, 30.0, 1.0),), STEPS, _source_resistance),
    Effect("fluid_compressibility", "the fluid upstream is compressible: C = V/β lags the pressure build-up",
           (Parameter("C_ml_per_bar", "mL/bar", 1e-4, 10.0, 0.02, log=True),), frozenset({PRESSURE_STEP}),
           _compressibility),
    Effect("chain_formation", "the fluid's chains need time to form: τy lags the field with time constant τ",
           (Parameter("tau_ms", "ms", 0.05, 100.0, 2.0, log=True),), frozenset({PRESSURE_STEP}), _chain_formation,
           form="first_order"),
    Effect("friction_offset", "a constant offset on every pressure reading (sensor zero, seal friction)",
           (Parameter("dp0_bar", "bar", -20.0, 20.0, 0.0),), PRESSURES, _offset),
    *_FAMILY_FORMS,
    *_sensor_effects(CURRENT_STEP, "current"),
    *_sensor_effects(PRESSURE_STEP, "pressure"),
    *_calibration_effects(),
)}
"""Every effect by id; the first form of each family is the one of the original library."""

def sensor_readings(effects: Mapping[str, Mapping[str, float]], measurements: Sequence[Measurement],
                    predictions: Mapping[int, np.ndarray]) -> dict[int, np.ndarray]:
    """`predictions` (SI, by measurement index) as the rig's sensors read them: the sensor-side effects among
    `effects` (id → parameter values) applied to the measurements of the kinds they touch."""
    out = dict(predictions)
    for effect_id, values in effects.items():
        e = EFFECTS[effect_id]
        if e.observe is None:
            continue
        for k in out:
            if measurements[k].kind in e.touches:
                out[k] = e.observe(measurements[k], out[k], values)
    return out


FAMILIES: dict[str, tuple[str, ...]] = {
    family: tuple(e.id for e in EFFECTS.values() if e.family_id == family)
    for family in dict.fromkeys(e.family_id for e in EFFECTS.values())
}
"""Family id → the ids of its forms, in library order (a one-form effect is its own family)."""

