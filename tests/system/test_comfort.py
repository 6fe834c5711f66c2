"""The comfort weightings against the standards' numbers, and the weighted RMS, PSD and transmissibility."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from mrvalve.base.errors import MrvalveError
from mrvalve.system import comfort

NOMINAL = [0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80]
# ISO 2631-1:1997 Table 3 (principal weightings, one-third octaves), Wk factor × 1000 at the nominal centres.
# Transcribed from public reprints that agree digit for digit (vibration tools in public repositories reprinting
# "ISO 2631-1 Table 3", e.g. a C# comfort tool's wk[] and Python ISO_2631_WEIGHTS tables).
WK_TABLE = [418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314,
            246, 186, 132]


def _half_unit(table: np.ndarray) -> np.ndarray:
    """Half a unit in the third significant figure: the rounding of a 3-figure table."""
    return 0.5 * 10.0 ** (np.floor(np.log10(table)) - 2)


def test_wk_matches_iso_2631_1_table():
    table = np.array(WK_TABLE) / 1000
    gain = comfort.weighting_gain("Wk", NOMINAL)
    # the table's rounding plus 0.05 % (the standard evaluates at nominal centres with Q1 = 1/√2)
    assert np.all(np.abs(gain - table) <= _half_unit(table) + 5e-4 * table)


def test_wb_at_the_iso_8041_reference_frequency():
    # ISO 8041:2005 gives each weighting's value at 100 rad/s (15.915 Hz): Wb 0.8126 (as reprinted in a vendor's
    # ISO 8041 conformance table); the same check for Wk gives 0.7718.
    assert comfort.weighting_gain("Wb", 100 / (2 * np.pi)) == pytest.approx(0.8126, abs=5e-5)
    assert comfort.weighting_gain("Wk", 100 / (2 * np.pi)) == pytest.approx(0.7718, abs=5e-5)


def test_wb_equals_the_bs_6841_form():
    # BS 6841:1987 writes Wb as K = 0.4 times an upward step normalised to 1 at DC (written out independently here)
    f = np.geomspace(0.1, 200, 300)
    s = 2j * np.pi * f
    w = {k: 2 * np.pi * v for k, v in dict(f1=0.4, f2=100, f3=16, f4=16, f5=2.5, f6=4).items()}
    band = s**2 / (s**2 + w["f1"] * np.sqrt(2) * s + w["f1"] ** 2) * w["f2"] ** 2 / (
        s**2 + w["f2"] * np.sqrt(2) * s + w["f2"] ** 2)
    weight = 0.4 * (s + w["f3"]) * (s**2 + w["f5"] / 0.9 * s + w["f5"] ** 2) * w["f4"] ** 2 * w["f6"] ** 2 / (
        (s**2 + w["f4"] / 0.55 * s + w["f4"] ** 2) * (s**2 + w["f6"] / 0.95 * s + w["f6"] ** 2) * w["f3"]
        * w["f5"] ** 2)
    np.testing.assert_allclose(comfort.weighting_gain("Wb", f), np.abs(band * weight), rtol=1e-12)
    # BS 6841's asymptotes: 0.4 around 1 Hz, ≈ 1 from 5 to 10 Hz (the realisable filter peaks at 1.055)
    assert comfort.weighting_gain("Wb", 1.0) == pytest.approx(0.4, rel=0.05)
    assert np.all(np.abs(comfort.weighting_gain("Wb", [5, 6.3, 8, 10]) - 1.0) < 0.06)


def test_polynomials_match_the_sections():
    f = np.geomspace(0.1, 300, 50)
    for name in comfort.WEIGHTINGS:
        b, a = comfort.analog_weighting(name)
        h = np.polyval(b, 2j * np.pi * f) / np.polyval(a, 2j * np.pi * f)
        np.testing.assert_allclose(np.abs(h), comfort.weighting_gain(name, f), rtol=1e-9)


@pytest.mark.parametrize("name", comfort.WEIGHTINGS)
def test_digital_follows_the_analogue_to_a_quarter_of_the_rate(name):
    fs = 1000.0
    sos = comfort.weighting_sos(name, fs)
    f = np.geomspace(0.05, fs / 4, 2000)
    _, h = signal.sosfreqz(sos, worN=f, fs=fs)
    error_db = 20 * np.log10(np.abs(h) / comfort.weighting_gain(name, f))
    assert np.max(np.abs(error_db)) < 0.05  # measured 0.029 dB
    assert np.all(np.abs(np.roots(sos[1, 3:])) < 1) and sos.shape == (4, 6)


def test_weighted_rms_of_a_sine():
    fs, f0, amp = 1000.0, 4.0, 2.0
    t = np.arange(int(25 * fs)) / fs
    acc = amp * np.sin(2 * np.pi * f0 * t)
    expected = amp / np.sqrt(2) * comfort.weighting_gain("Wk", f0)
    assert comfort.weighted_rms(acc, fs, "Wk", settle=5.0) == pytest.approx(expected, rel=1e-3)
    assert comfort.rms(acc) == pytest.approx(amp / np.sqrt(2), rel=1e-6)


def test_transmissibility_of_a_known_system():
    fs, fn, zeta = 200.0, 5.0, 0.2
    wn = 2 * np.pi * fn
    rng = np.random.default_rng(1)
    x = rng.standard_normal(int(200 * fs))
    sysd = signal.cont2discrete(([wn**2], [1, 2 * zeta * wn, wn**2]), 1 / fs, method="bilinear")
    y = signal.lfilter(sysd[0].ravel(), sysd[1], x)
    f, h = comfort.transmissibility(x, y, fs, nperseg=2048)
    band = (f > 0.5) & (f < 40)
    _, exact = signal.freqz(sysd[0].ravel(), sysd[1], worN=f[band], fs=fs)  # the simulated system's own |H|
    # noise-free output, 38 averages: H1 is biased only by leakage near the peak (Hann, 0.1 Hz bins): max 1.1 %
    np.testing.assert_allclose(h[band], np.abs(exact), rtol=0.02)
    s = 2j * np.pi * fn
    assert h[np.argmin(np.abs(f - fn))] == pytest.approx(abs(wn**2 / (s**2 + 2 * zeta * wn * s + wn**2)), rel=0.03)


def test_psd_integrates_to_the_variance():
    rng = np.random.default_rng(2)
    x = rng.standard_normal(40000)
    f, p = comfort.psd(x, 100.0)
    assert np.trapezoid(p, f) == pytest.approx(np.var(x), rel=0.03)


@pytest.mark.parametrize(("call", "words"), [
    (lambda: comfort.weighting_gain("Wz", 1.0), "weighting: unknown weighting 'Wz'"),
    (lambda: comfort.weighting_sos("Wk", 0), "fs: the sampling rate"),
    (lambda: comfort.weighted(np.zeros((2, 3)), 100, "Wk"), "acc: give a 1-D series"),
    (lambda: comfort.weighted(np.array([0, np.nan, 1.0]), 100, "Wk"), "acc: the series holds a NaN"),
    (lambda: comfort.weighted_rms(np.zeros(100), 100, "Wk", settle=2.0), "settle: 2.0 s"),
    (lambda: comfort.transmissibility(np.zeros(100), np.zeros(99), 100), "output: 99 samples"),
    (lambda: comfort.psd(np.zeros(100), 100, nperseg=500), "nperseg: 500"),
])
def test_errors(call, words):
    with pytest.raises(MrvalveError, match=words.replace("(", r"\(").replace(".", r"\.")):
        call()
