"""The evaluator's config sections → validated specs (SI inside).

Config units, as a suspension engineer writes them: flows in L/s, pressures
in bar, times in ms, fields in kA/m, lengths in mm.

```yaml
fluid:                 # defaults: the gap fluid material's data
  viscosity: 0.112     # Pa·s (plastic viscosity)
  density: 3050        # kg/m³
  yield_stress: {model: carlson, phi: 0.32, carrier: 1.0, saturate_at: 40000}   # or model: table, points: [[H, τ], ...]
  shear_thinning: {onset_per_s: 2.0e4, index: 0.3}   # bingham only: η(γ̇) = η0 (1 + γ̇/γ̇c)^(−index)
  #   form: rational (above, the default) | power_law: η0·min(1, (γ̇/γ̇c)^(−index))
  #   | carreau: η0 (1 + (γ̇/γ̇c)²)^(−index/2) | cross: η∞ + (η0 − η∞)/(1 + (γ̇/γ̇c)^index),
  #     infinite_shear_ratio: η∞/η0 (default 0) | thesis: scale·(1.1e-4·γ̇)^(−0.3), scale in Pa·s (eq. 21)
  chain_time_ms: 0     # first-order lag of the fluid's own field response
  chain_slow_time_ms: 0     # a second, slow chain lag τ_s ...
  chain_slow_fraction: 0    # ... carrying this fraction a: step 1 − (1−a)e^(−t/τ) − a·e^(−t/τ_s)
hydraulics:
  model: bingham       # bingham | grobler | shear_thinning
  c: yang              # bingham: a number, yang (flow-dependent) or exact
  C: 1.0               # shear_thinning: the fitted scale of eq. 19
  extra_length: 0      # mm of the same gap outside the probe (viscous only)
  minor_loss_k: 0
  flow_lps: {min: 0, max: 0.5, steps: 26}
  blocking_flow_lps: 0.005
  response_flow_lps: 0.2
  field_loss_flow_lps: null    # field part / (1 + Q/Q_c): chains broken by the flow
  field_loss_form: rational    # rational: / (1 + (Q/Q_c)^m) | exponential: × exp(−Q/Q_c)
  field_loss_exponent: 1       # m of the rational form
  offset_bar: 0                # constant ΔP offset (sensor zero, seal friction)
  compliance_ml_per_bar: 0     # upstream volume / bulk modulus: lag of the pressure build-up
response:              # switching responses
  model: lumped        # lumped (table λ(i), no eddy currents) | transient (eddy-current solver)
  steel_conductivity_MS_m: null   # transient: σ of every steel part (default: the library's)
states:                # default: off, each coil alone, all coils
  - {name: soft, currents: {small: 0.3}}
requirements:
  - {kind: off_state_dp, flow_lps: 0.3, max_bar: 30}
```
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import ConfigError
from ..base.units import BAR, KAPM, LPS, MM, MS
from ..design.model import Design
from ..hydraulics.annulus import FIELD_LOSS_FORMS
from ..hydraulics.rheology import Viscosity, YieldStress
from ..io.yamlsource import Section, Source, load_yaml

# key names of the sections this module parses that other modules write into a config (reconcile's effects):
# each lives here only
STEEL_CONDUCTIVITY_KEY = "steel_conductivity_MS_m"  # response.<key>: σ of every steel part, MS/m
SATURATE_AT_KEY = "saturate_at"  # fluid.yield_stress.<key>: the saturated yield stress, Pa
MINOR_LOSS_KEY = "minor_loss_k"  # hydraulics.<key>: the entry and exit loss coefficient

REQUIREMENT_KINDS = {
    "off_state_dp": ("flow_lps", "max_bar"),
    "blocking_dp": ("min_bar",),
    "response_t95": ("coil", "max_ms"),
    "response_t63": ("coil", "max_ms"),
    "gap_field": ("min_kApm",),
    "dp_band": (),
    "dynamic_range": ("flow_lps", "min_ratio"),
    "power": ("max_W",),
    "envelope": (),
}


@dataclass(frozen=True)
class FluidSpec:
    viscosity: float  # Pa·s, plastic viscosity at low shear rate
    density: float  # kg/m³
    yield_stress: YieldStress
    thinning: Viscosity | None = None  # η(γ̇) law replacing `viscosity` when the fluid shear-thins
    chain_time: float = 0.0  # s, first-order lag of the field-induced stress
    chain_slow_time: float = 0.0  # s, the slow second chain lag
    chain_slow_fraction: float = 0.0  # the fraction of the field-induced stress behind the slow lag

    @property
    def viscosity_law(self) -> float | Viscosity:
        """What the pressure model takes as viscosity: the thinning law, or η in Pa·s."""
        return self.thinning if self.thinning is not None else self.viscosity


STEP_SIGNALS = ("current", "field", "pressure")  # what a supply step's 63 % / 95 % times are read off


@dataclass(frozen=True)
class HydraulicsSpec:
    model: str
    c: float | str
    c_scale: float  # the fitted scale C of the shear-thinning model (eq. 19)
    extra_length: float  # m
    minor_loss_k: float
    flows: np.ndarray  # m³/s
    blocking_flow: float  # m³/s
    response_flow: float  # m³/s
    field_loss_flow: float | None = None  # m³/s, Q_c of the field part's 1/(1 + Q/Q_c)
    field_loss_form: str = "rational"  # rational: 1/(1 + (Q/Q_c)^m) | exponential: exp(−Q/Q_c)
    field_loss_exponent: float = 1.0  # m of the rational form
    offset: float = 0.0  # Pa
    compliance: float = 0.0  # m³/Pa, V/β upstream of the valve


@dataclass(frozen=True)
class CoilState:
    """A named set of coil currents (A, in coil order)."""

    name: str
    currents: tuple[float, ...]


@dataclass(frozen=True)
class Requirement:
    """One requirement as configured; `params` in SI (flows m³/s, pressures Pa, times s, fields A/m)."""

    kind: str
    key: str  # config key path, for messages
    state: str
    params: dict


RESPONSE_MODELS = ("lumped", "transient")  # response.model; `stepmodel.step_model` turns a spec into its model


@dataclass(frozen=True)
class ResponseSpec:
    """The validated ``response`` section; compute code takes its `stepmodel.step_model`, not the name."""

    model: str = "lumped"  # lumped | transient
    steel_conductivity: float | None = None  # S/m for every steel region (transient), None: the library's
    reduced: bool = False  # transient: one-coil steps through the fitted eddy-current network (eddy_reduced.py)
    reduced_grid: float | None = None  # m, h_max of every eddy-current run of a reduced evaluation; None: the design's


@dataclass(frozen=True)
class EvalSpec:
    fluid: FluidSpec
    hydraulics: HydraulicsSpec
    states: tuple[CoilState, ...]
    requirements: tuple[Requirement, ...]
    response: ResponseSpec = ResponseSpec()
    steps: tuple[str, ...] | None = None  # the supply steps to run (coil names, "all"); None: each coil, then all
    signals: tuple[str, ...] = STEP_SIGNALS  # the step signals to time


def eval_spec(design: Design) -> EvalSpec:
    """Validate the evaluator's sections of a design's config; an error names the file:line of its key."""
    try:
        return _eval_spec(design)
    except ConfigError as exc:
        raise _at_line(exc, design) from None


def given_or_parsed(design: Design, spec: EvalSpec | None) -> EvalSpec:
    """`spec`, or when the caller of a public function passed none, the design's own (`eval_spec`)."""
    return eval_spec(design) if spec is None else spec


def response_spec(design: Design) -> ResponseSpec:
    """Validate the ``response`` section alone (what the eddy-current solver needs); errors as `eval_spec`'s."""
    try:
        return _response(Section(design.raw, "", Source(design.source)).mapping("response", {}))
    except ConfigError as exc:
        raise _at_line(exc, design) from None


def _at_line(exc: ConfigError, design: Design) -> ConfigError:
    """`exc` placed at its key's line when the design is its config file as written (read again only here)."""
    path = Path(design.source)
    if not path.is_file():
        return exc
    try:
        root = load_yaml(path)
    except ConfigError:
        return exc
    if root.data != design.raw:
        return exc
    return ConfigError(exc.key, exc.message, root.source.where(exc.key))


def _eval_spec(design: Design) -> EvalSpec:
    root = Section(design.raw, "", Source(design.source))
    fluid_material = _gap_fluid(design)
    states = _states(root, design)
    fluid = _fluid(root.mapping("fluid", {}), fluid_material)
    hydraulics = _hydraulics(root.mapping("hydraulics", {}))
    if fluid.thinning is not None and hydraulics.model != "bingham":
        raise root.mapping("fluid").error(
            f"belongs to hydraulics model bingham (model {hydraulics.model} carries its own viscosity law)",
            "shear_thinning")
    return EvalSpec(
        fluid=fluid,
        hydraulics=hydraulics,
        states=states,
        requirements=_requirements(root, design, {s.name for s in states}),
        response=_response(root.mapping("response", {})),
    )


def _response(sec: Section) -> ResponseSpec:
    sec.reject_unknown(("model", STEEL_CONDUCTIVITY_KEY, "reduced", "reduced_grid_mm"))
    reduced = sec.child("reduced").data if sec.has("reduced") else False
    if not isinstance(reduced, bool):
        raise sec.error(f"must be true or false (got {reduced!r})", "reduced")
    model = sec.string("model", "lumped", choices=RESPONSE_MODELS)
    if reduced and model != "transient":
        raise sec.error("applies to model: transient only", "reduced")
    grid = _optional(sec, "reduced_grid_mm", "mm", 1e-3, positive=True)
    if grid is not None and not reduced:
        raise sec.error("applies with reduced: true only", "reduced_grid_mm")
    return ResponseSpec(model=model, steel_conductivity=_optional(sec, STEEL_CONDUCTIVITY_KEY, "MS/m", 1e6),
                        reduced=reduced, reduced_grid=grid)


def _gap_fluid(design: Design):
    for region in design.geometry.regions:
        mat = design.materials[region.material]
        if mat.kind == "fluid":
            return mat
    return None


def _fluid(sec: Section, material) -> FluidSpec:
    sec.reject_unknown(("viscosity", "density", "yield_stress", "shear_thinning", "chain_time_ms",
                        "chain_slow_time_ms", "chain_slow_fraction"))
    default_eta = material.extra("viscosity_pa_s") if material is not None else None
    default_rho = material.extra("density_kg_m3") if material is not None else None
    if not sec.has("viscosity") and default_eta is None:
        raise sec.error("is required: the gap fluid's material has no viscosity_pa_s", "viscosity")
    eta = sec.number("viscosity", default_eta, positive=True, unit="Pa·s")
    rho = sec.number("density", default_rho if default_rho is not None else 3000.0, positive=True, unit="kg/m³")
    chain_time = sec.number("chain_time_ms", 0.0, nonnegative=True, unit="ms") * MS
    slow_time, slow_fraction = _slow_chain(sec, chain_time)
    return FluidSpec(eta, rho, _yield_stress(sec.mapping("yield_stress", {}), material),
                     thinning=_thinning(sec, eta), chain_time=chain_time, chain_slow_time=slow_time,
                     chain_slow_fraction=slow_fraction)


def _slow_chain(sec: Section, chain_time: float) -> tuple[float, float]:
    """(τ_s in s, fraction a) of the slow chain lag; both 0 when it is off."""
    fraction = sec.number("chain_slow_fraction", 0.0, nonnegative=True)
    if fraction > 1.0:
        raise sec.error(f"must be in [0, 1] (got {fraction})", "chain_slow_fraction")
    slow = sec.number("chain_slow_time_ms", 0.0, nonnegative=True, unit="ms") * MS
    if fraction == 0.0:
        return slow, 0.0
    if slow <= 0.0:
        raise sec.error("must be positive when chain_slow_fraction is set (ms)", "chain_slow_time_ms")
    if chain_time <= 0.0:
        raise sec.error("must be positive when chain_slow_fraction is set: the fast lag (ms)", "chain_time_ms")
    return slow, fraction


THINNING_FORMS: tuple[str, ...] = ("rational", "power_law", "carreau", "cross", "thesis")
_THINNING_KEYS = {"rational": ("onset_per_s", "index"), "power_law": ("onset_per_s", "index"),
                  "carreau": ("onset_per_s", "index"), "cross": ("onset_per_s", "index", "infinite_shear_ratio"),
                  "thesis": ("scale",)}
_THINNING_LAWS = {"rational": Viscosity.thinning, "power_law": Viscosity.plateau, "carreau": Viscosity.carreau}


def _thinning(sec: Section, eta: float) -> Viscosity | None:
    if not sec.has("shear_thinning"):
        return None
    sub = sec.mapping("shear_thinning")
    form = sub.string("form", "rational", choices=THINNING_FORMS)
    sub.reject_unknown(("form",) + _THINNING_KEYS[form])
    if form == "thesis":
        return Viscosity.eq21(sub.number("scale", 1.0, positive=True, unit="Pa·s"))
    index = sub.number("index", positive=True)
    if index >= 1.0:
        raise sub.error("must be below 1 so that the shear stress still grows with shear rate", "index")
    onset = sub.number("onset_per_s", positive=True, unit="1/s")
    if form != "cross":
        return _THINNING_LAWS[form](eta, onset, index)
    ratio = sub.number("infinite_shear_ratio", 0.0, nonnegative=True)
    if ratio >= 1.0:
        raise sub.error(f"must be below 1: η∞ = ratio·η0 (got {ratio})", "infinite_shear_ratio")
    return Viscosity.cross(eta, onset, index, eta_inf=ratio * eta)


def _yield_stress(sec: Section, material) -> YieldStress:
    sec.reject_unknown(("model", "phi", "carrier", "points", "scale", SATURATE_AT_KEY))
    model = sec.string("model", "carlson", choices=("carlson", "table"))
    try:
        if model == "carlson":
            phi_default = material.extra("phi") if material is not None else None
            if not sec.has("phi") and phi_default is None:
                raise sec.error("is required for model carlson (iron volume fraction, e.g. 0.32)", "phi")
            carrier_default = (material.extra("carrier_constant", 1.0) if material is not None else 1.0) or 1.0
            ys = YieldStress(
                kind="carlson",
                phi=sec.number("phi", phi_default),
                carrier=sec.number("carrier", carrier_default, positive=True),
                scale=sec.number("scale", 1.0, positive=True),
            )
        else:
            points = sec.items("points")
            pairs = [_pair(p) for p in points]
            ys = YieldStress(
                kind="table",
                table_h=tuple(h for h, _ in pairs),
                table_tau=tuple(t for _, t in pairs),
                scale=sec.number("scale", 1.0, positive=True),
            )
        if sec.has(SATURATE_AT_KEY):
            ys = ys.scaled_to_saturate_at(sec.number(SATURATE_AT_KEY, positive=True, unit="Pa"))
    except ValueError as exc:
        field = str(exc).split(":", 1)[0]
        key = {"table_h": "points", "table_tau": "points"}.get(field, field)
        raise sec.error(str(exc), key if sec.has(key) else None) from None
    return ys


def _pair(p: Section) -> tuple[float, float]:
    if not (isinstance(p.data, list) and len(p.data) == 2):
        raise p.error("each point must be [H in A/m, τy in Pa]")
    return float(p.data[0]), float(p.data[1])


def _flows(sec: Section, key: str, default: dict) -> np.ndarray:
    if not sec.has(key):
        spec = default
        sub = Section(spec, sec.path, sec.source)
    else:
        sub = sec.mapping(key)
    sub.reject_unknown(("min", "max", "steps"))
    lo = sub.number("min", 0.0, nonnegative=True, unit="L/s")
    hi = sub.number("max", positive=True, unit="L/s")
    steps = sub.integer("steps", 26, positive=True)
    if hi <= lo:
        raise sub.error("must exceed min (L/s)", "max")
    return np.linspace(lo, hi, steps) * LPS


def _hydraulics(sec: Section) -> HydraulicsSpec:
    sec.reject_unknown(("model", "c", "C", "extra_length", MINOR_LOSS_KEY, "flow_lps", "blocking_flow_lps",
                        "response_flow_lps", "field_loss_flow_lps", "field_loss_form", "field_loss_exponent",
                        "offset_bar", "compliance_ml_per_bar"))
    model = sec.string("model", "bingham", choices=("bingham", "grobler", "shear_thinning"))
    default_c = {"bingham": "yang", "grobler": 2.0, "shear_thinning": 0.7}[model]
    c: float | str = default_c
    if sec.has("c"):
        raw = sec.child("c").data
        if isinstance(raw, str):
            if model != "bingham" or raw not in ("yang", "exact"):
                raise sec.error("must be a number, or yang / exact for model bingham", "c")
            c = raw
        else:
            c = sec.number("c", positive=True)
    if sec.has("C") and model != "shear_thinning":
        raise sec.error("the fitted scale C belongs to model shear_thinning (eq. 19)", "C")
    loss_form, loss_exponent = _field_loss_form(sec)
    return HydraulicsSpec(
        model=model,
        c=c,
        c_scale=sec.number("C", 1.0, positive=True),
        extra_length=sec.number("extra_length", 0.0, nonnegative=True, unit="mm") * MM,
        minor_loss_k=sec.number(MINOR_LOSS_KEY, 0.0, nonnegative=True),
        flows=_flows(sec, "flow_lps", {"min": 0.0, "max": 0.5, "steps": 26}),
        blocking_flow=sec.number("blocking_flow_lps", 0.005, positive=True, unit="L/s") * LPS,
        response_flow=sec.number("response_flow_lps", 0.2, positive=True, unit="L/s") * LPS,
        field_loss_flow=_optional(sec, "field_loss_flow_lps", "L/s", LPS, positive=True),
        field_loss_form=loss_form,
        field_loss_exponent=loss_exponent,
        offset=sec.number("offset_bar", 0.0, unit="bar") * BAR,
        compliance=sec.number("compliance_ml_per_bar", 0.0, nonnegative=True, unit="mL/bar") * 1e-6 / BAR,
    )


def _field_loss_form(sec: Section) -> tuple[str, float]:
    """(form, exponent m) of the field loss with flow: rational 1/(1 + (Q/Q_c)^m) or exponential exp(−Q/Q_c)."""
    form = sec.string("field_loss_form", "rational", choices=FIELD_LOSS_FORMS)
    exponent = sec.number("field_loss_exponent", 1.0, positive=True)
    if form != "rational" and sec.has("field_loss_exponent"):
        raise sec.error(f"belongs to field_loss_form rational (the form is {form})", "field_loss_exponent")
    return form, exponent


def _optional(sec: Section, key: str, unit: str, factor: float, positive: bool = False) -> float | None:
    """An optional number (null or absent: None), ≥ 0 (or > 0), times `factor` into SI."""
    if not sec.has(key) or sec.child(key).data is None:
        return None
    return sec.number(key, positive=positive, nonnegative=True, unit=unit) * factor


def _states(root: Section, design: Design) -> tuple[CoilState, ...]:
    coils = design.geometry.coils
    names = [c.name for c in coils]
    on = [c.operating_current or 0.0 for c in coils]
    if not root.has("states"):
        states = [CoilState("off", tuple(0.0 for _ in coils))]
        for k, name in enumerate(names):
            states.append(CoilState(name, tuple(on[j] if j == k else 0.0 for j in range(len(coils)))))
        if len(coils) > 1:
            states.append(CoilState("all", tuple(on)))
        return tuple(states)
    states, seen = [], set()
    for sec in root.items("states"):
        sec.reject_unknown(("name", "currents", "on"))
        name = sec.string("name")
        if name in seen:
            raise sec.error(f"state name {name!r} is used twice", "name")
        seen.add(name)
        currents = [0.0] * len(coils)
        if sec.has("on"):
            sub = sec.child("on")
            if not isinstance(sub.data, list) or any(x not in names for x in sub.data):
                raise sec.error(f"must list coil names among {', '.join(names)}", "on")
            for x in sub.data:
                currents[names.index(x)] = on[names.index(x)]
        cur = sec.mapping("currents", {})
        for coil in cur.key_names():
            if coil not in names:
                raise cur.error(f"no coil named {coil!r} (coils: {', '.join(names)})", coil)
            currents[names.index(coil)] = cur.number(coil, nonnegative=True, unit="A")
        states.append(CoilState(name, tuple(currents)))
    if not states:
        raise root.error("must list at least one state", "states")
    return tuple(states)


def _requirements(root: Section, design: Design, state_names: set[str]) -> tuple[Requirement, ...]:
    names = [c.name for c in design.geometry.coils]
    strongest = "all" if "all" in state_names else (names[0] if len(names) == 1 and names[0] in state_names
                                                      else sorted(state_names)[-1])
    out = []
    for sec in root.items("requirements", []):
        kind = sec.string("kind", choices=tuple(REQUIREMENT_KINDS))
        state = sec.string("state", "off" if kind == "off_state_dp" else strongest)
        if kind not in ("response_t95", "response_t63", "envelope") and state not in state_names:
            raise sec.error(f"no state named {state!r} (states: {', '.join(sorted(state_names))})", "state")
        for needed in REQUIREMENT_KINDS[kind]:
            if not sec.has(needed):
                raise sec.error(f"is required for a {kind} requirement", needed)
        out.append(Requirement(kind, sec.path, state, _requirement_params(sec, kind, names)))
    return tuple(out)


def _requirement_params(sec: Section, kind: str, coils: list[str]) -> dict:
    common = ("kind", "state")
    if kind == "off_state_dp":
        sec.reject_unknown(common + ("flow_lps", "max_bar"))
        return {"flow": sec.number("flow_lps", positive=True) * LPS, "max": sec.number("max_bar", positive=True) * BAR}
    if kind == "blocking_dp":
        sec.reject_unknown(common + ("flow_lps", "min_bar"))
        flow = sec.number("flow_lps", positive=True) * LPS if sec.has("flow_lps") else None
        return {"flow": flow, "min": sec.number("min_bar", positive=True) * BAR}
    if kind in ("response_t95", "response_t63"):
        sec.reject_unknown(common + ("coil", "max_ms", "signal"))
        coil = sec.string("coil")
        if coil not in coils:
            raise sec.error(f"no coil named {coil!r} (coils: {', '.join(coils)})", "coil")
        signal = sec.string("signal", "current", choices=STEP_SIGNALS)
        return {"coil": coil, "max": sec.number("max_ms", positive=True) * MS, "signal": signal}
    if kind == "gap_field":
        sec.reject_unknown(common + ("min_kApm",))
        return {"min": sec.number("min_kApm", positive=True) * KAPM}
    if kind == "dynamic_range":
        sec.reject_unknown(common + ("flow_lps", "min_ratio"))
        return {"flow": sec.number("flow_lps", positive=True) * LPS, "min": sec.number("min_ratio", positive=True)}
    if kind == "power":
        sec.reject_unknown(common + ("max_W",))
        return {"max": sec.number("max_W", positive=True)}
    if kind == "envelope":
        sec.reject_unknown(common + ("max_radius_mm", "max_length_mm"))
        if not (sec.has("max_radius_mm") or sec.has("max_length_mm")):
            raise sec.error("give max_radius_mm and/or max_length_mm")
        return {name: sec.number(f"{name}_mm", positive=True) * MM if sec.has(f"{name}_mm") else None
                for name in ("max_radius", "max_length")}
    # dp_band
    sec.reject_unknown(common + ("lower", "upper"))
    if not (sec.has("lower") or sec.has("upper")):
        raise sec.error("give lower and/or upper: [[flow L/s, ΔP bar], ...]")
    return {side: _curve(sec, side) for side in ("lower", "upper") if sec.has(side)}


def _curve(sec: Section, key: str) -> tuple[np.ndarray, np.ndarray]:
    points = sec.items(key)
    pairs = []
    for k, p in enumerate(points):
        if not (isinstance(p.data, list) and len(p.data) == 2):
            raise sec.error("each point must be [flow L/s, ΔP bar]", f"{key}[{k}]")
        pairs.append((float(p.data[0]) * LPS, float(p.data[1]) * BAR))
    q = np.array([a for a, _ in pairs])
    if len(q) < 2 or np.any(np.diff(q) <= 0):
        raise sec.error("needs at least two points with increasing flow", key)
    return q, np.array([b for _, b in pairs])
