"""Figures: the FEMM-style field map and the gap field profile."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely

from ..geometry.model import Geometry
from ..magnetics.solution import FieldSolution


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def field_map(geometry: Geometry, solution: FieldSolution, path: str | Path, zoom: bool = True) -> Path:
    """|B| colour map over the r–z half-section with flux lines, outlines and the gap profile.

    Flux lines are contours of ψ = r·Aφ (equal flux between neighbours);
    `zoom` crops the map to the valve instead of the whole solution box.
    """
    if solution.field is None:
        raise ValueError("this solution carries no field map (backend without grid output)")
    plt = pyplot()
    fm = solution.field
    fig, (ax, axp) = plt.subplots(1, 2, figsize=(12, 7), gridspec_kw={"width_ratios": [1.25, 1]})
    r_mm, z_mm = fm.r * 1e3, fm.z * 1e3
    mesh = ax.pcolormesh(r_mm, z_mm, fm.b, cmap="turbo", shading="flat", vmin=0.0,
                         vmax=max(float(np.percentile(fm.b, 99.9)), 1e-6))
    fig.colorbar(mesh, ax=ax, label="|B| (T)", shrink=0.85)
    levels = np.linspace(fm.psi.min(), fm.psi.max(), 26)[1:-1]
    if np.ptp(fm.psi) > 0:
        ax.contour(r_mm, z_mm, fm.psi, levels=levels, colors="k", linewidths=0.6)
    for _region, poly in geometry.effective_polygons():
        for part in getattr(poly, "geoms", [poly]):
            if part.is_empty or part.geom_type != "Polygon":
                continue
            xy = shapely.get_coordinates(part.exterior) * 1e3
            ax.plot(xy[:, 0], xy[:, 1], color="white", linewidth=0.8)
    for p in geometry.probes:
        ax.plot([p.r0 * 1e3, p.r1 * 1e3], [p.z0 * 1e3, p.z1 * 1e3], "m--", linewidth=1.0)
    if zoom:
        r_max, z_min, z_max = geometry.device_extent()
        pad = 0.08 * max(r_max, z_max - z_min) * 1e3
        ax.set_xlim(0, r_max * 1e3 + pad)
        ax.set_ylim(z_min * 1e3 - pad, z_max * 1e3 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("r (mm)")
    ax.set_ylabel("z (mm)")
    currents = ", ".join(f"{n} {i:.3g} A" for n, i in zip(solution.coil_names, solution.currents, strict=True))
    ax.set_title(f"{geometry.name}: |B| and flux lines ({currents})")

    for p in solution.probes:
        axp.plot(p.h / 1e3, p.z * 1e3, label=f"{p.name}: mean {p.mean_h / 1e3:.1f} kA/m")
        for s in p.segments:
            axp.axhspan(s.z0 * 1e3, s.z1 * 1e3, color="tab:orange", alpha=0.15)
            axp.plot([s.mean_h / 1e3] * 2, [s.z0 * 1e3, s.z1 * 1e3], "k:", linewidth=1)
    axp.set_xlabel("|H| along probe (kA/m)")
    axp.set_ylabel("z (mm)")
    axp.set_title("gap field (shaded: active segments, dotted: their mean)")
    axp.grid(alpha=0.3)
    axp.legend(loc="best", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def evaluation_plots(evaluation, spec, folder: str | Path) -> list[Path]:
    """ΔP–Q curves with the target band, step responses, and operating points on τy–H (PNG files)."""
    plt = pyplot()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = [_dp_q_plot(plt, evaluation, spec, folder / "dp_q.png"),
             _yield_plot(plt, evaluation, spec, folder / "yield_stress.png")]
    if evaluation.steps:
        paths.append(_step_plot(plt, evaluation, folder / "step_response.png"))
    return paths


def finish_figure(plt, fig, axes, path: Path) -> Path:
    """Grid and legend on every axis, then save (130 dpi) and close."""
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def _dp_q_plot(plt, ev, spec, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for s in ev.states:
        ax.plot(s.flows * 1e3, s.dp.total / 1e5, marker=".", label=f"{s.state.name}")
    for req in spec.requirements:
        if req.kind != "dp_band":
            continue
        for side, (q, dp) in req.params.items():
            ax.plot(q * 1e3, dp / 1e5, "k--" if side == "upper" else "k-.", linewidth=1,
                    label=f"band {side} ({req.state})")
        if {"lower", "upper"} <= set(req.params):
            (ql, dl), (qu, du) = req.params["lower"], req.params["upper"]
            q = np.linspace(max(ql[0], qu[0]), min(ql[-1], qu[-1]), 50)
            ax.fill_between(q * 1e3, np.interp(q, ql, dl) / 1e5, np.interp(q, qu, du) / 1e5, color="grey", alpha=0.15)
    ax.set_xlabel("flow Q (L/s)")
    ax.set_ylabel("pressure drop ΔP (bar)")
    ax.set_title(f"{ev.valve}: ΔP–Q per coil state ({spec.hydraulics.model} model)")
    return finish_figure(plt, fig, [ax], path)


def _step_plot(plt, ev, path: Path) -> Path:
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for st in ev.steps:
        t = st.response.t * 1e3
        for k, name in enumerate(st.response.coil_names):
            if name in st.response.driven:
                a1.plot(t, st.response.currents[:, k], label=f"step {st.name}: i_{name}")
        a2.plot(t, st.gap_h / 1e3, label=f"step {st.name}")
        a3.plot(t, st.field_dp / 1e5, label=f"step {st.name}")
        if np.isfinite(st.l_over_r):
            a1.axvline(st.l_over_r * 1e3, color="grey", linestyle=":", linewidth=0.8)
    a1.set_ylabel("coil current (A)")
    a2.set_ylabel("gap |H| over poles (kA/m)")
    a3.set_ylabel("field-induced ΔP (bar)")
    a3.set_xlabel("time after the supply step (ms); dotted: secant L/R")
    a1.set_title(f"{ev.valve}: voltage-step response (nonlinear, coupled λ(i) from the table)")
    return finish_figure(plt, fig, [a1, a2, a3], path)


def _yield_plot(plt, ev, spec, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7, 5))
    top = max([s.gap_h_active for s in ev.states if np.isfinite(s.gap_h_active)] + [300e3]) * 1.3
    h = np.linspace(0, top, 300)
    ax.plot(h / 1e3, spec.fluid.yield_stress(h) / 1e3, "k-", label="τy(H)")
    for s in ev.states:
        if s.gap_h_active > 0:
            tau = float(spec.fluid.yield_stress(np.array([s.gap_h_active]))[0])
            ax.plot(s.gap_h_active / 1e3, tau / 1e3, "o", label=f"{s.state.name}: {s.gap_h_active / 1e3:.0f} kA/m")
    ax.set_xlabel("gap |H| over the poles (kA/m)")
    ax.set_ylabel("yield stress τy (kPa)")
    ax.set_title(f"{ev.valve}: operating points on the fluid's τy–H curve")
    return finish_figure(plt, fig, [ax], path)
