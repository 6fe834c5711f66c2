"""The system figures (plots/system.py): each writes non-empty PNGs under the expected names."""

from __future__ import annotations

import numpy as np
import pytest
import shipped
from ride_doubles import LinearStrut

from mrvalve.base.errors import MrvalveError
from mrvalve.design.parser import load_design
from mrvalve.evaluation.spec import eval_spec
from mrvalve.plots.system import _ride_panels, ride_comparison_plot, ride_plots, setting_group, strut_plots
from mrvalve.system.quarter_car import ride, ride_figures, ride_for
from mrvalve.system.roads import iso8608_road
from mrvalve.system.spec import GRAVITY, system_spec
from mrvalve.system.strut import strut_characterisation
from mrvalve.tables.store import load_table

MR4S4 = shipped.MR4S4
MIN_PNG_BYTES = 10_000


@pytest.fixture(scope="module")
def world():
    return load_design(MR4S4), load_table(shipped.WIDE_TABLE)


def _specs(world):
    """The strut-and-vehicle and the evaluation specs of the world's design."""
    return system_spec(world[0]), eval_spec(world[0])


@pytest.fixture(scope="module")
def char(world):
    return strut_characterisation(*world, *_specs(world), names=("soft_0", "lock"), velocities=(0.05,),
                                  cycles=1, step=5e-4)


@pytest.fixture(scope="module")
def road():
    return iso8608_road("D", 50 / 3.6, duration=3.0, seed=1)


@pytest.fixture(scope="module")
def rides(world, road):
    return {"soft_0": ride_for(*world, *_specs(world), road, "soft_0"),
            "skyhook 3000": ride_for(*world, *_specs(world), road, "soft_0", skyhook=3000.0)}


def _written(paths, names):
    assert [p.name for p in paths] == names
    for p in paths:
        assert p.stat().st_size > MIN_PNG_BYTES, p


def test_setting_groups():
    assert [setting_group(n) for n in ("soft_0", "medium_70", "hard_100", "large_coils", "lock", "explicit")] == [
        "soft", "medium", "hard", "large_coils", "lock", "explicit"]


def test_strut_plots(char, tmp_path):
    paths = strut_plots(char, tmp_path / "strut")
    _written(paths, ["strut_force_displacement_soft.png", "strut_force_displacement_lock.png",
                     "strut_force_velocity.png", "strut_accumulators.png"])
    with pytest.raises(MrvalveError, match="none of soft_0, lock was run at 123 mm/s"):
        strut_plots(char, tmp_path / "other", velocity=0.123)


@pytest.mark.slow  # 1-7 s: in the slow tier, so the edit loop stays under 2.5 min
def test_ride_plots(world, rides, tmp_path):
    car = system_spec(world[0]).vehicle
    sky = rides["skyhook 3000"]
    paths = ride_plots(sky, tmp_path, ride_figures(sky), locked_frequency=car.locked_frequency, name="sky")
    _written(paths, ["sky_time.png", "sky_transmissibility.png", "sky_spectra.png"])


def test_the_time_plot_leaves_out_what_a_ride_lacks(world, road, rides):
    full = [label for label, _ in _ride_panels(rides["soft_0"])]
    assert full[-2:] == ["pressure (bar)", "damping-coil current (A)"]
    run = ride(LinearStrut(20e3, 0.0, 497 * GRAVITY), system_spec(world[0]).vehicle, road, 497 * GRAVITY, duration=1.0)
    assert np.all(np.isnan(run.p_strut)) and np.all(np.isnan(run.currents))
    assert [label for label, _ in _ride_panels(run)] == full[:-2]


def test_ride_comparison_plot(rides, tmp_path):
    path = ride_comparison_plot(rides, tmp_path / "compare" / "ride_comparison.png")
    assert path.name == "ride_comparison.png" and path.stat().st_size > MIN_PNG_BYTES
    with pytest.raises(MrvalveError, match="at least one ride"):
        ride_comparison_plot({}, tmp_path / "none.png")
