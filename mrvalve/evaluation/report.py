"""The `evaluate` report: JSON-ready data and terminal text (config units: L/s, bar, ms, kA/m)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..base.units import BAR
from ..magnetics.transient import TransientResult
from .evaluate import Evaluation
from .figures import step_quantities
from .stepmodel import TRANSIENT_DURATION


def evaluation_summary(ev: Evaluation) -> dict[str, Any]:
    """Everything `mrvalve evaluate` reports."""
    off = next((s for s in ev.states if not any(s.state.currents)), None)
    states = {}
    for s in ev.states:
        entry = {
            "currents_A": list(s.state.currents),
            "flow_lps": (s.flows * 1e3).tolist(),
            "dp_bar": (s.dp.total / BAR).tolist(),
            "dp_viscous_bar": (s.dp.viscous / BAR).tolist(),
            "dp_field_bar": (s.dp.field / BAR).tolist(),
            "gap_H_active_kApm": s.gap_h_active / 1e3,
            "gap_H_mean_kApm": s.gap_h_mean / 1e3,
            "power_W": s.power,
            "blocking_dp_bar": s.blocking_dp / BAR,
            "field_dp_profile_vs_mean_H": _profile_vs_mean(s),
            "field_saturation_flow_lps": s.saturation_flow * 1e3,
        }
        if off is not None and s is not off:
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = s.dp.total / off.dp.total
            entry["dynamic_range"] = [float(x) if np.isfinite(x) else None for x in ratio]  # None at Q = 0
        states[s.state.name] = entry
    steps = {
        st.name: {
            "voltages_V": st.voltages,
            **step_quantities(st),
        }
        for st in ev.steps
    }
    return {
        "valve": ev.valve,
        "annulus": {"gap_mm": ev.annulus.gap * 1e3, "mean_radius_mm": ev.annulus.mean_radius * 1e3,
                    "length_mm": ev.annulus.length * 1e3},
        "states": states,
        "responses": steps,
        "requirements": [r.row() for r in ev.requirements],
        "feasible": ev.feasible,
        "score": ev.score,
    }


def _profile_vs_mean(s) -> float | None:
    """Field ΔP at the blocking flow from the |H| profile relative to that from the probe's mean |H| (0 = same)."""
    return None if s.field_dp_uniform == 0 else s.blocking_field_dp / s.field_dp_uniform - 1.0


def evaluation_text(data: dict[str, Any]) -> str:
    """Readable rendering of `evaluation_summary`."""
    a = data["annulus"]
    lines = [f"valve {data['valve']}: gap {a['gap_mm']:.3f} mm at mean radius {a['mean_radius_mm']:.2f} mm, "
             f"{a['length_mm']:.1f} mm long", ""]
    lines.append("state            currents (A)        gap |H| poles  blocking ΔP  power   field ΔP saturates")
    for name, s in data["states"].items():
        cur = ", ".join(f"{i:.3g}" for i in s["currents_A"])
        lines.append(f"  {name:<14} {cur:<19} {s['gap_H_active_kApm']:8.1f} kA/m  {s['blocking_dp_bar']:8.2f} bar"
                     f"  {s['power_W']:5.1f} W  above {s['field_saturation_flow_lps']:.3g} L/s")
    lines.append("")
    first = next(iter(data["states"].values()))
    flows = first["flow_lps"]
    picks = sorted({0, len(flows) // 4, len(flows) // 2, len(flows) - 1})
    lines.append("ΔP (bar) at flow (L/s): " + "  ".join(f"{flows[k]:>7.3g}" for k in picks))
    for name, s in data["states"].items():
        lines.append(f"  {name:<21} " + "  ".join(f"{s['dp_bar'][k]:>7.2f}" for k in picks))
    lines.append("")
    lines.append("step response        L/R (ms)  current t63/t95 (ms)  gap H t63/t95 (ms)  field ΔP t63/t95 (ms)")
    for name, r in data["responses"].items():
        def pair(sig: str, r=r) -> str:
            vals = [r[f"{sig}_t63_ms"], r[f"{sig}_t95_ms"]]
            return " / ".join("   —*" if v is None else f"{v:5.1f}" for v in vals)

        lr = "n/a" if r["L_over_R_ms"] is None else f"{r['L_over_R_ms']:.1f}"  # one coil's L/R only
        lines.append(f"  {name:<18} {lr:>8}  {pair('current'):>20}  {pair('field'):>18}  {pair('pressure'):>21}")
    if any(v is None for r in data["responses"].values() for k, v in r.items() if "_t" in k):
        lines.append("  * not reached within the simulated run (lumped: until the currents settle; "
                     f"transient: {TRANSIENT_DURATION:g} s)")
    if data["requirements"]:
        lines.append("")
        lines.append("requirement                                                   value      bound   margin")
        for r in data["requirements"]:
            flag = "pass" if r["passed"] else "FAIL"
            lines.append(f"  {flag} {r['description'][:54]:<54} {r['value']:9.3g} {r['bound']:9.3g} {r['unit']:<5}"
                         f" {r['margin']:+7.1%}")
    lines.append("")
    lines.append(f"feasible: {'yes' if data['feasible'] else 'no'}   score (smallest margin): {data['score']:+.3f}")
    return "\n".join(lines)


# -- transient runs (mrvalve transient) ---------------------------------------------------------------
def _ms(value: float) -> float | None:
    """Seconds to ms; nan (a level not reached in the run) to None."""
    return None if value != value else value * 1e3


def transient_summary(result: TransientResult, voltages: dict[str, float]) -> dict[str, Any]:
    """The figures of a transient run (`mrvalve transient --json`): times in ms, fields in kA/m."""
    return {
        "valve": result.valve,
        "voltages_V": voltages,
        "times_ms": {k: [_ms(v) for v in pair] for k, pair in result.times.items()},
        "off_times_ms": {k: [_ms(v) for v in pair] for k, pair in result.off_times.items()},
        "L_over_R_ms": {k: v * 1e3 for k, v in result.l_over_r.items()},
        "steady_currents_A": dict(zip(result.coil_names, map(float, result.steady_currents), strict=True)),
        "steady_gap_H_kApm": result.steady_gap_h / 1e3,
        "energy_imbalance": result.energy.imbalance,
        "steps": result.steps,
        "newton_iterations": result.newton_iterations,
        "wall_time_s": result.wall_time,
    }


def transient_text(result: TransientResult, data: dict[str, Any], duration: float) -> str:
    """`transient_summary` as the text `mrvalve transient` prints; `duration` is the run's length (s)."""
    drives = ", ".join(f"{k} at {v:g} V" for k, v in data["voltages_V"].items())
    lines = [f"{result.valve}: switch-on of {drives}, {result.steps} steps in {result.wall_time:.1f} s"]
    missed = False
    for key, (t63, t95) in data["times_ms"].items():
        fmt = [("—*" if v is None else f"{v:.2f}") for v in (t63, t95)]
        missed |= None in (t63, t95)
        lines.append(f"  {key:<16} t63 {fmt[0]:>9} ms   t95 {fmt[1]:>9} ms")
    if missed:
        lines.append(f"  * not reached within the {duration * 1e3:g} ms run; give a longer --duration")
    lines += [f"  static L/R of {coil}: {lr:.2f} ms" for coil, lr in data["L_over_R_ms"].items()]
    lines.append(f"  energy balance: {data['energy_imbalance']:.1e} of the source energy")
    return "\n".join(lines)
