"""Road profiles: the constructors, the ISO 8608 spectrum and variance, CSV profiles and every error."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from mrvalve.base.errors import MrvalveError, MrvalveWarning
from mrvalve.system import roads
from mrvalve.system.roads import Road


def test_road_properties_and_lookup():
    road = Road("r", np.arange(5) / 10, np.array([0.0, 1, 2, 3, 4]))
    assert road.rate == pytest.approx(10) and road.duration == pytest.approx(0.4)
    np.testing.assert_allclose(road.z_dot, 10.0)
    np.testing.assert_allclose(road.at([-1, 0.05, 9]), [0.0, 0.5, 4.0])
    with pytest.raises(ValueError):
        road.z[0] = 1.0
    with pytest.raises(MrvalveError, match="uniform"):
        Road("bad", np.array([0, 0.1, 0.3]), np.zeros(3))


def test_step_road_rises_by_a_half_cosine():
    road = roads.step_road()
    rise = 0.1 / (30 / 3.6)
    assert road.at(0.999) == 0 and road.at(1 + rise) == pytest.approx(0.05)
    assert road.at(1 + rise / 2) == pytest.approx(0.025, rel=1e-3)
    assert road.z.max() == pytest.approx(0.05) and road.duration == pytest.approx(3.0)


def test_iso8608_psd_variance_and_seed():
    v = 20 / 3.6
    road = roads.iso8608_road("C", speed=v, duration=400.0, rate=100.0, seed=3)
    lo, hi = roads.N_RANGE
    assert np.var(road.z) == pytest.approx(roads.iso8608_variance("C"), rel=1e-6)
    f, p = signal.welch(road.z, fs=road.rate, nperseg=4096)
    band = (f > 2 * lo * v) & (f < hi * v / 1.2)
    ratio = p[band] / (roads.iso8608_psd("C", f[band] / v) / v)
    assert abs(np.median(ratio) - 1) < 0.05  # measured 1 %
    assert np.quantile(np.abs(np.log(ratio)), 0.9) < np.log(1.5)  # single Welch bins scatter (≈ 38 averages)
    octaves = np.array_split(ratio, 8)
    assert all(abs(np.mean(o) - 1) < 0.15 for o in octaves)  # band averages
    same = roads.iso8608_road("C", speed=v, duration=400.0, rate=100.0, seed=3)
    np.testing.assert_array_equal(road.z, same.z)
    assert not np.array_equal(road.z, roads.iso8608_road("C", speed=v, duration=400.0, rate=100.0, seed=4).z)
    assert roads.iso8608_road("d", speed=v, duration=400.0, rate=100.0, seed=3).z.std() == pytest.approx(
        2 * road.z.std())


def test_short_iso8608_road_drops_waves_longer_than_the_road():
    v, duration, rate = 30 / 3.6, 5.0, 200.0
    road = roads.iso8608_road("B", speed=v, duration=duration, rate=rate)
    df = rate / road.t.size
    assert np.var(road.z) == pytest.approx(roads.iso8608_variance("B", (df / 2 / v, roads.N_RANGE[1])), rel=1e-6)


def test_sine_sweep_keeps_the_acceleration():
    road = roads.sine_sweep_road(f_start=1.0, f_end=15.0, sweep_rate=10.0, acceleration=2.0, rate=500.0)
    assert road.duration == pytest.approx(140.0)
    acc = np.gradient(road.z_dot, road.t)
    late = road.t > 40  # above 5 Hz the amplitude varies slowly
    assert np.max(np.abs(acc[late])) == pytest.approx(2.0, rel=0.03)
    assert road.z[0] == 0 and np.max(np.abs(road.z)) <= 2.0 / (2 * np.pi) ** 2 * 1.001


def test_corrugation_road():
    road = roads.corrugation_road(wavelength=0.5, amplitude=0.02, speed=10.0, duration=3.0, rate=1000.0, start=1.0)
    assert np.all(road.z[road.t < 1.0] == 0)
    assert road.at(1.0 + 0.25 * 0.05) == pytest.approx(0.02, rel=2e-3)  # a quarter period of 20 Hz (linear lookup)
    assert road.at(1.05) == pytest.approx(0.0, abs=1e-12)


def _write(tmp_path, text, name="p.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_round_trips(tmp_path):
    original = roads.corrugation_road(duration=1.0, rate=500.0)
    rows = "\n".join(f"{float(t)!r},{float(z) * 1000!r}" for t, z in zip(original.t, original.z, strict=True))
    road = roads.road_from_csv(_write(tmp_path, "# profile\nt_s,z_mm\n" + rows + "\n"))
    assert road.rate == pytest.approx(500.0)
    np.testing.assert_allclose(road.z, original.z, atol=1e-12)
    text = "x_mm;height_mm\n1000;0\n\n# a comment\n1500;2,5\n2000;5\n"
    road = roads.road_from_csv(_write(tmp_path, text), speed=5.0, rate=100.0)
    assert road.duration == pytest.approx(0.2) and road.at(0.1) == pytest.approx(0.0025)
    ms = roads.road_from_csv(_write(tmp_path, "T_MS,Z_M\n0,0\n10,1\n20,2\n"))
    assert ms.rate == pytest.approx(100.0) and ms.z[-1] == 2


@pytest.mark.parametrize(("text", "speed", "words"), [
    ("t_s,z_mm\n0,0\n0.1,abc\n", None, "p.csv:3: column 2 (z_mm): 'abc' is not a number"),
    ("t_s,z_mm\n0,0\n0.1,\n", None, "p.csv:3: column 2 (z_mm): the cell is empty"),
    ("t_s,z_mm\n0,0\n0.1,1,2\n", None, "p.csv:3: the row has 3 cells"),
    ("t_s\n0\n0.1\n", None, "p.csv:1: no height column"),
    ("z_mm\n0\n0.1\n", None, "p.csv:1: no time or distance column"),
    ("t_h,z_mm\n0,0\n1,1\n", None, "p.csv:1: column 1 (t_h): unknown unit for time"),
    ("z_in,t_s\n0,0\n1,1\n", None, "p.csv:1: column 1 (z_in): unknown unit for height"),
    ("speed_kph,z_mm\n0,0\n1,1\n", None, "p.csv:1: column 1 (speed_kph): unknown column"),
    ("t_s,x_m,z_m\n0,0,0\n1,1,1\n", None, "p.csv:1: column 2 (x_m): column 1 (t_s) already gives"),
    ("t_s,z_m\n0,0\n0.2,1\n0.2,2\n", None, "p.csv:4: column 1 (t_s): time 0.2 does not increase past 0.2 on line 3"),
    ("x_m,z_m\n0,0\n1,1\n", None, "p.csv:1: column 1 (x_m): the profile is over distance; give it a speed"),
    ("x_m,z_m\n0,0\n1,1\n", -1.0, "--speed: must be a finite number > 0 km/h, got -3.6"),
    ("t_s,z_m\n0,0\n", None, "p.csv: only 1 data row"),
    ("t_s,z_m\n0,0\n0.001,1\n", None, "p.csv: the profile of 2 rows lasts 0.001 s; 0.001 s at 1000 Hz is 2 samples"),
    ("t_s,z_m\n0,0\n1,1\n", 10.0, "--speed: "),
    ("# nothing\n", None, "p.csv: the file has no header row"),
    ("t_s,z_m\n0,0\n1,inf\n", None, "p.csv:3: column 2 (z_m): 'inf' is not a finite number"),
])
def test_csv_errors(tmp_path, text, speed, words):
    path = _write(tmp_path, text)
    with pytest.raises(MrvalveError) as info:
        roads.road_from_csv(path, speed=speed)
    assert words in str(info.value)


def test_csv_missing_file(tmp_path):
    with pytest.raises(MrvalveError, match="nope.csv: file not found"):
        roads.road_from_csv(tmp_path / "nope.csv")


@pytest.mark.parametrize(("call", "words"), [
    (lambda: roads.step_road(speed=0), "--speed: must be a finite number > 0 km/h, got 0"),
    (lambda: roads.step_road(rate=-1), "--rate: must be a finite number > 0 Hz"),
    (lambda: roads.step_road(duration=0), "--duration: must be a finite number > 0 s"),
    (lambda: roads.step_road(at=5.0), "--at: the step at 5.0 s"),
    (lambda: roads.step_road(rise_length=0.001), "--rise-length: the 0.001 m rise"),
    (lambda: roads.iso8608_road("J"), "--class: unknown ISO 8608 class 'J'"),
    (lambda: roads.iso8608_road(speed=100.0, rate=100.0), "--speed: the road reaches"),
    (lambda: roads.iso8608_road(n_range=(1.0, 0.5)), "--n-range: need 0 < low < high"),
    (lambda: roads.sine_sweep_road(f_start=0), "--f-start: must be a finite number > 0 Hz"),
    (lambda: roads.sine_sweep_road(f_start=5, f_end=4), "--f-end: 4 Hz must be above the start frequency"),
    (lambda: roads.sine_sweep_road(sweep_rate=0), "--sweep-rate"),
    (lambda: roads.sine_sweep_road(rate=20.0), "--f-end: the road reaches 15 Hz"),
    (lambda: roads.corrugation_road(wavelength=0.01), "--speed: the road reaches"),
    (lambda: roads.corrugation_road(amplitude=-1), "--amplitude: must be a finite number > 0 m"),
    (lambda: roads.corrugation_road(start=99), "--start: the corrugation's start at 99 s must be within the road"),
    (lambda: roads.step_road(duration=1e6), "--duration: 1e+06 s at 1000 Hz is 1000000001 samples, over"),
    (lambda: roads.step_road(duration=0.001), "--duration: 0.001 s at 1000 Hz is 2 samples, fewer than the 3"),
    (lambda: roads.iso8608_road("D", seed=-1), "--seed: must be a whole number >= 0, got -1"),
    (lambda: roads.iso8608_road("D", speed=0.001 / 3.6), "--speed: 0.001 km/h for 20 s covers 0.00556 m of road"),
])
def test_argument_errors(call, words):
    with pytest.raises(MrvalveError) as info:
        call()
    assert words in str(info.value)


def test_a_short_slow_iso_road_warns_with_the_share_it_holds():
    with pytest.warns(MrvalveWarning, match=r"holds \d+ % of the class's variance \(bound 50 %"):
        roads.iso8608_road("D", speed=1.0, duration=10.0)


@pytest.mark.parametrize(("args", "words"), [
    (("",), "--road '': empty"),
    ((".",), "--road '.': is a folder"),
    (("sine", 20.0), "--speed: the sine sweep is a time signal"),
    (("step", None, None, 3), "--seed: only a random (ISO 8608) road has a seed"),
    (("step", None, 0.5), "--duration: the step at 1.0 s must be within the road"),
    (("step", 600.0), "--speed: the 0.1 m rise lasts"),
    (("D", 2000 / 3.6), "--speed: the road reaches"),
    (("corrugation", 2000 / 3.6), "--speed: the road reaches"),
])
def test_named_roads_name_the_cli_option(args, words):
    with pytest.raises(MrvalveError) as info:
        roads.named_road(*args)
    assert str(info.value).startswith(words), str(info.value)


def test_named_roads_honour_duration_on_a_sweep_and_a_csv(tmp_path):
    assert roads.named_road("sine", duration=2.0).duration == pytest.approx(2.0)
    path = _write(tmp_path, "t_s,z_mm\n0,0\n1,1\n2,0\n3,1\n")
    assert roads.named_road(str(path), duration=1.5).duration == pytest.approx(1.5, abs=2e-3)
    with pytest.raises(MrvalveError, match="--duration: 9 s is longer than the 3 s profile"):
        roads.named_road(str(path), duration=9.0)
