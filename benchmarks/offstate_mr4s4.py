"""The MR4S4 valve's off-state and seal friction (issue 22): every figure OFFSTATE_README.md quotes.

Run: python benchmarks/offstate_mr4s4.py
On configs/system/mr4s4.yaml with its committed table (results/dual_coil_120) it
compares three valve models and prints markdown tables:

* before: the earlier config, Phillips (eq. 2.5) with the datasheet plastic viscosity
  0.112 Pa·s and Yang's flow-dependent c, no seal friction;
* eq. 19 as printed: the thesis' eqs. 19-21 with its c = 0.7 (C = 1);
* shipped: the config as it is (eqs. 19-21, C = 1, c = 2.07) with and without its seal friction.

Tables: (1) the viscosity at the valve's shear rates, eq. 21 against Grobler's eq. 2.6 and
the datasheet; (2) ΔP at 0.05/0.1/0.2/0.5 L/s off, small coil and both coils, and the
blocking ΔP at 5 mm/s against the thesis' measured 28.7 bar (§5.10); (3) the 0.51 mm
valve's off-state over this valve's lock ΔP (§5.6-5.7: the 0.51 mm off-state lay above the
4S4's high-damping curve, which the 1.21 mm valve's lock "reaches most of"); (4) the strut's
F-v at x = 0 (compression / extension, and the damping force, their half-difference) for
soft_0, soft_100, medium_0, hard_0 and lock at 10/50/100/200 mm/s, with hard_0's leak onset,
soft_0's secant damping ratio on the soft gas spring and the settings' damping over soft_0's.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np

import mrvalve
from mrvalve.evaluation.gap import gap_annulus, pressure_drop_for
from mrvalve.evaluation.spec import eval_spec
from mrvalve.hydraulics.annulus import pressure_drop, wall_shear_rate
from mrvalve.hydraulics.rheology import GROBLER_VISCOSITY, THESIS_VISCOSITY
from mrvalve.system.settings import named_setting, operating_currents
from mrvalve.system.spec import system_spec
from mrvalve.system.strut import characterise, force_velocity

ROOT = Path(__file__).resolve().parents[1]
LPS = 1e-3  # m³/s per L/s
BAR = 1e5
FLOWS_LPS = (0.05, 0.1, 0.2, 0.5)
SETTINGS = ("soft_0", "soft_100", "medium_0", "hard_0", "lock")
SPEEDS = (0.01, 0.05, 0.1, 0.2)  # m/s
BLOCKING_SPEED = 0.005  # m/s: the thesis' 28.7 bar with both coils (§5.10, L963)
MEASURED_BLOCKING_BAR = 28.7
DATASHEET_ETA = 0.112  # Pa·s, MRF-132DG at 40 °C (the earlier config's viscosity)


def variant(base, hydraulics: dict | None = None, friction: float | None = None):
    """The shipped design with its `hydraulics:` model keys and/or `strut.friction_N` replaced."""
    raw = copy.deepcopy(base.raw)
    if hydraulics is not None:
        hyd = raw["hydraulics"]
        for key in ("model", "c", "C"):
            hyd.pop(key, None)
        hyd.update(hydraulics)
    if friction is not None:
        raw["strut"]["friction_N"] = friction
    return mrvalve.design_from_dict(raw, source=base.source)


def models(base) -> dict:
    return {
        "before (eq. 2.5, 0.112 Pa·s, Yang's c)": variant(base, {"model": "bingham", "c": "yang"}, 0.0),
        "eq. 19 as printed (c = 0.7)": variant(base, {"model": "shear_thinning", "c": 0.7, "C": 1.0}, 0.0),
        "shipped (eq. 19-21, c = 2.07)": base,
    }


def states(design) -> dict[str, list[float]]:
    strut = system_spec(design).strut
    i_d, i_b = operating_currents(design, strut)
    names = [c.name for c in design.geometry.coils]
    both = [0.0] * len(names)
    both[names.index(strut.damping_coil)], both[names.index(strut.blocking_coil)] = i_d, i_b
    small = [0.0] * len(names)
    small[names.index(strut.damping_coil)] = i_d
    return {"off": [0.0] * len(names), "small": small, "both": both}


def drops(design, table, flows_m3s) -> dict[str, np.ndarray]:
    """Pa: ΔP of each state at the flows (m³/s), by the evaluator's own path."""
    spec = eval_spec(design)
    annulus = gap_annulus(design, spec.hydraulics.extra_length)
    probe = design.geometry.probes[0].name
    out = {}
    for name, currents in states(design).items():
        z, h = table.profile(probe, currents)
        out[name] = pressure_drop_for(spec, annulus, np.asarray(flows_m3s), z, h).total
    return out


def off_state(design, annulus, flows_m3s) -> np.ndarray:
    """Pa: the field-free ΔP of `design`'s fluid and pressure model through another `annulus`."""
    spec = eval_spec(design)
    z, h = [0.0, annulus.length], [0.0, 0.0]
    hyd = spec.hydraulics
    return pressure_drop(hyd.model, np.asarray(flows_m3s), annulus, z, h, spec.fluid.yield_stress,
                         spec.fluid.viscosity_law, c=hyd.c, scale_C=hyd.c_scale).total


def viscosity_table(design) -> str:
    annulus = gap_annulus(design)
    q = np.array(FLOWS_LPS) * LPS
    rate = wall_shear_rate(q, annulus)
    rows = ["| Q (L/s) | " + " | ".join(f"{f:g}" for f in FLOWS_LPS) + " |", "|---|" + "---:|" * len(FLOWS_LPS),
            "| γ̇ = 6Q/(w g²) (1/s) | " + " | ".join(f"{r:.0f}" for r in rate) + " |",
            "| η eq. 21, (1.1e-4·γ̇)^−0.3 (Pa·s) | " + " | ".join(f"{v:.2f}" for v in THESIS_VISCOSITY(rate)) + " |",
            "| η Grobler eq. 2.6, (1.3e-4·γ̇)^−0.51 (Pa·s) | "
            + " | ".join(f"{v:.2f}" for v in GROBLER_VISCOSITY(rate)) + " |",
            "| eq. 21 over the datasheet 0.112 Pa·s | "
            + " | ".join(f"{v / DATASHEET_ETA:.1f}×" for v in THESIS_VISCOSITY(rate)) + " |"]
    return "\n".join(rows)


def dp_table(variants: dict, table, area: float) -> str:
    q_block = area * BLOCKING_SPEED
    flows = np.array([*FLOWS_LPS]) * LPS
    head = (["Q (L/s)"] + [f"{name} {f:g}" for name in ("off", "small") for f in FLOWS_LPS]
            + [f"both coils, {q_block / LPS:.4f} L/s (5 mm/s)"])
    rows = ["| model | " + " | ".join(head[1:]) + " |", "|---|" + "---:|" * (len(head) - 1)]
    for label, design in variants.items():
        d = drops(design, table, flows)
        block = drops(design, table, [q_block])["both"][0]
        cells = [f"{v / BAR:.2f}" for v in d["off"]] + [f"{v / BAR:.2f}" for v in d["small"]]
        cells.append(f"{block / BAR:.2f} ({block / BAR / MEASURED_BLOCKING_BAR - 1:+.0%} vs {MEASURED_BLOCKING_BAR})")
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return "ΔP (bar); columns: state and flow (L/s)\n\n" + "\n".join(rows)


def gap_ratio_table(variants: dict, table) -> str:
    """The 0.51 mm valve's off-state over this valve's lock ΔP, at the same flows."""
    narrow = gap_annulus(mrvalve.load_design(ROOT / "configs" / "dual_coil_051.yaml"))
    flows = np.array(FLOWS_LPS) * LPS
    rows = ["| model | " + " | ".join(f"{f:g} L/s" for f in FLOWS_LPS) + " |", "|---|" + "---:|" * len(FLOWS_LPS)]
    for label, design in variants.items():
        ratio = off_state(design, narrow, flows) / drops(design, table, flows)["both"]
        rows.append(f"| {label} | " + " | ".join(f"{r:.2f}" for r in ratio) + " |")
    return (f"0.51 mm valve (gap {narrow.gap * 1e3:.2f} mm, w = {narrow.width * 1e3:.1f} mm) off-state ΔP over the "
            "1.21 mm valve's both-coil ΔP\n\n" + "\n".join(rows))


def strut_rows(design, table) -> dict[str, tuple[np.ndarray, np.ndarray, list]]:
    spec = system_spec(design).strut
    settings = [named_setting(design, spec, n) for n in SETTINGS]
    char = characterise(design, table, spec, settings, eval_spec(design), SPEEDS)
    out = {}
    for name in SETTINGS:
        _, comp, ext = force_velocity(char, name)
        leaks = [leak.x for r in char.runs if r.setting == name for leak in r.leak]
        out[name] = (comp, ext, leaks)
    return out


def damping_ratio_table(data: dict, design) -> str:
    """soft_0's secant damping F_d/v as a fraction of critical on the soft gas spring, and the damping ranges."""
    spec = system_spec(design).strut
    volume = sum(spec.static_volumes())
    stiffness = spec.large.polytropic_index * spec.static_pressure * spec.piston_area**2 / volume  # N/m
    mass = system_spec(design).vehicle.sprung_mass
    critical = 2 * math.sqrt(stiffness * mass)
    head = f"soft gas spring {stiffness / 1e3:.1f} kN/m, critical damping on {mass:g} kg {critical:.0f} N·s/m"
    rows = [head + "\n", "| | " + " | ".join(data) + " |", "|---|" + "---:|" * len(data)]
    for k, v in enumerate(SPEEDS):
        cells = []
        for rows_ in data.values():
            comp, ext, _ = rows_["soft_0"]
            cells.append(f"{0.5 * (comp[k] - ext[k]) / v / critical:.0%}")
        rows.append(f"| soft_0 secant ζ at {v * 1e3:g} mm/s | " + " | ".join(cells) + " |")
    for other in ("soft_100", "lock"):
        cells = []
        for rows_ in data.values():
            c0, e0, _ = rows_["soft_0"]
            c1, e1, _ = rows_[other]
            cells.append(f"{(c1[2] - e1[2]) / (c0[2] - e0[2]):.1f}×")
        rows.append(f"| {other} / soft_0 damping at 100 mm/s | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def strut_table(columns: dict, table) -> str:
    data = {label: strut_rows(design, table) for label, design in columns.items()}
    labels = list(columns)
    head = ["setting", "v (mm/s)"] + [f"{lab}: F comp / ext (kN), damping (N)" for lab in labels]
    rows = ["| " + " | ".join(head) + " |", "|---|---:|" + "---|" * len(labels)]
    for name in SETTINGS:
        for k, v in enumerate(SPEEDS):
            cells = []
            for lab in labels:
                comp, ext, _ = data[lab][name]
                cells.append(f"{comp[k] / 1e3:.2f} / {ext[k] / 1e3:.2f}, {0.5 * (comp[k] - ext[k]):.0f}")
            rows.append(f"| {name} | {v * 1e3:g} | " + " | ".join(cells) + " |")
    leak = ["hard_0 leak onset (mm, 10-200 mm/s)"]
    for lab in labels:
        xs = data[lab]["hard_0"][2]
        leak.append(f"{min(xs) * 1e3:+.1f} to {max(xs) * 1e3:+.1f}" if xs else "none")
    ratios = damping_ratio_table(data, next(iter(columns.values())))
    return "\n".join(rows) + "\n\n" + " | ".join(leak) + "\n\n" + ratios


def main() -> None:
    base = mrvalve.load_design(ROOT / "configs" / "system" / "mr4s4.yaml")
    table = mrvalve.load_table(ROOT / "results" / "dual_coil_120")
    variants = models(base)
    spec = system_spec(base).strut
    annulus = gap_annulus(base)
    print(f"valve: gap {annulus.gap * 1e3:.3f} mm, mean radius {annulus.mean_radius * 1e3:.2f} mm, "
          f"w = {annulus.width * 1e3:.1f} mm, L = {annulus.length * 1e3:.0f} mm; strut Ø"
          f"{math.sqrt(4 * spec.piston_area / math.pi) * 1e3:.0f} mm, friction {spec.friction:g} N\n")
    print("## Viscosity at the valve's shear rates\n")
    print(viscosity_table(base) + "\n")
    print("## Valve ΔP\n")
    print(dp_table(variants, table, spec.piston_area) + "\n")
    print("## The 0.51 mm valve's off-state against this valve's lock\n")
    print(gap_ratio_table(variants, table) + "\n")
    print("## Strut F-v at x = 0 (±40 mm triangles)\n")
    columns = {"before": variants["before (eq. 2.5, 0.112 Pa·s, Yang's c)"],
               "eq. 19-21, no friction": variant(base, friction=0.0),
               f"shipped ({spec.friction:g} N)": base}
    print(strut_table(columns, table))


if __name__ == "__main__":
    main()
