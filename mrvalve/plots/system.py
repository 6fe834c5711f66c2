"""Figures of the suspension system: the strut's characterisation (thesis Figs. 6.9–6.13) and quarter-car rides
(Figs. 7.1–7.17). SI in, plotted in mm, mm/s, kN, bar, L, m/s² and Hz."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..base.errors import MrvalveError
from ..base.units import BAR, MM
from ..system.comfort import psd, transmissibility, weighted, weighting_gain
from ..system.quarter_car import Ride, RideFigures, ride_figures
from ..system.spec import LITRE
from ..system.strut import StrutCharacterisation, StrutRun, force_velocity
from .figure import finish_figure, pyplot

KN = 1e3  # N per kN
ACCUMULATOR_SETTINGS = ("soft_0", "medium_0", "hard_0", "lock")  # thesis Fig. 6.9
GAS_STYLES = ("--", "-.", ":")
LEAK_MARKERS = {"large": "x", "small": "+"}
FREQUENCY_RANGE = (0.3, 50.0)  # Hz shown on the frequency axes (capped at the Nyquist frequency)
EXCITED = 1e-6  # transmissibility is drawn where the road's PSD exceeds this fraction of its peak
WEIGHT_STYLES = {"Wb": "k--", "Wk": "k:"}


def setting_group(name: str) -> str:
    """The Table 6.1 group of a setting name: soft_30 → soft, lock → lock, large_coils → large_coils."""
    head, _, tail = name.rpartition("_")
    return head if head and tail.isdigit() else name


def _groups(char: StrutCharacterisation) -> dict[str, list[str]]:
    """Setting names by group, in the characterisation's order."""
    out: dict[str, list[str]] = {}
    for run in char.runs:
        names = out.setdefault(setting_group(run.setting), [])
        if run.setting not in names:
            names.append(run.setting)
    return out


def _grid(plt, n: int, cols: int, size: tuple[float, float], **kw):
    """A figure of n panels in rows of `cols`, the unused panels hidden: (fig, list of n axes)."""
    cols = max(1, min(n, cols))
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(size[0] * cols, size[1] * rows), squeeze=False, **kw)
    flat = list(axes.flat)
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


# -- the strut --------------------------------------------------------------------------------------------------
def strut_plots(char: StrutCharacterisation, folder: str | Path, velocity: float | None = None) -> list[Path]:
    """Force–displacement per setting group, force–velocity, and accumulator states (PNG files).

    Writes strut_force_displacement_<group>.png (one per group present), strut_force_velocity.png and
    strut_accumulators.png (soft_0, medium_0, hard_0, lock where run, at `velocity` m/s: default the
    middle of their common velocities).
    """
    if not char.runs:
        raise MrvalveError("strut plots: the characterisation holds no runs")
    shown, v = _accumulator_choice(char, velocity)
    plt = pyplot()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    groups = _groups(char)
    paths = [_force_displacement_plot(plt, char, g, names, folder / f"strut_force_displacement_{g}.png")
             for g, names in groups.items()]
    paths.append(_force_velocity_plot(plt, char, groups, folder / "strut_force_velocity.png"))
    paths.append(_accumulator_plot(plt, char, shown, v, folder / "strut_accumulators.png"))
    return paths


def _runs(char: StrutCharacterisation, setting: str) -> list[StrutRun]:
    return sorted((r for r in char.runs if r.setting == setting), key=lambda r: r.velocity)


def _force_displacement_plot(plt, char: StrutCharacterisation, group: str, names: list[str], path: Path) -> Path:
    fig, axes = _grid(plt, len(names), 2, (6.5, 4.6), sharex=True, sharey=True)
    for ax, name in zip(axes, names, strict=True):
        lo, hi = _force_displacement_axis(ax, char, name)
        _gas_curves(ax, char)
        pad = 0.08 * max(hi - lo, 1e-3)
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_title(name)
        ax.set_xlabel("compression x (mm)")
        ax.set_ylabel("strut force F (kN)")
    fig.suptitle(f"strut force–displacement, {group} settings\n(black: ideal gas of each effective volume)",
                 fontsize=10)
    return finish_figure(plt, fig, axes, path)


def _force_displacement_axis(ax, char: StrutCharacterisation, name: str) -> tuple[float, float]:
    """One line per velocity, the leak onsets marked; returns the force range drawn (kN)."""
    lo, hi = math.inf, -math.inf
    shown: set[str] = set()
    for run in _runs(char, name):
        (line,) = ax.plot(run.x / MM, run.force / KN, linewidth=1, label=f"{run.velocity / MM:g} mm/s")
        lo, hi = min(lo, float(run.force.min()) / KN), max(hi, float(run.force.max()) / KN)
        for leak in run.leak:
            k = int(np.argmin(np.abs(run.t - leak.t)))
            label = None if leak.path in shown else f"leak onset, {leak.path} path"
            shown.add(leak.path)
            ax.plot(leak.x / MM, run.force[k] / KN, LEAK_MARKERS.get(leak.path, "o"), color=line.get_color(),
                    markersize=9, markeredgewidth=1.8, label=label)
    return lo, hi


def _gas_curves(ax, char: StrutCharacterisation) -> None:
    for curve, style in zip(char.gas_curves, GAS_STYLES * len(char.gas_curves), strict=False):
        ok = np.isfinite(curve.force) & (curve.force > 0)
        ax.plot(curve.x[ok] / MM, curve.force[ok] / KN, "k" + style, linewidth=0.9,
                label=f"gas {curve.name} ({curve.volume / LITRE:.3g} L)")


def _static_force(char: StrutCharacterisation) -> float:
    """N: the gas force at x = 0 (the static load)."""
    curve = char.gas_curves[0]
    return float(np.interp(0.0, curve.x, curve.force))


def _force_velocity_plot(plt, char: StrutCharacterisation, groups: dict[str, list[str]], path: Path) -> Path:
    fig, axes = _grid(plt, len(groups), 3, (5.2, 4.2), sharey=True)
    static = _static_force(char) / KN if char.gas_curves else None
    for ax, (group, names) in zip(axes, groups.items(), strict=True):
        for name in names:
            v, comp, ext = force_velocity(char, name)  # two branches: the yield jump at v = 0 is not drawn
            (line,) = ax.plot(v / MM, comp / KN, "o-", markersize=4, linewidth=1.2, label=name)
            ax.plot(-v / MM, ext / KN, "o-", markersize=4, linewidth=1.2, color=line.get_color())
        if static is not None:
            ax.axhline(static, color="grey", linestyle=":", linewidth=0.9, label=f"static {static:.3g} kN")
        ax.axvline(0.0, color="grey", linewidth=0.6)
        ax.set_title(f"{group} settings")
        ax.set_xlabel("strut velocity (mm/s), compression > 0")
        ax.set_ylabel("strut force at x = 0 (kN)")
    fig.suptitle("strut force–velocity\n(at x = 0 on the last cycle)", fontsize=10)
    return finish_figure(plt, fig, axes, path)


def _accumulator_choice(char: StrutCharacterisation, velocity: float | None) -> tuple[list[str], float]:
    """The settings of Fig. 6.9 that were run (else the first four) and the velocity (m/s) to show them at."""
    names = list(dict.fromkeys(r.setting for r in char.runs))
    chosen = [n for n in ACCUMULATOR_SETTINGS if n in names] or names[:4]
    common = sorted(set.intersection(*({r.velocity for r in _runs(char, n)} for n in chosen)))
    if velocity is None:
        if not common:
            raise MrvalveError(f"strut plots: {', '.join(chosen)} share no velocity; give one")
        return chosen, common[(len(common) - 1) // 2]
    at = [n for n in chosen if any(math.isclose(r.velocity, velocity) for r in _runs(char, n))]
    if not at:
        raise MrvalveError(f"strut plots: none of {', '.join(chosen)} was run at {velocity / MM:g} mm/s")
    return at, velocity


def _accumulator_plot(plt, char: StrutCharacterisation, names: list[str], v: float, path: Path) -> Path:
    fig, axes = plt.subplots(2, len(names), figsize=(4.2 * len(names), 6.5), squeeze=False, sharex="col",
                             sharey="row")
    for col, name in enumerate(names):
        run = char.run(name, v)
        top, bottom = axes[0, col], axes[1, col]
        for k, label in enumerate(("large", "small")):
            top.plot(run.t, run.p_acc[k] / BAR, linewidth=1.2, label=f"{label} accumulator")
            bottom.plot(run.t, run.gas_volume[k] / LITRE, linewidth=1.2, label=f"{label} accumulator")
        top.plot(run.t, run.p_strut / BAR, "k--", linewidth=0.9, label="strut")
        top.set_title(name)
        bottom.set_xlabel("time (s)")
    axes[0, 0].set_ylabel("pressure (bar)")
    axes[1, 0].set_ylabel("gas volume (L)")
    fig.suptitle(f"strut pressures and gas volumes\n(triangular input at {v / MM:g} mm/s)", fontsize=10)
    return finish_figure(plt, fig, list(axes.flat), path)


# -- the quarter car -----------------------------------------------------------------------------------------------
def _segment(n: int) -> int:
    """Welch segment: the largest power of two ≤ n/4 (≥ 16 samples, ≤ n), for a finer resolution than the default."""
    return min(n, 1 << max(int(math.log2(max(n // 4, 16))), 4))


def _frequency_axis(ax, rate: float, locked_frequency: float | None) -> None:
    ax.set_xscale("log")
    ax.set_xlim(FREQUENCY_RANGE[0], min(FREQUENCY_RANGE[1], rate / 2))
    ax.set_xlabel("frequency (Hz)")
    if locked_frequency is not None:
        ax.axvline(locked_frequency, color="grey", linestyle="--", linewidth=0.9,
                   label=f"locked strut {locked_frequency:.2f} Hz")


def _shown(f: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The finite, positive points inside FREQUENCY_RANGE (so that the log axes scale to what is shown)."""
    ok = (f >= FREQUENCY_RANGE[0] / 1.5) & (f <= FREQUENCY_RANGE[1] * 1.5) & np.isfinite(y) & (y > 0)
    return f[ok], y[ok]


def ride_plots(ride: Ride, folder: str | Path, figures: RideFigures | None = None,
               locked_frequency: float | None = None, name: str = "ride") -> list[Path]:
    """Time plots, frequency response and acceleration spectra of a ride (PNG files).

    Writes <name>_time.png, <name>_transmissibility.png and <name>_spectra.png. `figures` default to
    `ride_figures(ride)`; `locked_frequency` (Hz, e.g. `VehicleSpec.locked_frequency`) is marked on the
    frequency axes when given.
    """
    plt = pyplot()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    figures = ride_figures(ride) if figures is None else figures
    return [_ride_time_plot(plt, ride, figures, folder / f"{name}_time.png"),
            _transmissibility_plot(plt, ride, locked_frequency, folder / f"{name}_transmissibility.png"),
            _spectra_plot(plt, ride, locked_frequency, folder / f"{name}_spectra.png")]


def _figures_line(f: RideFigures) -> str:
    return (f"Wb {f.wb_rms:.3g} m/s², Wk {f.wk_rms:.3g} m/s², travel RMS {f.travel_rms / MM:.3g} mm, "
            f"tyre load RMS {f.tyre_load_rms / KN:.3g} kN")


Series = tuple[np.ndarray, str, dict]  # (values in display units, label, plot keywords)
STRUT_STYLE = {"color": "k", "linestyle": "--", "linewidth": 0.8}
LIFT_OFF_STYLE = {"color": "grey", "linestyle": ":", "linewidth": 0.9}


def _ride_panels(ride: Ride) -> list[tuple[str, list[Series]]]:
    """(y label, series) per panel of the time plot; series without a finite value are left out."""
    lift_off = np.full(ride.t.shape, -ride.tyre_force_static / KN if ride.tyre_force_static > 0 else np.nan)
    panels = [
        ("displacement (mm)", [(ride.z_r / MM, "road", {}), (ride.z_s / MM, "sprung", {}),
                               (ride.z_us / MM, "unsprung", {})]),
        ("suspension travel (mm)", [(ride.travel / MM, "compression z_us − z_s", {})]),
        ("sprung acceleration (m/s²)", [(ride.acc_s, "raw", {}),
                                        (weighted(ride.acc_s, ride.rate, "Wb"), "Wb-weighted", {})]),
        ("dynamic tyre force (kN)", [(ride.tyre_force / KN, "tyre − static", {}),
                                     (lift_off, "lift-off", LIFT_OFF_STYLE)]),
        ("strut force (kN)", [(ride.strut_force / KN, "strut", {})]),
        ("pressure (bar)", [(ride.p_acc[0] / BAR, "large accumulator", {}),
                            (ride.p_acc[1] / BAR, "small accumulator", {}),
                            (ride.p_strut / BAR, "strut", STRUT_STYLE)]),
        ("damping-coil current (A)", [(ride.currents[0], "large path", {}), (ride.currents[1], "small path", {})]),
    ]
    kept = [(label, [s for s in series if np.any(np.isfinite(s[0]))]) for label, series in panels]
    return [(label, series) for label, series in kept if series]


def _ride_time_plot(plt, ride: Ride, figures: RideFigures, path: Path) -> Path:
    panels = _ride_panels(ride)
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 1.9 * len(panels) + 0.8), sharex=True, squeeze=False)
    axes = list(axes[:, 0])
    for ax, (ylabel, series) in zip(axes, panels, strict=True):
        for y, label, style in series:
            ax.plot(ride.t, y, **({"linewidth": 0.9} | style), label=label)
        ax.set_ylabel(ylabel)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(f"{ride.road}\n{_figures_line(figures)}", fontsize=10)
    return finish_figure(plt, fig, axes, path)


def _road_acceleration(ride: Ride) -> np.ndarray:
    dt = 1.0 / ride.rate
    return np.gradient(np.gradient(ride.z_r, dt), dt)


def _excited(x: np.ndarray, rate: float, n: int) -> np.ndarray:
    """Where the road's PSD is above EXCITED of its peak: a transmissibility elsewhere is noise over noise."""
    _, pxx = psd(x, rate, n)
    return pxx > EXCITED * np.max(pxx) if np.max(pxx) > 0 else np.zeros(pxx.shape, dtype=bool)


def _transmissibility_plot(plt, ride: Ride, locked_frequency: float | None, path: Path) -> Path:
    n = _segment(ride.t.size)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    excited = _excited(ride.z_r, ride.rate, n)
    for ax, series in ((a1, ((ride.z_s, ride.z_r, "z_s / z_r"), (ride.z_us, ride.z_r, "z_us / z_r"))),
                       (a2, ((ride.acc_s, _road_acceleration(ride), "z̈_s / z̈_r"),))):
        for out, inp, label in series:
            f, gain = transmissibility(inp, out, ride.rate, n)
            ax.plot(*_shown(f, np.where(excited, gain, np.nan)), linewidth=1.1, label=label)
        ax.set_yscale("log")
        _frequency_axis(ax, ride.rate, locked_frequency)
    a1.set_ylabel("displacement transmissibility (–)")
    a2.set_ylabel("acceleration transmissibility (–)")
    a1.set_title(f"{ride.road}: transmissibility |P_xy/P_xx|, {ride.rate * ride.t[-1] / n:.2g} averages of "
                 f"{n / ride.rate:.3g} s", fontsize=10)
    return finish_figure(plt, fig, [a1, a2], path)


def _spectra_plot(plt, ride: Ride, locked_frequency: float | None, path: Path) -> Path:
    n = _segment(ride.t.size)
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for acc, label in ((ride.acc_s, "sprung acceleration, raw"),
                       (weighted(ride.acc_s, ride.rate, "Wb"), "sprung acceleration, Wb-weighted")):
        ax.plot(*_shown(*psd(acc, ride.rate, n)), linewidth=1.1, label=label)
    ax.set_yscale("log")
    ax.set_ylabel("PSD ((m/s²)²/Hz)")
    _frequency_axis(ax, ride.rate, locked_frequency)
    gains = ax.twinx()
    f = np.geomspace(FREQUENCY_RANGE[0], min(FREQUENCY_RANGE[1], ride.rate / 2), 300)
    for w, style in WEIGHT_STYLES.items():
        gains.plot(f, weighting_gain(w, f), style, linewidth=0.9)
        ax.plot([], [], style, linewidth=0.9, label=f"{w} gain (right axis)")  # in the one legend
    gains.set_ylim(0.0, 1.15)
    gains.set_ylabel("weighting gain (–)")
    ax.set_title(f"{ride.road}: sprung-mass acceleration spectra (BS 6841 Wb, ISO 2631-1 Wk)", fontsize=10)
    return finish_figure(plt, fig, [ax], path)


# -- several rides -------------------------------------------------------------------------------------------------
def ride_comparison_plot(rides: dict[str, Ride], path: str | Path,
                         figures: dict[str, RideFigures] | None = None) -> Path:
    """Wb and Wk RMS per setting or controller as bars, beside their sprung-acceleration PSDs (one PNG).

    `figures` default to `ride_figures` of each ride.
    """
    if not rides:
        raise MrvalveError("ride comparison: give at least one ride")
    plt = pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figures = {k: (figures or {}).get(k) or ride_figures(r) for k, r in rides.items()}
    fig, (bars, spectra) = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1, 1.3]})
    _rms_bars(bars, list(rides), figures)
    for label, ride in rides.items():
        spectra.plot(*_shown(*psd(ride.acc_s, ride.rate, _segment(ride.t.size))), linewidth=1, label=label)
    spectra.set_yscale("log")
    spectra.set_ylabel("PSD of the sprung acceleration ((m/s²)²/Hz)")
    _frequency_axis(spectra, min(r.rate for r in rides.values()), None)
    roads = sorted({r.road for r in rides.values()})
    fig.suptitle(f"ride comparison: {'; '.join(roads)}", fontsize=10)
    return finish_figure(plt, fig, [bars, spectra], path)


def _rms_bars(ax, names: Sequence[str], figures: dict[str, RideFigures]) -> None:
    x = np.arange(len(names))
    for offset, key, label in ((-0.2, "wb_rms", "Wb RMS (BS 6841)"), (0.2, "wk_rms", "Wk RMS (ISO 2631-1)")):
        values = [getattr(figures[n], key) for n in names]
        drawn = ax.bar(x + offset, values, width=0.4, label=label)
        ax.bar_label(drawn, fmt="%.3g", fontsize=7)
    ax.set_xticks(x, names, rotation=30, ha="right")
    ax.set_ylabel("weighted RMS sprung acceleration (m/s²)")
