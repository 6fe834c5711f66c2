"""Ride comfort: the BS 6841 Wb and ISO 2631-1 Wk frequency weightings, weighted RMS, PSD and transmissibility.

Both weightings are the standards' analogue filters (ISO 2631-1:1997 Annex A, ISO 8041:2005 Table,
BS 6841:1987): a product of a 2nd-order Butterworth high-pass (f1) and low-pass (f2) band limit, an
acceleration–velocity transition (f3, f4, Q4) and an upward step (f5, Q5, f6, Q6), times a gain K.
Wb is written here in the ISO 8041 form (K = 1.024, upward step → (f5/f6)² at DC); BS 6841 writes the same
filter with K = 0.4 and the step normalised to 1 at DC: 1.024·(2.5/4)² = 0.4, so the two are identical.

Digital filters (`weighting_sos`): each analogue biquad becomes one second-order section whose poles are the
analogue poles mapped exactly (z = e^{sT}) and whose numerator is fitted to the analogue *magnitude* (a linear
least-squares fit of |N|² on a log + linear grid up to 0.3·fs, then the minimum-phase factor); a bilinear
transform pre-warped at the section's natural frequency is used instead when it fits better. The magnitude
error stays below 0.05 dB up to fs/4 (tests/system/test_comfort.py measures it at 1 kHz); the phase is the
analogue phase plus a small pure delay (under a millisecond at 1 kHz), which no RMS or VDV figure sees.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from ..base.errors import MrvalveError

Q1 = 1 / math.sqrt(2)  # the band limits' Q (Butterworth; ISO 2631-4 rounds it to 0.71)

# name -> (f1, f2, f3, f4 Hz, Q4, f5 Hz, Q5, f6 Hz, Q6, K)
PARAMETERS: dict[str, tuple[float, ...]] = {
    "Wb": (0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024),  # BS 6841:1987, ISO 2631-4, ISO 8041
    "Wk": (0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0),  # ISO 2631-1:1997 Table A.1, ISO 8041
}
WEIGHTINGS = tuple(PARAMETERS)
_FIT_TOP = 0.3  # the fit grid ends at 0.3·fs

Poly = np.ndarray  # s-domain coefficients, descending powers


def _parameters(name: str) -> tuple[float, ...]:
    if name not in PARAMETERS:
        raise MrvalveError(f"weighting: unknown weighting {name!r}; use Wb (BS 6841) or Wk (ISO 2631-1)")
    return PARAMETERS[name]


def analog_sections(name: str) -> list[tuple[Poly, Poly]]:
    """The weighting's four analogue biquads (b, a) in s: high-pass, low-pass, a–v transition, upward step."""
    f1, f2, f3, f4, q4, f5, q5, f6, q6, k = _parameters(name)
    w1, w2, w3, w4, w5, w6 = (2 * math.pi * f for f in (f1, f2, f3, f4, f5, f6))
    return [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / Q1, w1**2])),
        (np.array([0.0, 0.0, w2**2]), np.array([1.0, w2 / Q1, w2**2])),
        (np.array([0.0, w4**2 / w3, w4**2]), np.array([1.0, w4 / q4, w4**2])),
        (k * np.array([1.0, w5 / q5, w5**2]), np.array([1.0, w6 / q6, w6**2])),
    ]


def analog_weighting(name: str) -> tuple[Poly, Poly]:
    """The weighting's transfer function H(s) = b(s)/a(s), polynomials in descending powers of s (s in rad/s)."""
    b, a = np.array([1.0]), np.array([1.0])
    for bs, as_ in analog_sections(name):
        b, a = np.polymul(b, bs), np.polymul(a, as_)
    return np.trim_zeros(b, "f"), a


def _response(b: Poly, a: Poly, f: np.ndarray) -> np.ndarray:
    s = 2j * np.pi * f
    return np.polyval(b, s) / np.polyval(a, s)


def weighting_gain(name: str, f: float | np.ndarray) -> np.ndarray:
    """|H(j2πf)| of the analogue weighting at the frequencies `f` (Hz)."""
    f = np.asarray(f, dtype=float)
    h = np.ones(f.shape, dtype=complex)
    for b, a in analog_sections(name):
        h = h * _response(b, a, f)
    return np.abs(h)


def _grid(fs: float) -> np.ndarray:
    top = _FIT_TOP * fs
    return np.concatenate([np.geomspace(min(0.01, top / 1e3), top, 200), np.linspace(top / 200, top, 200)])


def _section_response(sos: np.ndarray, f: np.ndarray, fs: float) -> np.ndarray:
    z1 = np.exp(-2j * np.pi * f / fs)
    return np.polyval(sos[2::-1], z1) / np.polyval(sos[:2:-1], z1)


def _magnitude_fit(b: Poly, a: Poly, fs: float, f: np.ndarray) -> np.ndarray:
    """Poles mapped by z = e^{sT}; numerator: least-squares |N|² = |H·D|², then its minimum-phase factor."""
    den = np.real(np.poly(np.exp(np.roots(a) / fs)))
    w = 2 * np.pi * f / fs
    d = np.polyval(den[::-1], np.exp(-1j * w))
    target = np.abs(_response(b, a, f) * d) ** 2
    if b[1] == 0 and b[2] == 0:  # s² (the high-pass): double zero at z = 1, only the gain is fitted
        num = np.array([1.0, -2.0, 1.0])
        gain = np.sqrt(np.median(target / np.abs(np.polyval(num[::-1], np.exp(-1j * w))) ** 2))
        return np.concatenate([gain * num, den])
    basis = np.stack([np.ones_like(w), 2 * np.cos(w), 2 * np.cos(2 * w)], axis=1) / target[:, None]
    r = np.linalg.lstsq(basis, np.ones_like(w), rcond=None)[0]
    roots = np.roots([r[2], r[1], r[0], r[1], r[2]])
    num = np.real(np.poly(roots[np.argsort(np.abs(roots))][:2]))
    num *= math.sqrt(max(r[0] + 2 * r[1] + 2 * r[2], 0.0)) / np.sum(num)
    return np.concatenate([num, den])


def _bilinear(b: Poly, a: Poly, fs: float) -> np.ndarray:
    """Bilinear transform pre-warped at the section's natural frequency √a₂ (rad/s)."""
    w0 = math.sqrt(a[2])
    warped = w0 / (2 * math.tan(w0 / (2 * fs))) if w0 < math.pi * fs else fs
    bz, az = signal.bilinear(b, a, fs=warped)
    return np.concatenate([bz / az[0], az / az[0]])


def _worst_db(sos: np.ndarray, b: Poly, a: Poly, f: np.ndarray, fs: float) -> float:
    ratio = np.abs(_section_response(sos, f, fs) / _response(b, a, f))
    return float(np.nanmax(np.abs(20 * np.log10(ratio)))) if np.all(np.isfinite(ratio)) else math.inf


def _digital_section(b: Poly, a: Poly, fs: float) -> np.ndarray:
    f = _grid(fs)
    candidates = [_bilinear(b, a, fs)]
    try:
        fitted = _magnitude_fit(b, a, fs, f)
        if np.all(np.isfinite(fitted)):
            candidates.append(fitted)
    except np.linalg.LinAlgError:
        pass
    return min(candidates, key=lambda sos: _worst_db(sos, b, a, f, fs))


def _check_rate(fs: float) -> float:
    if not (isinstance(fs, int | float) and math.isfinite(fs) and fs > 0):
        raise MrvalveError(f"fs: the sampling rate must be a finite number > 0 Hz, got {fs!r}")
    return float(fs)


def weighting_sos(name: str, fs: float) -> np.ndarray:
    """The digital weighting at sampling rate `fs` (Hz) as second-order sections (4, 6) for scipy.signal.sosfilt."""
    fs = _check_rate(fs)
    return np.array([_digital_section(b, a, fs) for b, a in analog_sections(name)])


def _signal(x: np.ndarray, what: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise MrvalveError(f"{what}: give a 1-D series of at least 2 samples, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = int(np.argmin(np.isfinite(x)))
        raise MrvalveError(f"{what}: the series holds a NaN or infinite value at sample {bad}; drop or fill it")
    return x


def weighted(acc: np.ndarray, fs: float, name: str) -> np.ndarray:
    """The frequency-weighted acceleration (m/s²): the digital weighting run causally from rest over `acc` (m/s²)."""
    return signal.sosfilt(weighting_sos(name, fs), _signal(acc, "acc"))


def rms(x: np.ndarray) -> float:
    """Root mean square of a series (its own unit)."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x**2))) if x.size else math.nan


def weighted_rms(acc: np.ndarray, fs: float, name: str, settle: float = 0.0) -> float:
    """Weighted RMS acceleration a_w (m/s²) of `acc` (m/s², sampled at `fs` Hz).

    The filter runs from rest over the whole record; the first `settle` seconds of its output are left out of
    the mean, which removes the start-up transient of a record that does not start at rest (the 0.4 Hz
    high-pass decays with a time constant of ≈ 0.56 s: 5 s leave ~1e-4 of it). A simulation that starts
    in equilibrium has no such transient: keep settle = 0.
    """
    fs = _check_rate(fs)
    acc = _signal(acc, "acc")
    if not (math.isfinite(settle) and 0 <= settle < (acc.size - 1) / fs):
        raise MrvalveError(f"settle: {settle!r} s must be ≥ 0 and shorter than the record ({(acc.size - 1) / fs:g} s)")
    return rms(weighted(acc, fs, name)[int(math.ceil(settle * fs - 1e-9)):])


def _segment(n: int, nperseg: int | None) -> int:
    if nperseg is None:
        return min(n, 1 << max(int(math.log2(max(n // 8, 16))), 4))
    if not (isinstance(nperseg, int) and 8 <= nperseg <= n):
        raise MrvalveError(f"nperseg: {nperseg!r} must be a whole number from 8 to the series length {n}")
    return nperseg


def psd(x: np.ndarray, fs: float, nperseg: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch PSD (Hann window, 50 % overlap): frequencies (Hz) and PSD (unit²/Hz).

    The default segment is the largest power of two ≤ 1/8 of the series (eight or more averages).
    """
    fs = _check_rate(fs)
    x = _signal(x, "x")
    return signal.welch(x, fs=fs, nperseg=_segment(x.size, nperseg))


def transmissibility(
    input: np.ndarray, output: np.ndarray, fs: float, nperseg: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """|H1| = |P_xy / P_xx| from input to output (Matlab's tfestimate): frequencies (Hz) and gain (out/in)."""
    fs = _check_rate(fs)
    x, y = _signal(input, "input"), _signal(output, "output")
    if x.size != y.size:
        raise MrvalveError(f"output: {y.size} samples, but input has {x.size}; give two series of equal length")
    n = _segment(x.size, nperseg)
    f, pxy = signal.csd(x, y, fs=fs, nperseg=n)
    _, pxx = signal.welch(x, fs=fs, nperseg=n)
    with np.errstate(divide="ignore", invalid="ignore"):
        return f, np.abs(pxy / pxx)
