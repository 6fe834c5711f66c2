"""Figure of a transient run: coil currents, gap |H| and field-induced ΔP against time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..base.units import BAR, LPS
from ..magnetics.transient import TransientResult
from .figure import finish_figure, pyplot


def plot_transient(result: TransientResult, path: str | Path, log_time: bool = False) -> Path:
    """Three stacked panels against time (ms), the static L/R of each driven coil dotted.

    `log_time` puts time on a log axis, which shows a fast leakage-inductance
    rise and the slow flux diffusion in one picture.
    """
    plt = pyplot()
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    t = result.t * 1e3
    shown = slice(1, None) if log_time else slice(None)  # t = 0 has no place on a log axis
    for k, name in enumerate(result.coil_names):
        if name in result.driven or np.any(result.currents[:, k]):
            a1.plot(t[shown], result.currents[shown, k], label=f"i_{name}")
    for name, tau in result.l_over_r.items():
        a1.axvline(tau * 1e3, color="grey", linestyle=":", linewidth=0.9, label=f"L/R {name} {tau * 1e3:.1f} ms")
    a2.plot(t[shown], result.gap_h_active[shown] / 1e3, label="mean over the active segments")
    a2.plot(t[shown], result.gap_h_mean[shown] / 1e3, label="mean along the probe")
    a3.plot(t[shown], result.field_dp[shown] / BAR, label=f"at {result.flow / LPS:.3g} L/s")
    for ax in (a1, a2, a3):
        if result.t_off is not None:
            ax.axvline(result.t_off * 1e3, color="k", linestyle="--", linewidth=0.8, label="switch-off")
        if log_time:
            ax.set_xscale("log")
    a1.set_ylabel("coil current (A)")
    a2.set_ylabel("gap |H| (kA/m)")
    a3.set_ylabel("field-induced ΔP (bar)")
    a3.set_xlabel("time after the step (ms); dotted: static secant L/R")
    driven = ", ".join(result.driven) or "current sources"
    a1.set_title(f"{result.valve}: transient with eddy currents ({driven} switched on)")
    return finish_figure(plt, fig, [a1, a2, a3], Path(path))
