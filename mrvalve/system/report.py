"""What `mrvalve strut` and `mrvalve ride` print: JSON-ready summaries (engineer's units) and their text."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..base.units import BAR, MM
from .quarter_car import NOT_CONVERGED, Ride, RideErrors, RideFigures
from .spec import StrutSpec
from .strut import StrutCharacterisation, StrutRun, force_velocity
from .valve_flow import beyond_map

LITRE = 1e-3  # m³


def strut_summary(char: StrutCharacterisation, spec: StrutSpec) -> dict[str, Any]:
    """The strut's statics, and per setting its F–v points (kN at x = 0), F at ±amplitude and leak onsets."""
    large, small = spec.static_volumes()
    settings = {}
    for name in dict.fromkeys(r.setting for r in char.runs):
        v, comp, ext = force_velocity(char, name)
        runs = [r for r in char.runs if r.setting == name]
        settings[name] = {
            "velocity_mm_s": (v / MM).tolist(),
            "force_compression_kN": (comp / 1e3).tolist(),
            "force_extension_kN": (ext / 1e3).tolist(),
            "force_range_kN": [[float(r.force.min() / 1e3), float(r.force.max() / 1e3)] for r in runs],
            "loop_energy_J": [loop_energy(r, char.amplitude) for r in runs],
            "leaks": [{"velocity_mm_s": r.velocity / MM, "path": leak.path, "x_mm": leak.x / MM,
                       "p_strut_bar": leak.p_strut / BAR, "yield_bar": leak.yield_pressure / BAR}
                      for r in runs for leak in r.leak],
        }
    return {
        "piston_diameter_mm": float(np.sqrt(4 * spec.piston_area / np.pi) / MM),
        "static_load_kN": spec.static_load / 1e3,
        "static_pressure_bar": spec.static_pressure / BAR,
        "static_gas_L": {"large": large / LITRE, "small": small / LITRE},
        "amplitude_mm": char.amplitude / MM,
        "settings": settings,
    }


def strut_warnings(char: StrutCharacterisation, spec: StrutSpec) -> list[str]:
    """At most one line each, at the worst run: a flow beyond the valve map (ΔP extrapolated), a strut
    pressure below 0 bar absolute (the oil would cavitate; the model has no cavitation)."""
    if not char.runs:
        return []
    peak = max(char.runs, key=lambda r: float(np.max(np.abs(r.flow))) if r.flow.size else 0.0)
    low = min(char.runs, key=lambda r: float(np.nanmin(r.p_strut)) if r.p_strut.size else 0.0)
    beyond = [r for r in char.runs if r.flow.size and float(np.max(np.abs(r.flow))) > spec.max_flow]
    others = f" (and {len(beyond) - 1} other run{'s' if len(beyond) > 2 else ''})" if len(beyond) > 1 else ""
    line = beyond_map(float(np.max(np.abs(peak.flow))) if peak.flow.size else 0.0, spec.max_flow,
                      f"strut {peak.setting} at {peak.velocity / MM:g} mm/s{others}")
    return ([line] if line else []) + _cavitation(f"strut {low.setting} at {low.velocity / MM:g} mm/s", low.p_strut)




def ride_warnings(case: str, ride: Ride, spec: StrutSpec, figures: RideFigures | None = None,
                  errors: RideErrors | None = None) -> list[str]:
    """The same checks on a ride: its strut flow A_p·ẋ beyond the valve map, a pressure below 0 bar absolute;
    with its `figures`, a travel past the stroke the stops allow; with its `errors`, a run that did not converge."""
    what = f"ride {case}"
    rate = np.diff(ride.travel) * ride.rate if ride.travel.size > 1 else np.zeros(1)
    line = beyond_map(spec.piston_area * float(np.max(np.abs(rate))), spec.max_flow, what)
    out = ([line] if line else []) + _cavitation(what, ride.p_strut)
    stroke = max((s.limit for s in (spec.stops.bump, spec.stops.rebound) if s is not None), default=math.inf)
    if figures is not None and figures.travel_max > stroke:
        out.append(f"{what}: the strut travels {figures.travel_max / MM:.4g} mm from its static position, past its "
                   f"stroke of {stroke / MM:g} mm (the stops are solid there)")
    if errors is not None and not errors.converged:
        worst = max(errors.relative, key=errors.relative.get)
        out.append(f"{what}: not converged: {worst} differs by {errors.relative[worst]:.1%} between runs at "
                   f"tolerances ten apart (bound {NOT_CONVERGED:.0%}); the case is chaotic (stop impacts, "
                   "lift-offs), so its figures are not a property of the design")
    return out


def _cavitation(what: str, pressure: np.ndarray) -> list[str]:
    low = float(np.nanmin(pressure)) if pressure.size and not np.all(np.isnan(pressure)) else 0.0
    if low >= 0.0:
        return []
    return [f"{what}: the strut pressure falls to {low / BAR:.4g} bar absolute, below the bound of 0 bar (the oil "
            "would cavitate and the model has no cavitation): its forces there are not physical"]


def loop_energy(run: StrutRun, amplitude: float) -> float:
    """J dissipated over the run's last full cycle: ∮ F dx (the area of its F–x loop)."""
    cycle = 4.0 * amplitude / run.velocity  # s
    last = run.t >= run.t[-1] - cycle * (1.0 + 1e-9)
    f, x = run.force[last], run.x[last]
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))


def strut_text(data: dict[str, Any]) -> str:
    """Readable rendering of `strut_summary`."""
    gas = data["static_gas_L"]
    lines = [f"strut Ø{data['piston_diameter_mm']:.1f} mm: static load {data['static_load_kN']:.2f} kN at "
             f"{data['static_pressure_bar']:.1f} bar; static gas {gas['large']:.3f} L (large), "
             f"{gas['small']:.3f} L (small); triangles of ±{data['amplitude_mm']:g} mm", "",
             "setting        v (mm/s):  F at x = 0, compression / extension (kN)      leak onset"]
    for name, s in data["settings"].items():
        pairs = "  ".join(f"{v:g}: {c:+.2f}/{e:+.2f}" for v, c, e in
                          zip(s["velocity_mm_s"], s["force_compression_kN"], s["force_extension_kN"], strict=True))
        first = min(s["leaks"], key=lambda k: k["velocity_mm_s"], default=None)
        leak = "–" if first is None else (f"{first['path']} at {first['x_mm']:+.1f} mm, {first['p_strut_bar']:.1f} bar "
                                         f"({first['velocity_mm_s']:g} mm/s)")
        lines.append(f"  {name:<12} {pairs}   {leak}")
    return "\n".join(lines)


def ride_summary(case: str, ride: Ride, figures: RideFigures, errors: RideErrors | None = None) -> dict[str, Any]:
    """One ride case's figures in engineer's units, with their estimated integration errors (relative)."""
    out = {
        "case": case,
        "road": ride.road,
        "duration_s": float(ride.t[-1]),
        "acc_rms_m_s2": figures.acc_rms,
        "wb_rms_m_s2": figures.wb_rms,
        "wk_rms_m_s2": figures.wk_rms,
        "travel_rms_mm": figures.travel_rms / MM,
        "travel_max_mm": figures.travel_max / MM,
        "tyre_load_rms_N": figures.tyre_load_rms,
        "tyre_lift_off": ride.lift_off,
        "lift_off_s": figures.lift_off_time,
        "stop_contacts": figures.stop_contacts,
        "stop_time_s": figures.stop_time,
        "stop_force_max_N": figures.stop_force_max,
        "tolerance": ride.tolerance,
        "steps": ride.steps,
        "events": len(ride.events),
    }
    if errors is not None:
        out["converged"] = errors.converged
        out["error_rel"] = dict(errors.relative)
    return out


def ride_text(rows: list[dict[str, Any]]) -> str:
    """A table of ride cases (`ride_summary` rows), each figure with its estimated integration error."""
    lines = [f"road {rows[0]['road']}, {rows[0]['duration_s']:g} s (tolerance {rows[0]['tolerance']:g}; "
             "± the difference to a run at ten times it)", "",
             "case                     Wb RMS        Wk RMS (m/s²)   travel RMS / max (mm)       tyre load RMS (N)"
             "   stops, lift-off"]
    for r in rows:
        err = r.get("error_rel", {})
        if not r.get("converged", True):
            lines.append(f"  {r['case']:<22} not converged: runs at tolerances ten apart differ by up to "
                         f"{max(err.values()):.0%} (a chaotic case: stop impacts, lift-offs)")
            continue

        events = f"{r['stop_contacts']} contacts ({r['stop_time_s']:.2f} s, ≤ {r['stop_force_max_N'] / 1e3:.1f} kN)" \
            if r["stop_contacts"] else "no stop contact"
        lift = f", off the road {r['lift_off_s']:.2f} s" if r["tyre_lift_off"] else ""
        travel = f"{_cell(err, 'travel_rms', r['travel_rms_mm'], '6.2f')} / " \
                 f"{_cell(err, 'travel_max', r['travel_max_mm'], '6.1f')}"
        lines.append(f"  {r['case']:<22} {_cell(err, 'wb_rms', r['wb_rms_m_s2'], '6.3f'):<14}"
                     f"{_cell(err, 'wk_rms', r['wk_rms_m_s2'], '6.3f'):<16}{travel:<28}"
                     f"{_cell(err, 'tyre_load_rms', r['tyre_load_rms_N'], '7.0f'):<18}{events}{lift}")
    return "\n".join(lines)


def _cell(errors: dict[str, float], key: str, value: float, fmt: str) -> str:
    """A figure and its estimated integration error (± %)."""
    e = errors.get(key)
    return f"{value:{fmt}}" + (f" ±{_percent(e)}" if e is not None else "")


def _percent(rel: float) -> str:
    return f"{100 * rel:.2g} %" if rel >= 1e-4 else "<0.01 %"
