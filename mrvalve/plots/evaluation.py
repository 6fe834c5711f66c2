"""Figures of an evaluation: ΔP–Q curves with the target band, step responses, operating points on τy–H."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.units import BAR, LPS
from .figure import finish_figure, pyplot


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


def _dp_q_plot(plt, ev, spec, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for s in ev.states:
        ax.plot(s.flows / LPS, s.dp.total / BAR, marker=".", label=f"{s.state.name}")
    for req in spec.requirements:
        if req.kind != "dp_band":
            continue
        for side, (q, dp) in req.params.items():
            ax.plot(q / LPS, dp / BAR, "k--" if side == "upper" else "k-.", linewidth=1,
                    label=f"band {side} ({req.state})")
        if {"lower", "upper"} <= set(req.params):
            (ql, dl), (qu, du) = req.params["lower"], req.params["upper"]
            q = np.linspace(max(ql[0], qu[0]), min(ql[-1], qu[-1]), 50)
            ax.fill_between(q / LPS, np.interp(q, ql, dl) / BAR, np.interp(q, qu, du) / BAR, color="grey", alpha=0.15)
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
        a3.plot(t, st.field_dp / BAR, label=f"step {st.name}")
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
