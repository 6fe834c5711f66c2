"""Ride and strut figures of a design point: the `ride:` section, `system_columns`, their column names."""

from __future__ import annotations

import copy
import math

import pytest
import shipped
import yaml

from mrvalve.base.errors import ConfigError
from mrvalve.case import case_of
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.evaluation.figures import RIDE_QUANTITIES, is_figure, parse_column
from mrvalve.io.yamlsource import parse_yaml
from mrvalve.system import figures as system_figures
from mrvalve.system.figures import system_columns
from mrvalve.system.ridespec import check_ride, ride_spec, sky_name
from mrvalve.system.spec import GRAVITY

MR4S4 = shipped.MR4S4
SHORT_RIDE = {"roads": [{"name": "D", "iso8608": "D", "speed_kmh": 50, "duration_s": 3, "seed": 1}],
              "settings": ["soft_0", "lock"]}


def _with_ride(design, ride: dict, source: str = "x.yaml"):
    raw = copy.deepcopy(design.raw)
    raw["ride"] = ride
    return design_from_dict(raw, source)


# -- the ride section -------------------------------------------------------------------------------
def _spec(design, text: str):
    return ride_spec(design, parse_yaml(text, "ride.yaml"))


def test_the_ride_section_parses_roads_cases_and_units(design):
    spec = _spec(design, "ride:\n  roads:\n    - {name: D, iso8608: d, speed_kmh: 36, duration_s: 4, seed: 2}\n"
                         "    - {name: step, step_mm: 50}\n  settings: [soft_0, lock]\n  skyhook: [2000, 1500.5]\n"
                         "  delay_ms: 10\n  settle_s: 0.5\n")
    iso, step = spec.roads
    assert dict(iso.args) == {"road_class": "D", "speed": pytest.approx(10.0), "duration": 4.0, "seed": 2}
    assert dict(step.args)["height"] == pytest.approx(0.05) and dict(step.args)["speed"] == pytest.approx(30 / 3.6)
    assert [c.name for c in spec.cases] == ["soft_0", "lock", "sky2000", "sky1500p5"]
    assert spec.cases[2].setting == "soft_0" and spec.cases[2].gain == 2000
    assert spec.settings == ("soft_0", "lock")
    assert (spec.delay, spec.settle) == (pytest.approx(0.01), 0.5)
    assert iso.build().duration == pytest.approx(4.0)
    assert sky_name(2e4) == "sky20000"
    assert ride_spec(design) is None  # the shipped mr4s4 config has no ride section


BAD = [
    ("    - {name: D, potholes: 3}\n", "ride.roads[0].potholes", 3, "unknown road kind"),
    ("    - {name: D, iso8608: D, speed_kmh: 0}\n", "ride.roads[0].speed_kmh", 3, "> 0"),
    ("    - {name: D, iso8608: D, speed_kmh: -50}\n", "ride.roads[0].speed_kmh", 3, "> 0"),
    ("    - {name: D, iso8608: Q}\n", "ride.roads[0].iso8608", 3, "class"),
    ("    - {name: D, iso8608: D, step_mm: 50}\n", "ride.roads[0]", 3, "two road kinds"),
    ("    - {name: D, step_mm: 50, seed: 1}\n", "ride.roads[0].seed", 3, "unknown key"),
    ("    - {name: D.1, iso8608: D}\n", "ride.roads[0].name", 3, "letters"),
    ("    - {name: D, iso8608: D}\n    - {name: D, step_mm: 5}\n", "ride.roads[1]", 4, "twice"),
    ("    - {name: D, iso8608: D}\n  settings: [soft_0, sofft]\n", "ride.settings[1]", 4, "no setting named"),
    ("    - {name: D, iso8608: D}\n  skyhook_setting: firm\n", "ride.skyhook_setting", 4, "no setting named"),
    ("    - {name: D, iso8608: D}\n  skyhook: [-5]\n", "ride.skyhook[0]", 4, ">= 0"),
    ("    - {name: D, iso8608: D}\n  settle: 1\n", "ride.settle", 4, "unknown key"),
]


@pytest.mark.parametrize(("roads", "key", "line", "words"), BAD, ids=[b[1] for b in BAD])
def test_ride_section_mistakes_name_file_line_and_key(design, roads, key, line, words):
    with pytest.raises(ConfigError) as exc:
        _spec(design, "ride:\n  roads:\n" + roads)
    assert exc.value.key == key and words in exc.value.message
    assert exc.value.where == f"ride.yaml:{line}"


def test_a_design_read_from_a_file_is_located_in_it(design, tmp_path):
    raw = copy.deepcopy(design.raw)
    raw["ride"] = {"roads": [{"name": "D", "iso8608": "D", "speed_kmh": 0}]}
    path = tmp_path / "car.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        ride_spec(load_design(path))
    assert exc.value.key == "ride.roads[0].speed_kmh"
    assert exc.value.where.startswith(f"{path}:") and exc.value.where.split(":")[-1].isdigit()


def test_road_mistakes_only_the_constructor_finds_are_config_errors(design):
    spec = _spec(design, "ride:\n  roads:\n    - {name: s, step_mm: 50, at_s: 5, duration_s: 3}\n")
    with pytest.raises(ConfigError) as exc:
        check_ride(spec)
    assert exc.value.key == "ride.roads[0].at_s" and exc.value.where == "ride.yaml:3" and "--" not in str(exc.value)
    spec = _spec(design, "ride:\n  roads:\n    - {name: D, iso8608: D, duration_s: 2}\n  settle_s: 2\n")
    with pytest.raises(ConfigError, match="settle_s"):
        check_ride(spec)


# -- the figures ------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def columns(design, table):
    return _columns(_with_ride(design, SHORT_RIDE), table)


def _columns(design, table):
    """`system_columns` on the specs of the design's case."""
    case = case_of(design)
    return system_columns(design, table, case.evaluation, case.system, case.ride)


def test_system_columns_of_the_shipped_strut(design, columns):
    expected = ["strut.static_pressure", "strut.lock.blocking_dp", "strut.lock.blocking_force",
                *(f"ride.D.{case}.{q}" for case in ("soft_0", "lock") for q in RIDE_QUANTITIES)]
    assert list(columns) == expected
    events = ("stop_contacts", "stop_time", "stop_force_max", "lift_off_time")  # none on this short ride
    assert all(math.isfinite(v) and (v >= 0 if n.rsplit(".", 1)[1] in events else v > 0) for n, v in columns.items())
    assert columns["ride.D.soft_0.wb_rms"] < columns["ride.D.lock.wb_rms"]  # thesis §7.2: soft rides better
    static = design.raw["vehicle"]["sprung_mass_kg"] * GRAVITY
    area = static / (columns["strut.static_pressure"] * 1e5)
    assert columns["strut.lock.blocking_force"] == pytest.approx(
        area * (columns["strut.static_pressure"] + columns["strut.lock.blocking_dp"]) * 1e5
        + design.raw["strut"]["friction_N"])
    assert 1.2 * static < columns["strut.lock.blocking_force"] < 3 * static  # the thesis valve: ≈ 1.64 × static
    assert 5 < columns["ride.D.soft_0.travel_rms"] < 100  # mm, not m
    for name in columns:
        assert is_figure(name) and parse_column(name).unit


def test_the_valve_map_is_built_once_per_design(design, table, monkeypatch):
    calls = []
    original = system_figures.strut_valve_map

    def counting(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(system_figures, "strut_valve_map", counting)
    ride = {"roads": [{"name": "a", "step_mm": 20, "duration_s": 1.5},
                      {"name": "b", "corrugation_mm": 5, "duration_s": 1.5}], "settings": ["soft_0", "hard_0"]}
    out = _columns(_with_ride(design, ride), table)
    assert len(calls) == 1
    assert {n.rsplit(".", 1)[0] for n in out if n.startswith("ride.")} == {
        "ride.a.soft_0", "ride.a.hard_0", "ride.b.soft_0", "ride.b.hard_0"}


def test_no_strut_or_ride_section_no_system_figures(design, table):
    raw = {k: v for k, v in design.raw.items() if k not in ("strut", "vehicle")}
    assert _columns(design_from_dict(raw), table) == {}


def test_only_the_strut_section_gives_the_strut_figures(design, table):
    assert list(_columns(design, table)) == ["strut.static_pressure", "strut.lock.blocking_dp",
                                                   "strut.lock.blocking_force"]


def test_column_names_units_labels_and_sense():
    wb = parse_column("ride.D.soft_0.wb_rms")
    assert (wb.scope, wb.where, wb.quantity, wb.unit, wb.sense) == ("ride", "D.soft_0", "wb_rms", "m/s²", "min")
    assert wb.label == "ride on D, soft_0: BS 6841 Wb-weighted RMS acceleration (m/s²)"
    assert parse_column("ride.step.sky2000.travel_rms").unit == "mm"
    assert parse_column("ride.D.lock.tyre_load_rms").label.endswith("RMS dynamic tyre load (N)")
    force = parse_column("strut.lock.blocking_force")
    assert (force.scope, force.where, force.unit, force.sense) == ("strut", "lock", "N", "max")
    assert parse_column("strut.static_pressure").label == "strut: static pressure (bar)"
    # a state of a coil named "ride" is still a state column
    assert parse_column("ride.gap_H_kApm").scope == "state"
    assert not is_figure("ride.D.soft_0.nonsense")
