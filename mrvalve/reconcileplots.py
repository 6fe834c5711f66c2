"""Before/after figures of a reconciliation: data, baseline and updated model, and the residuals."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .measured import CurrentStep, FieldCurve, FlowCurve, PressureStep
from .plots import finish_figure, pyplot
from .reconcile import Reconciliation
from .reconcilereport import UNITS
from .residuals import abscissa, observed


def reconcile_plots(rec: Reconciliation, folder: str | Path) -> list[Path]:
    """One PNG per measurement (top: data, baseline, updated model; bottom: residual/σ), plus gaps.png."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    plt = pyplot()
    written = [_measurement_plot(plt, rec, k, folder / f"fit_{Path(m.label).stem}.png")
               for k, m in enumerate(rec.measurements)]
    written.append(_gaps_plot(plt, rec, folder / "gaps.png"))
    return written


def _x(m) -> tuple[np.ndarray, str]:
    if isinstance(m, FlowCurve):
        return m.flow * 1e3, "flow (L/s)"
    if isinstance(m, FieldCurve):
        return abscissa(m), "coil current (A)"
    return m.t * 1e3, "t (ms)"


def _measurement_plot(plt, rec: Reconciliation, k: int, path: Path) -> Path:
    m = rec.measurements[k]
    unit, scale = UNITS[m.kind]
    x, xlabel = _x(m)
    y = observed(m) * scale
    before, after = rec.baseline.datasets[k].prediction * scale, rec.final.datasets[k].prediction * scale
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True, gridspec_kw={"height_ratios": [2.2, 1]})
    for rows, tag in _series(m):
        suffix = f" ({tag})" if tag else ""
        order = rows[np.argsort(x[rows], kind="stable")]
        top.plot(x[order], y[order], ".", ms=3, label=f"measured{suffix}")
        top.plot(x[order], before[order], "--", lw=1.2, label=f"baseline{suffix}")
        top.plot(x[order], after[order], "-", lw=1.4, label=f"reconciled{suffix}")
    noise = rec.noise[k] * scale
    for model, fit, name in ((before, rec.baseline, "baseline"), (after, rec.final, "reconciled")):
        bottom.plot(x, (model - y) / noise, ".", ms=3, label=f"{name}: RMS {fit.datasets[k].gap.normalised:.2f} σ")
    bottom.axhline(0.0, color="k", lw=0.6)
    if isinstance(m, CurrentStep | PressureStep) and np.all(m.t[1:] > 0):
        top.set_xscale("symlog", linthresh=1.0)
    top.set_ylabel({"dp_flow": "ΔP", "dp_step": "ΔP", "current_step": "current", "field": "gap |H|"}[m.kind]
                   + f" ({unit})")
    top.set_title(f"{m.label}: {rec.verdict[:90]}", fontsize=9)
    bottom.set_ylabel("(model − data)/σ")
    bottom.set_xlabel(xlabel)
    return finish_figure(plt, fig, [top, bottom], path)


def _series(m):
    if isinstance(m, FlowCurve):
        settings, index = np.unique(m.currents, axis=0, return_inverse=True)
        return [(np.nonzero(index.ravel() == j)[0], ", ".join(f"{i:.2g} A" for i in s)) for j, s in enumerate(settings)]
    return [(np.arange(len(observed(m))), "")]


def _gaps_plot(plt, rec: Reconciliation, path: Path) -> Path:
    labels = [m.label for m in rec.measurements]
    before = [d.gap.normalised for d in rec.baseline.datasets]
    after = [d.gap.normalised for d in rec.final.datasets]
    x = np.arange(len(labels))
    fig, ax = plt.subplots(figsize=(max(6, 1.3 * len(labels) + 2), 4.5))
    ax.bar(x - 0.2, before, 0.4, label=f"baseline (all: {rec.baseline.gap:.2f} σ)")
    ax.bar(x + 0.2, after, 0.4, label=f"with {', '.join(rec.final.effects) or 'no effect'} "
                                      f"(all: {rec.final.gap:.2f} σ)")
    ax.axhline(1.0, color="k", lw=0.8, ls=":", label="noise level")
    ax.set_xticks(x, labels, rotation=20, ha="right")
    ax.set_yscale("log")
    ax.set_ylabel("RMS residual / noise σ")
    return finish_figure(plt, fig, [ax], path)
