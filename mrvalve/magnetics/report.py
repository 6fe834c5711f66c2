"""The `solve` summary: field, coil and saturation figures as plain data and text."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..base.units import MM2
from ..geometry.model import Coil, Geometry
from .solution import FieldSolution


def coil_figures(coil: Coil, current: float, flux_linkage: float, l_secant: float, l_incr: float) -> dict:
    """Electrical figures of one coil at `current` (SI units, current density in A/mm²)."""
    r = coil.resistance
    return {
        "current_A": current,
        "turns": coil.turns,
        "wire": coil.wire.label,
        "flux_linkage_Wb": flux_linkage,
        "inductance_secant_H": l_secant,
        "inductance_incremental_H": l_incr,
        "resistance_ohm": r,
        "time_constant_s": l_secant / (r + coil.source_resistance),
        "time_constant_incremental_s": l_incr / (r + coil.source_resistance),
        "supply_voltage_V": coil.supply_voltage,
        "steady_current_A": coil.steady_current,
        "current_density_wire_A_mm2": abs(current) / coil.wire.copper_area * MM2,
        "power_W": current**2 * r,
        "temperature_C": coil.temperature_c,
    }


def summary(geometry: Geometry, solution: FieldSolution) -> dict[str, Any]:
    """Everything `mrvalve solve` reports, as JSON-ready data (SI units)."""
    l_sec = solution.inductance_secant
    l_inc = np.diag(solution.inductance_incremental)
    coils = {}
    for k, coil in enumerate(geometry.coils):
        figures = coil_figures(coil, float(solution.currents[k]), float(solution.flux_linkage[k]),
                               float(l_sec[k]), float(l_inc[k]))
        winding_area = sum(geometry.visible(w.region).area for w in coil.windings)  # what later regions leave
        figures["current_density_winding_A_mm2"] = coil.turns * abs(figures["current_A"]) / winding_area * MM2
        coils[coil.name] = figures
    error = solution.error
    if error is not None:
        for k, name in enumerate(coils):
            coils[name]["flux_linkage_error_rel"] = error.flux_linkage[k]
    gap = {}
    for i, p in enumerate(solution.probes):
        gap[p.name] = {
            "mean_H_Apm": p.mean_h,
            "active_segments": [
                {"z0_mm": s.z0 * 1e3, "z1_mm": s.z1 * 1e3, "mean_H_Apm": s.mean_h}
                | ({} if error is None else {"mean_H_error_rel": error.segments[i][j]})
                for j, s in enumerate(p.segments)
            ],
            "profile": {
                "r_mm": (p.r * 1e3).tolist(),
                "z_mm": (p.z * 1e3).tolist(),
                "H_Apm": p.h.tolist(),
                "B_T": p.b.tolist(),
            },
        }
        if error is not None:
            gap[p.name]["mean_H_error_rel"] = error.probe_mean[i]
    saturation = {
        s.region: {
            "material": s.material,
            "B_peak_T": s.b_peak,
            "B_mean_T": s.b_mean,
            "B_p95_T": s.b_p95,
            "H_at_peak_Apm": s.h_peak,
            "mu_r_secant_at_peak": s.mu_r_secant_peak,
            "mu_r_differential_at_peak": s.mu_r_differential_peak,
            "B_knee_T": s.b_knee,
            "saturated_volume_fraction": s.saturated_fraction,
            "state": s.state,
        }
        for s in solution.saturation
    }
    info = solution.solver
    return {
        "valve": geometry.name,
        "currents_A": dict(zip(solution.coil_names, map(float, solution.currents), strict=True)),
        "gap": gap,
        "coils": coils,
        "inductance_matrix_H": solution.inductance_incremental.tolist(),
        "energy_J": solution.energy,
        "coenergy_J": solution.coenergy,
        "saturation": saturation,
        "solver": {
            "backend": info.backend,
            "grid_nodes": list(info.grid_shape),
            "mesh_triangles": info.elements,
            "unknowns": info.unknowns,
            "newton_iterations": info.iterations,
            "residual": info.residual,
            "wall_time_s": info.wall_time,
        },
    }


def summary_text(data: dict[str, Any]) -> str:
    """A readable multi-line rendering of `summary` for the terminal."""
    lines = [f"valve {data['valve']}   currents: "
             + ", ".join(f"{k} = {v:.4g} A" for k, v in data["currents_A"].items())]
    lines.append("")
    lines.append("gap field")
    for name, g in data["gap"].items():
        lines.append(f"  probe {name}: mean |H| = {g['mean_H_Apm'] / 1e3:8.2f} kA/m{_error(g)}")
        for s in g["active_segments"]:
            lines.append(
                f"    active z {s['z0_mm']:7.2f} … {s['z1_mm']:7.2f} mm: mean |H| = {s['mean_H_Apm'] / 1e3:8.2f} kA/m"
                f"{_error(s)}"
            )
    lines.append("")
    lines.append("coils               I (A)   λ (Wb-t)  L_sec (H)  L_inc (H)   R (Ω)  L/R (ms)  J (A/mm²)  P (W)")
    for name, c in data["coils"].items():
        lines.append(
            f"  {name:<16} {c['current_A']:7.4f}  {c['flux_linkage_Wb']:8.4f}  {c['inductance_secant_H']:9.4f}"
            f"  {c['inductance_incremental_H']:9.4f}  {c['resistance_ohm']:6.3f}  {c['time_constant_s'] * 1e3:8.2f}"
            f"  {c['current_density_wire_A_mm2']:9.2f}  {c['power_W']:6.2f}"
        )
        if "flux_linkage_error_rel" in c:
            lines.append(f"  {'':<16} λ{_error(c, 'flux_linkage_error_rel')}")
        if c["supply_voltage_V"] is not None:
            lines.append(f"  {'':<16} supply {c['supply_voltage_V']:g} V → steady {c['steady_current_A']:.4f} A")
    lines.append("")
    lines.append("steel saturation     B_peak (T)  B_95% (T)  B_mean (T)  μr_diff@peak  saturated vol.  state")
    for name, s in data["saturation"].items():
        lines.append(
            f"  {name:<18} {s['B_peak_T']:10.3f}  {s['B_p95_T']:9.3f}  {s['B_mean_T']:10.3f}"
            f"  {s['mu_r_differential_at_peak']:12.1f}"
            f"  {s['saturated_volume_fraction'] * 100:13.1f} %  {s['state']}"
        )
    sv = data["solver"]
    lines.append("")
    kind = {"fe": "P2 triangles", "femm": "first-order triangles"}.get(sv["backend"], "triangles")
    where = (f"mesh of {sv['mesh_triangles']} {kind}" if sv.get("mesh_triangles")
             else f"grid {sv['grid_nodes'][0]}×{sv['grid_nodes'][1]} nodes")
    steps = "FEMM solves (base and ±1 % currents)" if sv["backend"] == "femm" else "Newton iterations"
    lines.append(
        f"solver {sv['backend']}: {where}, "
        f"{sv['unknowns']} unknowns, {sv['newton_iterations']} {steps}, "
        f"residual {sv['residual']:.1e}, {sv['wall_time_s'] * 1e3:.0f} ms"
    )
    return "\n".join(lines)


def _error(figures: dict, key: str = "mean_H_error_rel") -> str:
    """" (±0.02 % discretisation)" from a figure's estimated relative error, or "" when none was estimated."""
    if key not in figures:
        return ""
    return f" (±{abs(figures[key]) * 100:.2g} % discretisation)"
