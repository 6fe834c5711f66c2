"""The library of physical effects a valve model may be missing.

Each effect is a named, parametrised change of the valve, with a physical meaning, plausible bounds and the
kinds of measurement it can change. Where the physics admits several common
forms, each form is its own effect (its own id) of one *family*: shear
thinning (rational, power law with a plateau, Carreau, Cross, the thesis'
eq. 21), the field loss with flow (rational, rational with an exponent,
exponential) and chain formation (one or two time constants). `FAMILIES`
lists the forms of each family; reconciliation compares them by BIC. Reconciliation (fit.py) fits them
to data.

An effect acts twice. On the built valve (`Valve`: design and evaluator spec, SI)
its `change` returns a new valve by `dataclasses.replace` (fluid, hydraulics,
response, coil circuits, material conductivities), so a prediction never runs
the design parser; only effects that change what the parser builds (steel B–H
curves, coil temperatures: `rebuild`) edit the config and build it again
(`valve_of`). On the config (config units, as a user would write it) its
`apply` writes it for the reconciled config file (`config_of`): an ordinary
config that `solve`, `evaluate` and `sweep` read.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..base.units import BAR, LPS, MS
from ..design.model import Design
from ..hydraulics.rheology import Viscosity
from ..io.keypath import set_key
from ..materials.library import MU0
from . import sensors
from .forward import SATURATE_KEY, TRANSIENT, Valve, build, is_transient, with_transient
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


STEEL_CONDUCTIVITY_KEY = "steel_conductivity_MS_m"  # response: σ of every steel part (MS/m)
MINOR_LOSS_KEY = "minor_loss_k"  # hydraulics: K of the minor losses
FREE_KEY = "free"  # reconcile: key path → [lower, upper] of the fitted baseline numbers


@dataclass(frozen=True)
class Base:
    """The valve reconcile starts from: its design, its config without the `reconcile` section (mm), that config
    built, and the key paths the config marks free (`reconcile.free`)."""

    design: Design
    raw: dict
    valve: Valve
    free: frozenset[str]


def base_of(design: Design) -> Base:
    """The `Base` of `design` (its config parsed once more, without the reconcile section)."""
    raw = copy.deepcopy(design.raw)
    free = frozenset((raw.pop("reconcile", None) or {}).get(FREE_KEY) or {})
    return Base(design, raw, build(raw, design.source), free)


Apply = Callable[[dict, Mapping[str, float], Base], dict]
Change = Callable[[Valve, Mapping[str, float], Base], Valve]
Observe = Callable[[Measurement, np.ndarray, Mapping[str, float]], np.ndarray]


@dataclass(frozen=True)
class Effect:
    """A missing physical effect: its parameters and how it changes a config."""

    id: str
    meaning: str
    parameters: tuple[Parameter, ...]
    touches: frozenset[str]  # measurement kinds it changes
    apply: Apply  # (raw config, parameter values, base) → new raw config: the reconciled config's keys
    magnetic: bool = False  # changes the field solution (new lookup tables)
    applies: Callable[[Valve], str | None] = lambda valve: None  # why it cannot apply to the base valve, or None
    family: str = ""  # the family of forms it belongs to ("": its own id)
    form: str = ""  # short label of its functional form within the family, for the report
    observe: Observe | None = None  # sensor-side: (measurement, prediction SI, values) → what the sensor reads
    costly: bool = False  # each prediction integrates a stiff ODE for long: fitted from one start, fewer steps
    change: Change | None = None  # (valve, parameter values, base) → new valve; None: `rebuild` or sensor-side

    @property
    def family_id(self) -> str:
        """The id of its family: `family`, or its own id."""
        return self.family or self.id

    @property
    def rebuild(self) -> bool:
        """Whether it changes what the design parser builds (the config is edited and built again)."""
        return self.change is None and self.observe is None

    def at(self, u: float) -> dict[str, float]:
        """Every parameter at the fraction `u` of its fitting range (config units): 0.5, the middle."""
        return {f"{self.id}.{p.name}": p.from_fit(p.fit_bounds[0] + u * (p.fit_bounds[1] - p.fit_bounds[0]))
                for p in self.parameters}

    def configured(self, raw: dict, values: Mapping[str, float], base: Base) -> dict:
        """A copy of `raw` (config units) with this effect switched on at `values`, on the valve `base`."""
        return self.apply(copy.deepcopy(raw), values, base)


def _fluid(valve: Valve, **fields) -> Valve:
    spec = valve.spec
    return replace(valve, spec=replace(spec, fluid=replace(spec.fluid, **fields)))


def _hydraulics(valve: Valve, **fields) -> Valve:
    spec = valve.spec
    return replace(valve, spec=replace(spec, hydraulics=replace(spec.hydraulics, **fields)))


def _section(raw: dict, *path: str) -> dict:
    node = raw
    for key in path:
        node = node.setdefault(key, {})
    return node


def _add(section: dict, key: str, value: float) -> None:
    section[key] = float(section.get(key) or 0.0) + float(value)


# -- hydraulics --------------------------------------------------------------------------
def _shear_thinning(raw, v, base):
    _section(raw, "fluid")["shear_thinning"] = {"onset_per_s": v["onset_per_s"], "index": v["index"]}
    return raw


def _thinning_form(form: str, *names: str) -> Apply:
    def apply(raw, v, base):
        _section(raw, "fluid")["shear_thinning"] = {"form": form, **{n: v[n] for n in names}}
        return raw
    return apply


_THINNING = {"rational": Viscosity.thinning, "power_law": Viscosity.plateau, "carreau": Viscosity.carreau}


def _thinning_change(form: str) -> Change:
    """The fluid's η(γ̇) law of `form` (as evaluation.spec builds it from the config), η0 the fluid's."""
    def change(valve, v, base):
        eta = valve.spec.fluid.viscosity
        if form == "thesis":
            law = Viscosity.eq21(v["scale"])
        elif form == "cross":
            law = Viscosity.cross(eta, v["onset_per_s"], v["index"], eta_inf=v["infinite_shear_ratio"] * eta)
        else:
            law = _THINNING[form](eta, v["onset_per_s"], v["index"])
        return _fluid(valve, thinning=law)
    return change


def _yield_scale_change(valve, v, base):
    """τy × scale: the saturation level when the config scales the curve to one, else the curve's scale."""
    ys = valve.spec.fluid.yield_stress
    if valve.saturate_at is not None:
        sat = valve.saturate_at * v["scale"]
        return replace(_fluid(valve, yield_stress=replace(ys, scale=valve.yield_scale).scaled_to_saturate_at(sat)),
                       saturate_at=sat)
    scale = ys.scale * v["scale"]
    return replace(_fluid(valve, yield_stress=replace(ys, scale=scale)), yield_scale=scale)


def _field_loss_change(form: str | None) -> Change:
    """Q_c (L/s) of the field loss with flow; `form` (None: the config's) with exponent m (rational) or 1."""
    def change(valve, v, base):
        q_c = v["Q_c_lps"] * LPS
        if form is None:
            return _hydraulics(valve, field_loss_flow=q_c)
        return _hydraulics(valve, field_loss_flow=q_c, field_loss_form=form, field_loss_exponent=v.get("m", 1.0))
    return change


def _minor_loss_change(valve, v, base):
    return _hydraulics(valve, minor_loss_k=valve.spec.hydraulics.minor_loss_k + v["K"])


def _offset_change(valve, v, base):
    return _hydraulics(valve, offset=valve.spec.hydraulics.offset + v["dp0_bar"] * BAR)


def _compliance_change(valve, v, base):
    return _hydraulics(valve, compliance=valve.spec.hydraulics.compliance + v["C_ml_per_bar"] * 1e-6 / BAR)


def _chain_change(valve, v, base):
    return _fluid(valve, chain_time=valve.spec.fluid.chain_time + v["tau_ms"] * MS)


def _two_time_change(valve, v, base):
    fluid = valve.spec.fluid
    return _fluid(valve, chain_time=fluid.chain_time + v["tau_ms"] * MS,
                  chain_slow_time=v["tau_ms"] * v["slow_ratio"] * MS, chain_slow_fraction=v["slow_fraction"])


def _circuit_change(valve, v, base):
    """Every coil's series source resistance + R_s (Ω)."""
    design = valve.design
    coils = tuple(replace(c, source_resistance=c.source_resistance + v["R_s_ohm"]) for c in design.geometry.coils)
    return replace(valve, design=replace(design, geometry=replace(design.geometry, coils=coils)))


def _eddy_change(valve, v, base):
    """The eddy-current response at steel σ (MS/m), the other conductors scaled with it (see `_eddy_currents`)."""
    sigma = v["sigma_MS_m"]
    valve = replace(valve, spec=with_transient(valve.spec, sigma * 1e6))
    steel = _steel_conductivity(base.design)
    if steel <= 0.0:
        return valve
    materials = dict(valve.design.materials)
    for name, s in _other_conductors(base.design).items():
        if f"materials.{name}.conductivity" not in base.free:
            materials[name] = replace(materials[name], conductivity=s * sigma * 1e6 / steel)
    return replace(valve, design=replace(valve.design, materials=materials))


def _bingham_only(valve: Valve) -> str | None:
    model = valve.spec.hydraulics.model
    if model != "bingham":
        return f"hydraulics model {model} carries its own viscosity law"
    if valve.spec.fluid.thinning is not None:
        return "the fluid already shear-thins in the config"
    return None


def _minor_losses(raw, v, base):
    _add(_section(raw, "hydraulics"), MINOR_LOSS_KEY, v["K"])
    return raw


def _yield_scale(raw, v, base):
    ys = _section(raw, "fluid", "yield_stress")
    if SATURATE_KEY in ys:
        ys[SATURATE_KEY] = float(ys[SATURATE_KEY]) * v["scale"]
    else:
        ys["scale"] = float(ys.get("scale", 1.0)) * v["scale"]
    return raw


def _field_loss(raw, v, base):
    _section(raw, "hydraulics")["field_loss_flow_lps"] = v["Q_c_lps"]
    return raw


def _field_loss_exponent(raw, v, base):
    hydraulics = _section(raw, "hydraulics")
    hydraulics.update(field_loss_flow_lps=v["Q_c_lps"], field_loss_form="rational", field_loss_exponent=v["m"])
    return raw


def _field_loss_exponential(raw, v, base):
    hydraulics = _section(raw, "hydraulics")
    hydraulics.update(field_loss_flow_lps=v["Q_c_lps"], field_loss_form="exponential")
    hydraulics.pop("field_loss_exponent", None)
    return raw


def _no_field_loss(valve: Valve) -> str | None:
    has = valve.spec.hydraulics.field_loss_flow is not None
    return "the config already has a field loss with flow" if has else None


def _offset(raw, v, base):
    _add(_section(raw, "hydraulics"), "offset_bar", v["dp0_bar"])
    return raw


def _compressibility(raw, v, base):
    _add(_section(raw, "hydraulics"), "compliance_ml_per_bar", v["C_ml_per_bar"])
    return raw


def _chain_formation(raw, v, base):
    _add(_section(raw, "fluid"), "chain_time_ms", v["tau_ms"])
    return raw


def _two_time_chains(raw, v, base):
    fluid = _section(raw, "fluid")
    _add(fluid, "chain_time_ms", v["tau_ms"])
    fluid["chain_slow_time_ms"] = v["tau_ms"] * v["slow_ratio"]
    fluid["chain_slow_fraction"] = v["slow_fraction"]
    return raw


def _no_slow_chain(valve: Valve) -> str | None:
    has = valve.spec.fluid.chain_slow_fraction != 0.0
    return "the config already has a slow chain lag" if has else None


# -- coils ------------------------------------------------------------------------------
def _coil_heating(raw, v, base):
    for coil in raw.get("coils", []):
        coil["temperature_C"] = float(coil.get("temperature_C", 20.0)) + v["dT_K"]
    return raw


def _coil_warming(raw, v, base):
    for coil in raw.get("coils", []):
        heating = coil.setdefault("heating", {})
        heating["rise_K"] = float(heating.get("rise_K", 0.0)) + v["rise_K"]
        heating["time_constant_s"] = v["tau_s"]
    return raw


def _unheated(valve: Valve) -> str | None:
    return "a coil already warms with a time constant in the config" if any(
        c.heating is not None for c in valve.design.geometry.coils) else None


def _source_resistance(raw, v, base):
    for coil in raw.get("coils", []):
        _add(coil.setdefault("supply", {}), "source_resistance", v["R_s_ohm"])
    return raw


# -- sensors (the reading, not the valve) ---------------------------------------------------
def _unchanged(raw, v, base):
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
        return Parameter("gain", "", 0.8, 1.25, initial, log=True)  # a calibrated rig: a few %; 25 % is a fault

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


def _needs_linear_steel(valve: Valve) -> str | None:
    return None if _linear_steels(valve.design) else "every steel part already has a saturating B–H curve"


def saturating_bh(mu_r: float, j_sat: float, points: int = 60) -> list[list[float]]:
    """B–H points (A/m, T) of B = μ0H + Js·(2/π)·atan(π·μ0(μr − 1)H/(2Js)).

    The initial slope is the linear material's μ0μr; the polarisation
    saturates at `j_sat` (T), so B tends to Js + μ0H.
    """
    a = math.pi * MU0 * (mu_r - 1.0) / (2.0 * j_sat)
    h = np.concatenate([[0.0], np.geomspace(1e-2 / a, 2e6, points - 1)])
    b = MU0 * h + j_sat * (2.0 / math.pi) * np.arctan(a * h)
    return [[float(x), float(y)] for x, y in zip(h, b, strict=True)]


def _core_saturation(raw, v, base):
    materials = _section(raw, "materials")
    for name in _linear_steels(base.design):
        spec = dict(materials.get(name) or {"like": name})
        spec.pop("mu_r", None)
        spec["bh"] = saturating_bh(base.design.materials[name].mu_r, v["J_sat_T"])
        materials[name] = spec
    return raw


def _eddy_currents(raw, v, base):
    """Every conductor but the windings scales with the steel's σ, so the effect switches off at its lower bound
    (an aluminium spacer at its library 35 MS/m would otherwise keep a shorted turn). A material whose
    conductivity is a `reconcile.free` parameter keeps its own."""
    response = _section(raw, "response")
    response["model"] = TRANSIENT
    response[STEEL_CONDUCTIVITY_KEY] = v["sigma_MS_m"]
    steel = _steel_conductivity(base.design)
    if steel <= 0.0:
        return raw
    materials = _section(raw, "materials")
    for name, sigma in _other_conductors(base.design).items():
        if f"materials.{name}.conductivity" in base.free:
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


def _lumped_response(valve: Valve) -> str | None:
    transient = is_transient(valve.spec)
    return "the config already uses the eddy-current (transient) response" if transient else None


def _onset() -> Parameter:
    return Parameter("onset_per_s", "1/s", 1e3, 1e6, 3e4, log=True)


def _index(upper: float = 0.8, initial: float = 0.3) -> Parameter:
    return Parameter("index", "", 0.02, upper, initial)


_Q_C = Parameter("Q_c_lps", "L/s", 0.02, 20.0, 0.5, log=True)

_FAMILY_FORMS = (
    Effect("shear_thinning_power_law", "the plastic viscosity follows a power law above an onset shear rate, "
           "η = η0·min(1, (γ̇/γ̇c)^(−n)): Newtonian η0 below γ̇c",
           (_onset(), _index()), PRESSURES, _thinning_form("power_law", "onset_per_s", "index"),
           change=_thinning_change("power_law"), applies=_bingham_only, family="shear_thinning", form="power_law"),
    Effect("shear_thinning_carreau", "the plastic viscosity falls with shear rate as Carreau's law, "
           "η = η0 (1 + (γ̇/γ̇c)²)^(−n/2)",
           (_onset(), _index(0.9)), PRESSURES, _thinning_form("carreau", "onset_per_s", "index"),
           change=_thinning_change("carreau"), applies=_bingham_only, family="shear_thinning", form="carreau"),
    Effect("shear_thinning_cross", "the plastic viscosity falls with shear rate as Cross's law, "
           "η = η∞ + (η0 − η∞)/(1 + (γ̇/γ̇c)^m), η∞ = r·η0",
           (_onset(), Parameter("index", "", 0.1, 0.99, 0.6),
            Parameter("infinite_shear_ratio", "", 1e-3, 0.9, 0.1, log=True)),
           PRESSURES, _thinning_form("cross", "onset_per_s", "index", "infinite_shear_ratio"),
           change=_thinning_change("cross"), applies=_bingham_only, family="shear_thinning", form="cross"),
    Effect("shear_thinning_thesis", "the plastic viscosity is the thesis' eq. 21 law with a fitted scale, "
           "η = C·(1.1e-4·γ̇)^(−0.3) (C in Pa·s)",
           (Parameter("scale", "Pa·s", 0.01, 2.0, 0.1, log=True),), PRESSURES, _thinning_form("thesis", "scale"),
           change=_thinning_change("thesis"), applies=_bingham_only, family="shear_thinning", form="thesis"),
    Effect("flow_field_loss_exponent", "the field-induced drop falls with flow, ΔP_f/(1 + (Q/Q_c)^m): "
           "chains broken by the flow, m shaping the fall",
           (_Q_C, Parameter("m", "", 0.3, 3.0, 1.0, log=True)), PRESSURES, _field_loss_exponent,
           change=_field_loss_change("rational"), applies=_no_field_loss, family="flow_field_loss",
           form="rational_exponent"),
    Effect("flow_field_loss_exponential", "the field-induced drop falls exponentially with flow, "
           "ΔP_f·exp(−Q/Q_c): chains broken by the flow",
           (_Q_C,), PRESSURES, _field_loss_exponential, change=_field_loss_change("exponential"),
           applies=_no_field_loss, family="flow_field_loss",
           form="exponential"),
    Effect("chain_formation_two_time", "the fluid's chains form on two time scales: τy follows the field as "
           "1 − (1−a)e^(−t/τ) − a·e^(−t/τs) after a step, τs = ratio·τ",
           (Parameter("tau_ms", "ms", 0.05, 100.0, 2.0, log=True),
            Parameter("slow_ratio", "", 1.5, 300.0, 10.0, log=True),
            Parameter("slow_fraction", "", 0.02, 0.95, 0.3)),
           frozenset({PRESSURE_STEP}), _two_time_chains, change=_two_time_change, applies=_no_slow_chain,
           family="chain_formation", form="two_time"),
)


EFFECTS: dict[str, Effect] = {e.id: e for e in (
    Effect("shear_thinning", "the plastic viscosity falls with shear rate: η = η0 (1 + γ̇/γ̇c)^(−n)",
           (Parameter("onset_per_s", "1/s", 1e3, 1e6, 3e4, log=True), Parameter("index", "", 0.02, 0.8, 0.3)),
           PRESSURES, _shear_thinning, change=_thinning_change("rational"), applies=_bingham_only, form="rational"),
    Effect("minor_losses", "entrance, exit and bend losses K·ρv²/2 on top of the gap's viscous drop",
           (Parameter("K", "", 0.0, 40.0, 2.0),), PRESSURES, _minor_losses, change=_minor_loss_change),
    Effect("yield_stress_scale", "the fluid is weaker or stronger than its τy(H) curve (saturation level × scale)",
           (Parameter("scale", "", 0.2, 3.0, 1.0, log=True),), PRESSURES, _yield_scale,
           change=_yield_scale_change),
    Effect("flow_field_loss", "the field-induced drop falls with flow, ΔP_f/(1 + Q/Q_c): chains broken by the flow",
           (_Q_C,), PRESSURES, _field_loss, change=_field_loss_change(None), applies=_no_field_loss,
           form="rational"),
    Effect("core_saturation", "the steel saturates: B = μ0H + Js·(2/π)atan(…) where the model had a linear μr",
           (Parameter("J_sat_T", "T", 0.6, 2.4, 1.6),), frozenset({STATIC_FLOW, FIELD}) | STEPS,
           _core_saturation, magnetic=True, applies=_needs_linear_steel),
    Effect("eddy_currents", "induced currents in the solid steel: a fast initial current rise and a lagging field",
           (Parameter("sigma_MS_m", "MS/m", 0.2, 30.0, 3.0, log=True),), STEPS, _eddy_currents,
           change=_eddy_change, applies=_lumped_response),
    Effect("coil_heating", "the coils run warmer than configured: R = R20·(1 + α(T − 20 °C)), α = 0.393 %/K",
           (Parameter("dT_K", "K", 0.0, 200.0, 20.0),), STEPS, _coil_heating, form="constant"),
    Effect("coil_heating_transient", "the coils warm during the step: R(t) follows T0 + ΔT·(1 − e^(−t/τ)), so the "
           "current sags after its rise", (Parameter("rise_K", "K", 0.0, 200.0, 20.0),
                                          Parameter("tau_s", "s", 0.02, 1000.0, 10.0, log=True)),
           STEPS, _coil_warming, applies=_unheated, family="coil_heating", form="thermal lag", costly=True),
    Effect("source_resistance", "the driver and leads add a series resistance to every coil's circuit",
           (Parameter("R_s_ohm", "Ω", 0.0, 30.0, 1.0),), STEPS, _source_resistance, change=_circuit_change),
    Effect("fluid_compressibility", "the fluid upstream is compressible: C = V/β lags the pressure build-up",
           (Parameter("C_ml_per_bar", "mL/bar", 1e-4, 10.0, 0.02, log=True),), frozenset({PRESSURE_STEP}),
           _compressibility, change=_compliance_change),
    Effect("chain_formation", "the fluid's chains need time to form: τy lags the field with time constant τ",
           (Parameter("tau_ms", "ms", 0.05, 100.0, 2.0, log=True),), frozenset({PRESSURE_STEP}), _chain_formation,
           change=_chain_change, form="first_order"),
    Effect("friction_offset", "a constant offset on every pressure reading (sensor zero, seal friction)",
           (Parameter("dp0_bar", "bar", -20.0, 20.0, 0.0),), PRESSURES, _offset, change=_offset_change),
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



Switched = Mapping[str, Mapping[str, float]]  # effect id → its parameter values (config units), in order


def valve_of(base: Base, effects: Switched, free: Mapping[str, float] | None = None) -> Valve:
    """The base valve with the `free` key paths set (config units) and `effects` on.

    Only free parameters and `rebuild` effects go through the config and
    the design parser; every other effect is a `change` of the built valve.
    """
    rebuild = {e: v for e, v in effects.items() if EFFECTS[e].rebuild}
    valve = base.valve if not (free or rebuild) else build(config_of(base, rebuild, free), base.design.source)
    for effect_id, values in effects.items():
        change = EFFECTS[effect_id].change
        if change is not None:
            valve = change(valve, values, base)
    return valve


def config_of(base: Base, effects: Switched, free: Mapping[str, float] | None = None) -> dict:
    """The config (mm, as a user writes it) of the base valve with the `free` key paths set and `effects` on: the
    reconciled config's keys, and the input of the design parser for `rebuild` effects."""
    raw = copy.deepcopy(base.raw)
    for key, value in (free or {}).items():
        raw = set_key(raw, key, value)
    for effect_id, values in effects.items():
        raw = EFFECTS[effect_id].apply(raw, values, base)
    return raw
