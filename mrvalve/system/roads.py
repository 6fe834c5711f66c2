"""Road profiles for a point-follower quarter car: height z(t) (m) on a uniform time grid from t = 0 (s).

Constructors take SI (speed in m/s; the CLI converts km/h) and are deterministic (ISO 8608 roads by seed).
Argument mistakes raise MrvalveError naming the CLI option (``--speed: ...``); a CSV profile's mistakes
name file, line and column.

CSV profiles (`road_from_csv`): a header with one time column (``t_s``, ``t_ms``) or one distance column
(``x_m``, ``x_mm``, ``distance_m``, ``distance_mm``; needs a speed) and one height column (``z_m``, ``z_mm``,
``height_m``, ``height_mm``); names match case-insensitively. Lines starting with ``#`` and blank lines are
skipped; separator ',' or, when the header has no comma, ';' or tab (those files may write decimal commas).
The profile starts at its first row (t or x shifted to 0) and is resampled linearly to a uniform rate.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..base.errors import MrvalveError, MrvalveWarning
from ..io.cells import cell_number
from ..io.csvtable import CsvError, CsvTable, read_csv_table

N0 = 0.1  # cycles/m, ISO 8608 reference spatial frequency
ISO8608_CLASSES: dict[str, float] = {c: 16e-6 * 4**i for i, c in enumerate("ABCDEFGH")}  # G_d(n0), m³
N_RANGE = (0.011, 2.83)  # cycles/m, ISO 8608's band
MAX_SAMPLES = 50_000_000
DEFAULT_RATE = 1000.0  # Hz
THESIS_SPEED = 30 / 3.6  # m/s
SWEEP_HZ = (0.5, 15.0)  # the sine sweep's default start and end (Hz)


class RoadError(MrvalveError):
    """A road profile file or argument that cannot be used; the message names the file, line, column or option.

    `arg` is the constructor argument at fault (None for a CSV file's own mistakes, whose `detail` names the
    file); the message reads ``<label>: <detail>``, the label ``--<arg>`` unless given. Callers that know the
    user's words for the argument (the CLI's options, a ``ride:`` road's keys) re-label it with `named`.
    """

    def __init__(self, detail: str, arg: str | None = None, label: str | None = None):
        self.detail, self.arg = detail, arg
        default = None if arg is None else _LABELS.get(arg, "--" + arg.replace("_", "-"))
        self.label = label if label is not None else default
        super().__init__(detail if self.label is None else f"{self.label}: {detail}")

    def named(self, label: str) -> RoadError:
        """The same error under the user's name for its argument."""
        return RoadError(self.detail, self.arg, label)


_LABELS = {"road_class": "--class"}  # library labels that are not --<arg>


@dataclass(frozen=True, eq=False)
class Road:
    """A road height `z` (m) at the uniform times `t` (s, from 0), as a point follower sees it."""

    name: str
    t: np.ndarray
    z: np.ndarray

    def __post_init__(self) -> None:
        t, z = np.array(self.t, dtype=float), np.array(self.z, dtype=float)
        if t.ndim != 1 or t.shape != z.shape or t.size < 2:
            raise RoadError(f"road {self.name}: t and z must be 1-D of equal length ≥ 2, got {t.shape} and {z.shape}")
        dt = np.diff(t)
        if t[0] != 0 or not np.all(np.isfinite(z)) or np.ptp(dt) > 1e-9 * max(dt.mean(), 1e-300) + 1e-12 * t[-1]:
            raise RoadError(f"road {self.name}: t must start at 0 and be uniform, z finite")
        for name, arr in (("t", t), ("z", z)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def rate(self) -> float:
        """Sampling rate (Hz)."""
        return (self.t.size - 1) / self.t[-1]

    @property
    def duration(self) -> float:
        """Length in time (s)."""
        return float(self.t[-1])

    @property
    def z_dot(self) -> np.ndarray:
        """Vertical road velocity (m/s), np.gradient of z."""
        return np.gradient(self.z, self.t)

    def at(self, times: float | np.ndarray) -> np.ndarray:
        """Height (m) at `times` (s): linear interpolation, 0 before t = 0, the last height after the end."""
        return np.interp(times, self.t, self.z, left=0.0, right=float(self.z[-1]))


# --- arguments ---------------------------------------------------------------------------------


def _positive(arg: str, value: float, unit: str, scale: float = 1.0) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
        shown = f"{value * scale:g}" if isinstance(value, int | float) and not isinstance(value, bool) else repr(value)
        raise RoadError(f"must be a finite number > 0 {unit}, got {shown}", arg)
    return float(value)


def _speed(speed: float) -> float:
    return _positive("speed", speed, "km/h", 3.6)


def _times(duration: float, rate: float, arg: str = "duration") -> np.ndarray:
    duration, rate = _positive(arg, duration, "s"), _positive("rate", rate, "Hz")
    n = int(round(duration * rate)) + 1
    if n > MAX_SAMPLES:
        raise RoadError(f"{duration:g} s at {rate:g} Hz is {n} samples, over the {MAX_SAMPLES} a road may hold; "
                        "shorten the road", arg)
    if n < 3:
        raise RoadError(f"{duration:g} s at {rate:g} Hz is {n} samples, fewer than the 3 a road needs; "
                        "lengthen the road", arg)
    return np.arange(n) / rate


def _below_nyquist(arg: str, f: float, rate: float, remedy: str) -> None:
    if f >= rate / 2:
        raise RoadError(f"the road reaches {f:g} Hz, at or above half its {rate:g} Hz sampling rate; {remedy}", arg)


# --- constructors ------------------------------------------------------------------------------


def step_road(
    height: float = 0.05, speed: float = THESIS_SPEED, at: float = 1.0, duration: float = 3.0,
    rate: float = DEFAULT_RATE, rise_length: float = 0.1,
) -> Road:
    """The thesis' step: `height` (m) reached at `at` (s) by a half-cosine rise over `rise_length` (m).

    A point follower on a sharp step sees a discontinuity; the rise stands for the tyre's contact patch
    (default 0.1 m: 12 ms at 30 km/h).
    """
    v = _speed(speed)
    t = _times(duration, rate)
    rise = _positive("rise_length", rise_length, "m") / v
    if not (isinstance(height, int | float) and not isinstance(height, bool) and math.isfinite(height)):
        raise RoadError(f"must be a finite number of metres, got {height!r}", "height")
    if not (isinstance(at, int | float) and 0 <= at < t[-1]):
        raise RoadError(f"the step at {at!r} s must be within the road (0 to {t[-1]:g} s)", "at")
    if rise * rate < 2:
        raise RoadError(f"the {rise_length:g} m rise lasts {rise * 1e3:.3g} ms at {v * 3.6:g} km/h, under 2 samples "
                        f"at {rate:g} Hz; lower the speed or lengthen the rise", "rise_length")
    phase = np.clip((t - at) / rise, 0.0, 1.0)
    return Road(f"step {height * 1e3:g} mm at {v * 3.6:g} km/h", t, height * (1 - np.cos(np.pi * phase)) / 2)


def iso8608_psd(road_class: str, n: np.ndarray) -> np.ndarray:
    """ISO 8608 displacement PSD G_d(n) = G_d(n0)·(n/n0)^-2 (m³) at spatial frequencies `n` (cycles/m)."""
    return _class(road_class) * (np.asarray(n, dtype=float) / N0) ** -2


def iso8608_variance(road_class: str, n_range: tuple[float, float] = N_RANGE) -> float:
    """∫ G_d dn over `n_range` (m²): the profile's variance."""
    lo, hi = n_range
    return _class(road_class) * N0**2 * (1 / lo - 1 / hi)


def iso8608_held(speed: float, duration: float, n_range: tuple[float, float] = N_RANGE) -> float:
    """The fraction (0…1) of an ISO 8608 band's variance a road of `duration` (s) at `speed` (m/s) holds.

    Wavelengths longer than about twice the distance driven (n < 1/(2·v·T)) cannot be held; the PSD's
    variance ∝ 1/n_lo − 1/n_hi, so a short or slow road loses the long wavelengths that carry most of it.
    """
    lo, hi = n_range
    cut = max(lo, 1.0 / (2.0 * speed * duration))
    return max(0.0, (1 / cut - 1 / hi) / (1 / lo - 1 / hi)) if cut < hi else 0.0


MIN_HELD = 0.5  # an ISO road holding less of its band's variance is warned about (nothing held: refused)


def _class(road_class: str) -> float:
    key = str(road_class).upper()
    if key not in ISO8608_CLASSES:
        raise RoadError(f"unknown ISO 8608 class {road_class!r}; use one of A to H", "road_class")
    return ISO8608_CLASSES[key]


def _band(n_range: tuple[float, float]) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in n_range)
    except (TypeError, ValueError):
        raise RoadError(f"give two spatial frequencies (cycles/m), got {n_range!r}", "n_range") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise RoadError(f"need 0 < low < high cycles/m, got {lo:g} and {hi:g}", "n_range")
    return lo, hi


def _bin_powers(edges: np.ndarray, lo: float, hi: float, g_n0: float, v: float) -> np.ndarray:
    """Variance (m²) of each frequency bin: the exact integral of G_t(f) = G_d(f/v)/v over bin ∩ [lo, hi]·v."""
    a, b = np.clip(edges[:-1], lo * v, hi * v), np.clip(edges[1:], lo * v, hi * v)
    return g_n0 * N0**2 * v * (1 / a - 1 / b)


def iso8608_road(
    road_class: str = "C", speed: float = THESIS_SPEED, duration: float = 20.0, rate: float = DEFAULT_RATE,
    seed: int = 0, n_range: tuple[float, float] = N_RANGE,
) -> Road:
    """A random ISO 8608 road of `road_class` (A–H) driven at `speed` (m/s), by inverse FFT with random phases.

    The FFT spans the road's own length, so the bins are Δf = rate/N ≈ 1/duration apart (Δn = Δf/v); each
    bin carries the exact integral of G_t(f) = G_d(f/v)/v over its width (within the band), with a uniform
    random phase from `seed`. The profile's mean square therefore equals ∫G_d dn over the band exactly, for
    any resolution; wavelengths longer than about twice the road (f < Δf/2) cannot be held and are left
    out (`iso8608_variance` over (max(n_lo, Δf/2v), n_hi) is then the variance). A road that holds none of
    the band (too slow or too short: a flat road) is refused; one that holds under `MIN_HELD` of its
    variance is warned about.
    """
    g_n0, v = _class(road_class), _speed(speed)
    lo, hi = _band(n_range)
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise RoadError(f"must be a whole number >= 0, got {seed!r}", "seed")
    t = _times(duration, rate)
    _below_nyquist("speed", hi * v, rate, "lower the speed")
    held = iso8608_held(v, t[-1], (lo, hi))
    drive = 1.0 / (2.0 * hi)  # m: the shortest road that holds any of the band
    if held <= 0.0:
        raise RoadError(f"{v * 3.6:g} km/h for {t[-1]:g} s covers {v * t[-1]:.3g} m of road, too little to hold "
                        f"any ISO 8608 wavelength (the shortest, {1 / hi:.3g} m, needs {drive:.3g} m): the road "
                        "would be flat; raise the speed or the duration", "speed")
    if held < MIN_HELD:
        warnings.warn(f"ISO 8608 class {str(road_class).upper()} at {v * 3.6:g} km/h for {t[-1]:g} s covers "
                      f"{v * t[-1]:.3g} m of road and holds {100 * held:.0f} % of the class's variance (bound "
                      f"{100 * MIN_HELD:.0f} %: wavelengths over {2 * v * t[-1]:.3g} m are left out); raise the "
                      "speed or the duration", MrvalveWarning, stacklevel=2)
    n = t.size
    k = np.arange(1, n // 2 + (n % 2))  # no DC, no Nyquist bin
    df = rate / n
    power = _bin_powers(np.concatenate([k - 0.5, [k[-1] + 0.5]]) * df, lo, hi, g_n0, v)
    phase = np.random.default_rng(int(seed)).uniform(0, 2 * np.pi, k.size)
    spectrum = np.zeros(n // 2 + 1, dtype=complex)
    spectrum[k] = np.sqrt(2 * power) / 2 * n * np.exp(1j * phase)
    z = np.fft.irfft(spectrum, n)
    return Road(f"ISO 8608 class {str(road_class).upper()} at {v * 3.6:g} km/h (seed {seed})", t, z)


def sine_sweep_road(
    f_start: float = SWEEP_HZ[0], f_end: float = SWEEP_HZ[1], sweep_rate: float = 10.0, acceleration: float = 1.0,
    rate: float = DEFAULT_RATE,
) -> Road:
    """A linear sine sweep from `f_start` to `f_end` (Hz) at `sweep_rate` (s/Hz; thesis 10 s/Hz, 0→15 Hz).

    The amplitude a/(2πf)² keeps the road acceleration near `acceleration` (m/s², default 1, not from the
    thesis); it starts at f_start > 0 (0.5 Hz: 0.1 m at 1 m/s²) because the amplitude is infinite at 0 Hz,
    and the constant acceleration holds once f² ≫ 1/sweep_rate (the slowly-varying-amplitude terms).
    """
    f0 = _positive("f_start", f_start, "Hz")
    f1 = _positive("f_end", f_end, "Hz")
    if f1 <= f0:
        raise RoadError(f"{f1:g} Hz must be above the start frequency ({f0:g} Hz)", "f_end")
    spr = _positive("sweep_rate", sweep_rate, "s/Hz")
    acc = _positive("acceleration", acceleration, "m/s²")
    t = _times((f1 - f0) * spr, rate, "sweep_rate")
    _below_nyquist("f_end", f1, rate, "lower the end frequency")
    f = f0 + t / spr
    z = acc / (2 * np.pi * f) ** 2 * np.sin(2 * np.pi * (f0 * t + t**2 / (2 * spr)))
    return Road(f"sine sweep {f0:g}–{f1:g} Hz, {acc:g} m/s²", t, z)


def corrugation_road(
    wavelength: float = 0.7, amplitude: float = 0.01, speed: float = THESIS_SPEED, duration: float = 5.0,
    rate: float = DEFAULT_RATE, start: float = 0.5,
) -> Road:
    """A washboard: z = amplitude·sin(2π·v·(t − start)/wavelength) from `start` (s), flat before.

    `amplitude` (m) is half the peak-to-peak height; the excitation frequency is speed/wavelength.
    """
    lam = _positive("wavelength", wavelength, "m")
    amp = _positive("amplitude", amplitude, "m")
    v = _speed(speed)
    t = _times(duration, rate)
    if not (isinstance(start, int | float) and 0 <= start < t[-1]):
        raise RoadError(f"the corrugation's start at {start!r} s must be within the road (0 to {t[-1]:g} s)", "start")
    _below_nyquist("speed", v / lam, rate, f"lower the speed or lengthen the {lam:g} m wavelength")
    z = np.where(t >= start, amp * np.sin(2 * np.pi * v * (t - start) / lam), 0.0)
    return Road(f"corrugation {lam:g} m, ±{amp * 1e3:g} mm at {v * 3.6:g} km/h", t, z)


# --- CSV ---------------------------------------------------------------------------------------

# quantity -> (what, {unit name (lower case): factor to SI})
_COLUMNS: dict[str, tuple[str, dict[str, float]]] = {
    "time": ("time", {"t_s": 1.0, "t_ms": 1e-3}),
    "distance": ("distance", {"x_m": 1.0, "x_mm": 1e-3, "distance_m": 1.0, "distance_mm": 1e-3}),
    "height": ("height", {"z_m": 1.0, "z_mm": 1e-3, "height_m": 1.0, "height_mm": 1e-3}),
}
_PREFIXES = {"t": "time", "x": "distance", "distance": "distance", "z": "height", "height": "height"}


@dataclass(frozen=True)
class _Column:
    index: int
    name: str
    quantity: str
    factor: float

    @property
    def label(self) -> str:
        return f"column {self.index + 1} ({self.name})"


def _names(quantity: str) -> str:
    names = list(_COLUMNS[quantity][1])
    return f"{', '.join(names[:-1])} or {names[-1]}"


def _column(tab: CsvTable, i: int, name: str) -> _Column:
    prefix = name.rpartition("_")[0].lower() if "_" in name else name.lower()
    quantity = _PREFIXES.get(prefix)
    if quantity is None:
        raise tab.error(f"unknown column; use a time ({_names('time')}) or distance ({_names('distance')}) column "
                        f"and a height column ({_names('height')})", column=i)
    what, units = _COLUMNS[quantity]
    if name.lower() not in units:
        raise tab.error(f"unknown unit for {what} (use {_names(quantity)})", column=i)
    return _Column(i, name, quantity, units[name.lower()])


def _header(tab: CsvTable) -> dict[str, _Column]:
    cols: dict[str, _Column] = {}
    for i, name in enumerate(tab.header):
        col = _column(tab, i, name)
        if col.quantity in cols or (col.quantity != "height" and ({"time", "distance"} & set(cols))):
            other = cols.get(col.quantity) or cols.get("time") or cols["distance"]
            raise tab.error(f"{other.label} already gives the profile's {other.quantity}; keep only one of them",
                            column=i)
        cols[col.quantity] = col
    if "height" not in cols:
        raise tab.error(f"no height column; add one of {_names('height')}")
    if "time" not in cols and "distance" not in cols:
        raise tab.error(f"no time or distance column; add one of {_names('time')}, {_names('distance')}")
    return cols


def _values(tab: CsvTable, col: _Column) -> np.ndarray:
    out = []
    for row, cells in enumerate(tab.rows):
        wrong = tab.width_error(row)
        if wrong is not None:
            raise wrong
        cell = cells[col.index]
        if not cell:
            raise tab.error("the cell is empty; fill it in or delete the row", row, col.index)
        try:
            out.append(cell_number(cell, tab.decimal_comma))
        except ValueError as exc:
            raise tab.error(f"{cell!r} {exc}", row, col.index) from None
    return np.array(out) * col.factor


def _increasing(tab: CsvTable, col: _Column, x: np.ndarray) -> None:
    back = np.flatnonzero(np.diff(x) <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise tab.error(f"{col.quantity} {tab.rows[i][col.index]} does not increase past "
                        f"{tab.rows[i - 1][col.index]} on line {tab.lines[i - 1]}; sort the rows and drop repeated "
                        "samples", i, col.index)


def road_from_csv(path: str | Path, speed: float | None = None, rate: float | None = None) -> Road:
    """A measured profile from CSV, resampled linearly to `rate` (Hz; default the file's median sample rate).

    A distance profile needs `speed` (m/s); a time profile has its speed in it, and refuses one. See the
    module doc for the columns. The file's mistakes are RoadErrors naming file, line and column.
    """
    try:
        return _road_from_csv(path, speed, rate)
    except CsvError as exc:
        raise RoadError(str(exc)) from None


def _road_from_csv(path: str | Path, speed: float | None, rate: float | None) -> Road:
    tab = read_csv_table(path, example="t_s,z_mm")
    shown, n = tab.path, len(tab.rows)
    cols = _header(tab)
    if n < 2:
        raise RoadError(f"{shown}: only {n} data row{'' if n == 1 else 's'}; a profile needs at "
                        "least 2, so add rows or check that they are not commented out")
    axis = cols.get("time") or cols["distance"]
    x = _values(tab, axis)
    z = _values(tab, cols["height"])
    _increasing(tab, axis, x)
    if axis.quantity == "distance":
        if speed is None:
            raise tab.error("the profile is over distance; give it a speed (--speed, or speed_kmh in a ride: road) "
                            "to drive it", column=axis.index)
        x = x / _speed(speed)
    elif speed is not None:
        raise RoadError(f"{shown} is a time profile ({axis.label}), driven at the speed it was recorded at; "
                        "give a speed only for a distance profile (x_m, x_mm, …)", "speed")
    t = x - x[0]
    fs = _positive("rate", rate, "Hz") if rate is not None else 1 / float(np.median(np.diff(t)))
    try:
        grid = _times(t[-1], fs)
    except RoadError as exc:
        raise RoadError(f"{shown}: the profile of {n} rows lasts {t[-1]:g} s; {exc.detail}") from None
    return Road(f"{Path(path).name}", grid, np.interp(grid, t, z))


ROAD_KINDS = ("step", "sine", "corrugation", "iso8608 class A-H (e.g. D)", "a CSV file")
# the CLI's option for each constructor argument (`ride` sets speed, duration and seed; the rest follow them)
CLI_OPTIONS = {"speed": "--speed", "duration": "--duration", "seed": "--seed", "road_class": "--road",
               "at": "--duration", "start": "--duration", "rise_length": "--speed", "wavelength": "--speed",
               "sweep_rate": "--duration"}


def named_road(name: str, speed: float | None = None, duration: float | None = None, seed: int = 0,
               rate: float = DEFAULT_RATE) -> Road:
    """The road the CLI's ``--road NAME`` names: ``step``, ``sine``, ``corrugation``, an ISO 8608 class
    letter ``A``…``H`` (or ``iso8608:D``), or the path of a CSV profile; `speed` m/s, `duration` s.

    Each option is honoured or refused: the sine sweep takes `duration` as its length (the sweep rate
    follows) and refuses a speed; a CSV profile is cut to its first `duration` seconds. Errors name the
    CLI option (`CLI_OPTIONS`).
    """
    try:
        return _named_road(name, speed, duration, seed, rate)
    except RoadError as exc:
        if exc.arg is None or exc.label in CLI_OPTIONS.values():
            raise
        raise exc.named(CLI_OPTIONS.get(exc.arg, f"--road {name}")) from None


def _named_road(name: str, speed: float | None, duration: float | None, seed: int, rate: float) -> Road:
    options = {} if duration is None else {"duration": duration}
    moving = {} if speed is None else {"speed": speed}
    key = name.strip()
    if not key:
        raise RoadError(f"--road {name!r}: empty; give one of {', '.join(ROAD_KINDS)}")
    road_class = key.split(":", 1)[1] if key.lower().startswith("iso8608:") else key
    if road_class.upper() in ISO8608_CLASSES and len(road_class) == 1:
        return iso8608_road(road_class.upper(), rate=rate, seed=seed, **moving, **options)
    if seed != 0:
        raise RoadError(f"only a random (ISO 8608) road has a seed; --road {key} is not one", "seed")
    if key == "step":
        return step_road(rate=rate, **moving, **options)
    if key == "corrugation":
        return corrugation_road(rate=rate, **moving, **options)
    if key == "sine":
        if speed is not None:
            raise RoadError("the sine sweep is a time signal (0.5–15 Hz at 10 s/Hz) with no speed; drop --speed",
                            "speed")
        if duration is None:
            return sine_sweep_road(rate=rate)
        return sine_sweep_road(sweep_rate=_positive("duration", duration, "s") / (SWEEP_HZ[1] - SWEEP_HZ[0]),
                               rate=rate)
    path = Path(key)
    if path.is_dir():
        raise RoadError(f"--road {key!r}: is a folder, not a road; give one of {', '.join(ROAD_KINDS)}")
    if path.suffix.lower() == ".csv" or path.exists():
        road = road_from_csv(key, speed=speed, rate=rate)
        return road if duration is None else _first(road, _positive("duration", duration, "s"))
    raise RoadError(f"--road {name!r}: not a road; give one of {', '.join(ROAD_KINDS)}")


def _first(road: Road, duration: float) -> Road:
    """The first `duration` seconds of a profile (refused when it is shorter)."""
    if duration > road.duration * (1 + 1e-9):
        raise RoadError(f"{duration:g} s is longer than the {road.duration:g} s profile {road.name}; give at most "
                        f"{road.duration:g} s, or leave it out to ride the whole profile", "duration")
    n = int(math.floor(duration * road.rate + 1e-9)) + 1
    if n < 3:
        raise RoadError(f"{duration:g} s is under 3 samples of the profile {road.name} at {road.rate:g} Hz; "
                        "lengthen it", "duration")
    return Road(f"{road.name} (first {duration:g} s)", road.t[:n], road.z[:n])
