"""Synthetic measurements with a hidden effect: the test bench of reconciliation.

A *campaign* is the set of rig tests a user would run on a valve: ΔP–flow
curves at a few coil states, a supply step on each coil (current), the gap
field against current, and the pressure build-up after switching at the
response flow. `synthesise` runs the model with some effects switched on at
given strengths, adds Gaussian noise of a fraction of each signal's range,
and returns measurements in the readers' dataclasses.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from dataclasses import replace
from functools import singledispatch

import numpy as np

from ..design.model import Design
from ..design.parser import design_from_dict, load_design
from ..evaluation.spec import LPS
from .effects import base_of, sensor_readings, valve_of
from .forward import Forward, spec_of
from .measured import KINDS, CurrentStep, FieldCurve, FlowCurve, Measurement, PressureStep

# Strengths a hidden effect is drawn from: clearly present, within what real valves show.
PLAUSIBLE: dict[str, dict[str, tuple[float, float]]] = {
    "shear_thinning": {"onset_per_s": (5e3, 3e4), "index": (0.25, 0.5)},
    "minor_losses": {"K": (2.0, 8.0)},
    "yield_stress_scale": {"scale": (0.55, 0.8)},
    "flow_field_loss": {"Q_c_lps": (0.1, 0.4)},
    "core_saturation": {"J_sat_T": (0.9, 1.4)},
    "eddy_currents": {"sigma_MS_m": (2.0, 8.0)},
    "coil_heating": {"dT_K": (30.0, 80.0)},
    "coil_heating_transient": {"rise_K": (30.0, 80.0), "tau_s": (0.05, 0.2)},  # fast, to show in a 0.5 s record
    "current_sensor_dead_time": {"delay_ms": (1.0, 6.0)},
    "current_sensor_lag": {"tau_ms": (1.0, 5.0)},
    "pressure_sensor_dead_time": {"delay_ms": (1.0, 6.0)},
    "pressure_sensor_lag": {"tau_ms": (1.0, 5.0)},
    "source_resistance": {"R_s_ohm": (1.5, 5.0)},
    "fluid_compressibility": {"C_ml_per_bar": (0.05, 0.3)},
    "chain_formation": {"tau_ms": (3.0, 12.0)},
    "friction_offset": {"dp0_bar": (0.5, 2.0)},
    # other forms of the families above; the onsets sit inside the campaign's wall shear rates (1.5e3–4e4 /s)
    "shear_thinning_power_law": {"onset_per_s": (3e3, 1.5e4), "index": (0.25, 0.5)},
    "shear_thinning_carreau": {"onset_per_s": (5e3, 3e4), "index": (0.3, 0.6)},
    "shear_thinning_cross": {"onset_per_s": (2e3, 1e4), "index": (0.75, 0.95), "infinite_shear_ratio": (0.1, 0.3)},
    "shear_thinning_thesis": {"scale": (0.06, 0.12)},  # η 0.10–0.2 Pa·s at 1.5e3 /s, 0.04–0.08 at 4e4 /s
    "flow_field_loss_exponent": {"Q_c_lps": (0.1, 0.4), "m": (1.6, 2.5)},
    "flow_field_loss_exponential": {"Q_c_lps": (0.25, 1.0)},
    "chain_formation_two_time": {"tau_ms": (1.0, 4.0), "slow_ratio": (5.0, 20.0), "slow_fraction": (0.25, 0.5)},
    # sensor calibration: a gain 3–10 % off either way (see draw_strength), an offset of either sign
    "pressure_sensor_gain": {"gain": (1.03, 1.1)},
    "current_sensor_gain": {"gain": (1.03, 1.1)},
    "current_sensor_gain_offset": {"gain": (1.03, 1.1), "offset_mA": (20.0, 80.0)},
    "flow_meter_gain": {"gain": (1.03, 1.1)},
}


def draw_strength(effect_id: str, rng: np.random.Generator) -> dict[str, float]:
    """Random parameter values for a hidden effect (log-uniform over PLAUSIBLE; an offset's sign, and whether a
    gain reads high or low, are random)."""
    out = {}
    for name, (lo, hi) in PLAUSIBLE[effect_id].items():
        out[name] = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    if effect_id == "friction_offset":
        out["dp0_bar"] *= float(rng.choice([-1.0, 1.0]))
    if "gain" in out and rng.random() < 0.5:  # reading low as often as high
        out["gain"] = 1.0 / out["gain"]
    if "offset_mA" in out:
        out["offset_mA"] *= float(rng.choice([-1.0, 1.0]))
    return out


def campaign(design: Design, kinds: Sequence[str] = KINDS, duration: float = 0.5, samples: int = 240,
             flows: int = 11, off_state_file: bool = False) -> tuple[Measurement, ...]:
    """Measurement templates (values zero) for `design`: which points a rig would record.

    ΔP–flow at 0.02…0.5 L/s in the off state, each coil alone at half and
    full operating current, and all coils on (one file, or with `off_state_file` the off state in a file of its
    own, as read on a low-range transducer); a step of each supplied coil alone (`samples` points over `duration`
    s, denser early); the gap field of each coil alone from 0 to its
    operating current; the pressure build-up after stepping all supplied
    coils at the response flow.
    """
    coils = design.geometry.coils
    n = len(coils)
    on = np.array([c.operating_current or 0.0 for c in coils])
    supplied = {c.name: c.supply_voltage for c in coils if c.supply_voltage}
    t = np.unique(np.concatenate([np.geomspace(2e-4, duration, samples // 2), np.linspace(0, duration, samples // 2)]))
    out: list[Measurement] = []
    if FlowCurve.kind in kinds:
        states = [np.zeros(n)] + [np.where(np.arange(n) == k, level * on, 0.0) for k in range(n) for level in (0.5, 1)]
        if n > 1:
            states.append(on)
        q = np.linspace(0.02, 0.5, flows) * LPS
        files = {"dp_flow_off.csv": states[:1], "dp_flow.csv": states[1:]} if off_state_file else {
            "dp_flow.csv": states}
        for name, sweeps in files.items():
            currents = np.vstack([np.tile(s, (len(q), 1)) for s in sweeps])
            flow = np.tile(q, len(sweeps))
            out.append(FlowCurve(name, flow, np.zeros(len(flow)), currents, _lines(len(flow))))
    if CurrentStep.kind in kinds:
        for name, volts in supplied.items():
            out.append(CurrentStep(f"step_{name}.csv", t, np.zeros(len(t)), name, {name: volts}, _lines(len(t))))
    if FieldCurve.kind in kinds:
        rows = [np.where(np.arange(n) == k, s * on, 0.0) for k in range(n) for s in np.linspace(0.0, 1.0, 9)]
        currents = np.array(rows)
        out.append(FieldCurve("field.csv", currents, np.zeros(len(currents)), _lines(len(currents))))
    if PressureStep.kind in kinds and supplied:
        flow = spec_of(design).hydraulics.response_flow
        out.append(PressureStep("dp_step.csv", t, np.zeros(len(t)), flow, dict(supplied), _lines(len(t))))
    return tuple(out)


def _lines(n: int) -> np.ndarray:
    return np.arange(2, n + 2)


def synthesise(
    design: Design,
    templates: Sequence[Measurement],
    hidden: Mapping[str, Mapping[str, float]],
    noise: float,
    rng: np.random.Generator,
    cache_dir=None,
) -> tuple[Measurement, ...]:
    """`templates` filled with the model's values with the `hidden` effects on (id → parameter values).

    Each measurement gets Gaussian noise of σ = `noise` × its signal's range.
    """
    valve = valve_of(base_of(design), hidden)
    predictions = sensor_readings(hidden, templates, Forward(design, templates, cache_dir).predict(valve))
    out = []
    for k, m in enumerate(templates):
        clean = predictions[k]
        sigma = noise * float(np.ptp(clean) or np.max(np.abs(clean)) or 1.0)
        out.append(_with_values(m, clean + rng.normal(0.0, sigma, len(clean))))
    return tuple(out)


@singledispatch
def _with_values(m: Measurement, y: np.ndarray) -> Measurement:
    """`m` with the measured values `y` (its SI unit)."""
    return replace(m, **{m.values_field: y})


@_with_values.register
def _(m: FieldCurve, y: np.ndarray) -> Measurement:
    return replace(m, h=np.maximum(y, 0.0))  # a magnitude


def with_linear_steel(design: Design, mu_r: float = 1500.0) -> Design:
    """`design` with every steel part made of one linear steel of relative permeability `mu_r` (no saturation).

    The model a FEMM user starts from; the baseline for hidden core saturation.
    """
    raw = copy.deepcopy(design.raw)
    steels = sorted({r.material for r in design.geometry.regions if design.materials[r.material].kind == "steel"})
    raw.setdefault("materials", {})["steel_linear"] = {"like": steels[0], "mu_r": mu_r}
    for key, material in raw["geometry"]["materials"].items():
        if material in steels:
            raw["geometry"]["materials"][key] = "steel_linear"
    return design_from_dict(raw, f"{design.source} (linear steel)")


STATIC = (FlowCurve.kind,)
STEPS = (CurrentStep.kind, PressureStep.kind)
HIDDEN_EFFECT_CASES: dict[str, tuple[str, tuple[str, ...]]] = {
    # effect id → (valve config, or "linear": the original valve with linear steel; measurement kinds)
    "shear_thinning": ("configs/original_single_coil.yaml", STATIC),
    "minor_losses": ("configs/original_single_coil.yaml", STATIC),
    "yield_stress_scale": ("configs/original_single_coil.yaml", STATIC),
    "flow_field_loss": ("configs/original_single_coil.yaml", STATIC),
    "friction_offset": ("configs/original_single_coil.yaml", STATIC),
    "core_saturation": ("linear", (FlowCurve.kind, FieldCurve.kind)),
    "eddy_currents": ("configs/original_single_coil.yaml", STEPS),
    "coil_heating": ("configs/dual_coil_051.yaml", (CurrentStep.kind,)),  # two coils tell heating from a source R
    "source_resistance": ("configs/dual_coil_051.yaml", (CurrentStep.kind,)),
    "fluid_compressibility": ("configs/original_single_coil.yaml", STEPS),
    "chain_formation": ("configs/original_single_coil.yaml", STEPS),
    "shear_thinning_power_law": ("configs/original_single_coil.yaml", STATIC),
    "shear_thinning_carreau": ("configs/original_single_coil.yaml", STATIC),
    "shear_thinning_cross": ("configs/original_single_coil.yaml", STATIC),
    "shear_thinning_thesis": ("configs/original_single_coil.yaml", STATIC),
    "flow_field_loss_exponent": ("configs/original_single_coil.yaml", STATIC),
    "flow_field_loss_exponential": ("configs/original_single_coil.yaml", STATIC),
    "chain_formation_two_time": ("configs/original_single_coil.yaml", STEPS),
    "coil_heating_transient": ("configs/dual_coil_051.yaml", (CurrentStep.kind,)),
    "current_sensor_dead_time": ("configs/original_single_coil.yaml", STEPS),
    "current_sensor_lag": ("configs/original_single_coil.yaml", STEPS),
    "pressure_sensor_dead_time": ("configs/original_single_coil.yaml", STEPS),
    "pressure_sensor_lag": ("configs/original_single_coil.yaml", STEPS),
    "pressure_sensor_gain": ("configs/original_single_coil.yaml", STATIC),
    "flow_meter_gain": ("configs/original_single_coil.yaml", STATIC),
    "current_sensor_gain": ("configs/dual_coil_051.yaml", (CurrentStep.kind,)),
    "current_sensor_gain_offset": ("configs/dual_coil_051.yaml", (CurrentStep.kind,)),
}
"""Which valve and which rig tests reveal each effect: the campaigns of the hidden-effect tests and benchmark."""

NULL_CASES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("configs/original_single_coil.yaml", (FlowCurve.kind, FieldCurve.kind, CurrentStep.kind, PressureStep.kind)),
    ("configs/dual_coil_051.yaml", (FlowCurve.kind, CurrentStep.kind)),
    ("linear", (FlowCurve.kind, FieldCurve.kind)),
)


def case_design(which: str) -> Design:
    """The design of a case: a config path, or "linear" for the original valve with linear steel."""
    if which == "linear":
        return with_linear_steel(load_design("configs/original_single_coil.yaml"))
    return load_design(which)
