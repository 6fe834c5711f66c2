"""Ride and strut figures in sweeps and the optimiser: the columns, --jobs, and constraint margins.

The sweep runs the MR4S4 config (the 1.21 mm valve) at two gaps on a 4 × 4 current grid with a coarse
mesh, over a 2 s class D road: a point takes a few seconds.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest
import shipped
import yaml

from mrvalve.base.errors import ConfigError
from mrvalve.studies.optimise import load_study
from mrvalve.studies.optimise.result import constraint_rows, with_constraints
from mrvalve.studies.optimise.spec import Constraint
from mrvalve.studies.point import PointResult
from mrvalve.studies.sweep import run_sweep

MR4S4 = shipped.MR4S4
RIDE_COMFORT = shipped.CONFIGS / "optimise" / "ride_comfort.yaml"
GRID = {"currents": {"small": {"min": -0.15, "max": 0.6, "steps": 4}, "large": {"min": -0.3, "max": 1.3, "steps": 4}}}
RIDE = {"roads": [{"name": "D", "iso8608": "D", "speed_kmh": 50, "duration_s": 2, "seed": 1}], "settings": ["soft_0"]}


def _config(folder: Path, **sections) -> Path:
    raw = yaml.safe_load(MR4S4.read_text(encoding="utf-8"))
    raw.update({"solver": {"h_max": 2.0}, "tables": GRID, "ride": RIDE}, **sections)
    path = folder / "car.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    folder = tmp_path_factory.mktemp("ride_sweep")
    config = _config(folder, sweep={"parameters": {"geometry.gap": [1.0, 1.4]}})
    one = run_sweep(config, folder / "one", jobs=1, cache_dir=folder / "cache")
    two = run_sweep(config, folder / "two", jobs=2, cache_dir=folder / "cache")
    return one, two


@pytest.mark.slow  # the two-gap sweep, run with one and two jobs: 10-50 s
def test_a_sweep_with_a_ride_section_has_the_ride_and_strut_columns(sweeps):
    rows = sweeps[0].rows
    assert (rows["error"] == "").all()
    for column in ("ride.D.soft_0.wb_rms", "ride.D.soft_0.tyre_load_rms", "strut.lock.blocking_force"):
        assert rows[column].notna().all() and (rows[column] > 0).all()
    narrow, wide = rows.iloc[0], rows.iloc[1]
    assert wide["strut.lock.blocking_force"] < narrow["strut.lock.blocking_force"]  # less yield ΔP
    assert wide["off.dp_max_flow_bar"] < narrow["off.dp_max_flow_bar"]  # less viscous damping


@pytest.mark.slow
def test_ride_rows_are_the_same_with_one_and_two_jobs(sweeps):
    one, two = sweeps
    pd.testing.assert_frame_equal(one.rows, two.rows, check_exact=True)


BAD_ROADS = [  # (road, key, words): mistakes the section finds, and those only the road's constructor finds
    ({"name": "D", "iso8608": "D", "speed_kmh": -1}, "speed_kmh", "> 0"),
    ({"name": "D", "iso8608": "D", "seed": -1}, "seed", ">= 0"),
    ({"name": "D", "iso8608": "D", "duration_s": 40000}, "duration_s", "3600 s a ride may last"),
    ({"name": "D", "iso8608": "D", "speed_kmh": 2000}, "speed_kmh", "lower the speed"),
    ({"name": "D", "iso8608": "D", "duration_s": 0.001}, "duration_s", "fewer than the 3"),
    ({"name": "s", "step_mm": 50, "duration_s": 0.5}, "at_s", "within the road"),
    ({"name": "w", "corrugation_mm": 5, "wavelength_m": 0.01}, "speed_kmh", "wavelength"),
]


@pytest.mark.parametrize(("road", "key", "words"), BAD_ROADS)
def test_a_ride_mistake_fails_the_sweep_before_it_runs_at_its_line(tmp_path, road, key, words):
    config = _config(tmp_path, ride={"roads": [road]}, sweep={"parameters": {"geometry.gap": [1.0, 1.4]}})
    with pytest.raises(ConfigError) as exc:
        run_sweep(config, tmp_path / "out")
    assert exc.value.key == f"ride.roads[0].{key}" and words in exc.value.message
    assert "--" not in exc.value.message  # a config's road names its keys, not CLI options
    assert exc.value.where.startswith(f"{config}:") and exc.value.where.split(":")[-1].isdigit()
    assert not (tmp_path / "out" / "points").exists()


@pytest.mark.parametrize(("road", "key", "words"), BAD_ROADS[1:3])
def test_a_ride_mistake_fails_the_optimiser_at_its_line(tmp_path, road, key, words):
    raw = yaml.safe_load(RIDE_COMFORT.read_text(encoding="utf-8"))
    raw["ride"]["roads"] = [road]
    path = tmp_path / "opt.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        load_study(path, 2, tmp_path)
    assert exc.value.key == f"ride.roads[0].{key}" and words in exc.value.message
    assert exc.value.where.startswith(f"{path}:") and exc.value.where.split(":")[-1].isdigit()


# -- optimiser constraints -------------------------------------------------------------------------
def _result(**figures) -> PointResult:
    base = {"req0.power.value": 20.0, "req0.power.margin": 0.5, "req1.envelope.value": 45.0,
            "req1.envelope.margin": 0.1}
    return PointResult(params={}, figures={**base, **figures}, feasible=True, score=0.1)


def test_constraint_margins_join_the_requirements():
    low = Constraint("strut.lock.blocking_force", 10000.0, False, "k", "f:1")
    high = Constraint("ride.D.soft_0.wb_rms", 1.0, True, "k", "f:2")
    assert low.margin(12000.0) == pytest.approx(0.2) and low.margin(8000.0) == pytest.approx(-0.2)
    assert high.margin(0.8) == pytest.approx(0.2) and high.margin(None) == -math.inf
    assert Constraint("x", 0.0, False, "k", "").margin(0.5) == 0.5  # a zero bound: absolute margin

    met = with_constraints(_result(**{"strut.lock.blocking_force": 12000.0, "ride.D.soft_0.wb_rms": 0.95}),
                           (low, high))
    assert met.feasible and met.score == pytest.approx(0.05)  # the wb_rms margin is now the smallest
    assert met.figures["req2.constraint.value"] == 12000.0
    assert met.figures["req3.constraint.margin"] == pytest.approx(0.05)

    missed = with_constraints(_result(**{"strut.lock.blocking_force": 9000.0, "ride.D.soft_0.wb_rms": 0.5}),
                              (low, high))
    assert not missed.feasible and missed.score == pytest.approx(-0.1)
    rows = constraint_rows(missed, (low, high))
    assert [r["passed"] for r in rows] == [False, True] and rows[0]["unit"] == "N"
    assert rows[0]["description"] == "strut.lock.blocking_force ≥ 10000"

    error = PointResult(params={}, error="does not fit")
    assert with_constraints(error, (low,)) is error


def test_the_constraints_section_of_the_shipped_ride_optimiser(tmp_path):
    study = load_study(RIDE_COMFORT, 2, tmp_path)
    c, stops = study.spec.constraints
    assert (c.column, c.bound, c.upper) == ("strut.lock.blocking_force", 9750.0, False)
    assert (stops.column, stops.bound, stops.upper) == ("ride.D.soft_0.stop_contacts", 0.0, True)
    assert c.where.startswith(f"{RIDE_COMFORT}:")
    assert study.spec.objectives[0].column == "ride.D.soft_0.wb_rms"
    assert study.n_constraints == 4  # power, envelope radius, the blocking force, no stop contact
    assert study.start() is not None  # the thesis valve is the first design


def test_coil_counts_keep_the_ride_columns_and_rename_the_strut_coils(tmp_path):
    three = load_study(RIDE_COMFORT, 3, tmp_path)
    assert three.spec.objectives[0].column == "ride.D.soft_0.wb_rms"
    assert three.spec.constraints[0].column == "strut.lock.blocking_force"
    assert (three.raw["strut"]["damping_coil"], three.raw["strut"]["blocking_coil"]) == ("small", "large")
    with pytest.raises(ConfigError) as exc:
        load_study(RIDE_COMFORT, 1, tmp_path)
    assert exc.value.key == "--coils" and "strut needs two" in exc.value.message


@pytest.mark.parametrize(("constraints", "key"), [
    ({"strut.lock.blocking_force": {}}, "optimise.constraints.strut.lock.blocking_force"),
    ({"strut.lock.blocking_force": {"minimum": 5}}, "optimise.constraints.strut.lock.blocking_force.minimum"),
    ({"strut.lock.blocking_force": {"min": 5, "max": 4}}, "optimise.constraints.strut.lock.blocking_force.max"),
    ({"strut.lock.blocking_force": {"min": "lots"}}, "optimise.constraints.strut.lock.blocking_force.min"),
    ({"req0.power.margin": {"min": 0}}, "optimise.constraints.req0.power.margin"),
])
def test_bad_constraints_name_file_line_and_key(tmp_path, constraints, key):
    raw = yaml.safe_load(RIDE_COMFORT.read_text(encoding="utf-8"))
    raw["optimise"]["constraints"] = constraints
    path = tmp_path / "opt.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        load_study(path, 2, tmp_path)
    assert exc.value.key == key
    assert exc.value.where.startswith(f"{path}:") and exc.value.where.split(":")[-1].isdigit()


def test_the_summary_states_each_objective_at_the_best_design():
    from types import SimpleNamespace

    from mrvalve.studies.optimise.report import objective_lines
    from mrvalve.studies.optimise.spec import Objective

    result = SimpleNamespace(
        objectives=(Objective("score", "max", "optimise.objectives.score", "c.yaml:1"),
                    Objective("ride.D.soft_0.wb_rms", "min", "optimise.objectives.ride.D.soft_0.wb_rms", "c.yaml:2")),
        best=SimpleNamespace(figures={"ride.D.soft_0.wb_rms": 1.0314}))
    assert objective_lines(result) == ["objective ride.D.soft_0.wb_rms (min) = 1.031 m/s²"]
