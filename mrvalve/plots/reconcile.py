"""Before/after figures of a reconciliation: data, baseline and updated model, and the residuals."""

from __future__ import annotations

from dataclasses import replace
from functools import singledispatch
from pathlib import Path

import numpy as np

from ..reconcile.fit import Reconciliation, sensor_readings
from ..reconcile.forward import Forward, build
from ..reconcile.measured import FieldCurve, FlowCurve, Measurement, Static, Step
from ..reconcile.noise import HUBER, abscissa, nominal_settings, observed
from .figure import finish_figure, pyplot

DENSE = 300  # model samples per curve


def reconcile_plots(rec: Reconciliation, folder: str | Path, cache_dir=None) -> list[Path]:
    """One PNG per measurement (top: data, baseline and updated model as curves; bottom: residual/σ), gaps.png."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    plt = pyplot()
    dense = [_dense(m) for m in rec.measurements]
    curves = {}
    for name, fit in (("baseline", rec.baseline), ("reconciled", rec.final)):
        valve = build(fit.raw)
        model = Forward(valve.design, dense, cache_dir).predict(valve)
        curves[name] = sensor_readings(fit.effects, fit.values, dense, model)
    written = [_measurement_plot(plt, rec, k, dense[k], {n: c[k] for n, c in curves.items()},
                                 folder / f"fit_{Path(m.label).stem}.png")
               for k, m in enumerate(rec.measurements)]
    written.append(_gaps_plot(plt, rec, folder / "gaps.png"))
    return written


@singledispatch
def _dense(m: Measurement) -> Measurement:
    """The same measurement on a fine grid (values zero): where the model curves are drawn."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@_dense.register
def _(m: Step) -> Measurement:
    first = m.t[m.t > 0][0] if np.any(m.t > 0) else m.t[-1] * 1e-3
    t = np.unique(np.concatenate([[0.0], np.geomspace(min(first, m.t[-1] * 1e-3), m.t[-1], DENSE)]))
    zeros = np.zeros(len(t))
    return replace(m, t=t, lines=zeros, **{m.values_field: zeros})


@_dense.register
def _(m: FlowCurve) -> Measurement:
    x, currents = _grid(m, lambda group, x: m.currents[group[0]])
    return replace(m, flow=x, dp=np.zeros(len(x)), currents=np.array(currents), lines=np.zeros(len(x)))


@_dense.register
def _(m: FieldCurve) -> Measurement:
    x, rows = _grid(m, lambda group, x: m.currents[group[np.argmax(x)]])
    varying = m.varied
    currents = np.array(rows, dtype=float)
    scale = np.where(currents[:, varying] != 0, x / np.where(currents[:, varying] != 0, currents[:, varying], 1), 0)
    currents = currents * scale[:, None]
    return replace(m, currents=currents, h=np.zeros(len(x)), lines=np.zeros(len(x)))


def _grid(m: Static, base) -> tuple[np.ndarray, list[np.ndarray]]:
    """(x, currents) of DENSE // 3 points from min(0, x) to max x per series, at the currents `base(group, x)`."""
    rows = []
    for group, _ in _series(m):
        x = abscissa(m)[group]
        grid = np.linspace(min(0.0, x.min()), x.max(), DENSE // 3)
        currents = base(group, x)
        for value in grid:
            rows.append((value, currents))
    return np.array([r[0] for r in rows]), [r[1] for r in rows]


@singledispatch
def _x(m: Measurement) -> tuple[np.ndarray, str, bool]:
    """(x of the points in plot units, axis label, whether the axis is logarithmic)."""
    raise TypeError(f"not a measurement: {type(m).__name__}")


@_x.register
def _(m: FlowCurve) -> tuple[np.ndarray, str, bool]:
    return m.flow * 1e3, "flow (L/s)", False


@_x.register
def _(m: FieldCurve) -> tuple[np.ndarray, str, bool]:
    return abscissa(m), "coil current (A)", False


@_x.register
def _(m: Step) -> tuple[np.ndarray, str, bool]:
    return m.t * 1e3, "t (ms)", True


def _measurement_plot(plt, rec: Reconciliation, k: int, dense: Measurement, curves: dict, path: Path) -> Path:
    m = rec.measurements[k]
    unit, scale = m.unit, m.scale
    x, xlabel, log = _x(m)
    xd, _, _ = _x(dense)
    y = observed(m) * scale
    before, after = rec.baseline.datasets[k].prediction * scale, rec.final.datasets[k].prediction * scale
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 7), sharex=True, gridspec_kw={"height_ratios": [2.2, 1]})
    for (rows, tag), (rows_d, _) in zip(_series(m), _series(dense), strict=True):
        suffix = f" ({tag})" if tag else ""
        order = rows_d[np.argsort(xd[rows_d], kind="stable")]
        line = top.plot(x[rows], y[rows], "o", ms=3, label=f"measured{suffix}")[0]
        top.plot(xd[order], curves["baseline"][order] * scale, "--", lw=1.1, color=line.get_color(),
                 label=f"baseline{suffix}")
        top.plot(xd[order], curves["reconciled"][order] * scale, "-", lw=1.5, color=line.get_color(),
                 label=f"reconciled{suffix}")
    noise = rec.noise[k] * scale
    for model, fit, name in ((before, rec.baseline, "baseline"), (after, rec.final, "reconciled")):
        bottom.plot(x, (model - y) / noise, ".", ms=3, label=f"{name}: RMS {fit.datasets[k].gap.normalised:.2f} σ")
    _discrepancy(bottom, m, x, (after - y) / noise, log)
    for region in rec.final.datasets[k].regions:
        span = x[list(region.rows)]
        bottom.axvspan(span.min(), span.max(), color="tab:red", alpha=0.12, lw=0)
    bottom.axhline(0.0, color="k", lw=0.6)
    if log:
        top.set_xscale("log")
        top.set_xlim(xd[xd > 0][0], xd[-1])
    top.set_ylabel(f"{m.what} ({unit})")
    top.set_title(f"{m.label}: {rec.verdict[:90]}", fontsize=9)
    bottom.set_ylabel("(model − data)/σ")
    bottom.legend(fontsize=7, loc="best")
    bottom.set_xlabel(xlabel)
    return finish_figure(plt, fig, [top, bottom], path)


def _discrepancy(ax, m: Measurement, x: np.ndarray, whitened: np.ndarray, log: bool) -> None:
    """The shape of what the reconciled model leaves, per series: a smoothing spline (GCV) of its residual/σ,
    against log x for steps; red bands are the systematic regions that remain."""
    from scipy.interpolate import make_smoothing_spline

    for j, (rows, _) in enumerate(_series(m)):
        xs = np.log(np.maximum(x[rows], 1e-9)) if log else x[rows]
        order = np.argsort(xs, kind="stable")
        xs, r = xs[order], np.clip(whitened[rows][order], -HUBER, HUBER)
        keep = np.concatenate([[True], np.diff(xs) > 0])
        if keep.sum() < 5:
            continue
        spline = make_smoothing_spline(xs[keep], r[keep])
        grid = np.linspace(xs[keep][0], xs[keep][-1], 200)
        ax.plot(np.exp(grid) if log else grid, spline(grid), "-", color="tab:red", lw=1.2,
                label="what is left (smoothed)" if j == 0 else None)


@singledispatch
def _series(m: Measurement) -> list[tuple[np.ndarray, str]]:
    """(row indices, legend tag) of each curve drawn for `m`."""
    return [(np.arange(len(observed(m))), "")]


@_series.register
def _(m: FlowCurve) -> list[tuple[np.ndarray, str]]:
    settings, index = nominal_settings(m)
    return [(np.nonzero(index.ravel() == j)[0], ", ".join(f"{i:.2g} A" for i in s)) for j, s in enumerate(settings)]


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
