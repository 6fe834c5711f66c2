"""Tests of mrvalve.materials.wires: wire tables, resistance and winding fill."""

import csv
import math
from importlib import resources

import pytest

from mrvalve.materials.wires import (
    ABSOLUTE_ZERO_C,
    COPPER_ALPHA20,
    COPPER_RHO20,
    COPPER_USUAL_RANGE_C,
    COPPER_ZERO_RESISTIVITY_C,
    ORTHOCYCLIC_IDEAL_FILL,
    Wire,
    copper_fraction,
    copper_resistivity,
    resistance,
    turns_that_fit,
    winding_area_needed,
    wire_from_spec,
)


def _rows(name):
    text = (resources.files("mrvalve") / "data" / name).read_text("utf-8")
    return list(csv.DictReader(ln for ln in text.splitlines() if not ln.startswith("#")))


AWG_ROWS = _rows("wires_awg.csv")
METRIC_ROWS = _rows("wires_metric.csv")


def test_tables_loaded():
    assert [int(r["AWG"]) for r in AWG_ROWS] == list(range(20, 41))
    assert len(METRIC_ROWS) == 21


@pytest.mark.parametrize("n", range(20, 41))
def test_awg_bare_diameter_formula(n):
    wire = wire_from_spec({"awg": n})
    formula = 0.127e-3 * 92 ** ((36 - n) / 39)
    assert wire.bare_diameter == pytest.approx(formula, rel=0.005)
    assert wire.outer_diameter > wire.bare_diameter
    assert wire.label == f"AWG {n} grade 1"


@pytest.mark.parametrize("row", AWG_ROWS + METRIC_ROWS, ids=lambda r: r.get("AWG") or r["d_nom_mm"])
def test_resistance_per_metre_matches_table(row):
    d = float(row.get("d_bare_mm") or row["d_nom_mm"]) * 1e-3
    r_per_m = COPPER_RHO20 / (math.pi / 4 * d * d)
    assert r_per_m == pytest.approx(float(row["R20_ohm_per_m"]), rel=0.02)


def test_outer_diameters_from_table():
    assert wire_from_spec({"awg": 24}).outer_diameter == pytest.approx(0.551e-3)
    assert wire_from_spec({"awg": 24, "insulation": "grade2"}).outer_diameter == pytest.approx(
        0.577e-3
    )
    # AWG 20-23 only have nominal values
    assert wire_from_spec({"awg": 20}).outer_diameter == pytest.approx(0.851e-3)
    w = wire_from_spec({"diameter_mm": 0.2})
    assert (w.bare_diameter, w.outer_diameter) == pytest.approx((0.2e-3, 0.226e-3))
    assert w.label == "0.200 mm grade 1"
    w2 = wire_from_spec({"diameter_mm": 0.4, "insulation": "grade2"})
    assert w2.outer_diameter == pytest.approx(0.459e-3) and w2.label == "0.400 mm grade 2"
    assert wire_from_spec({"diameter_mm": 1.0}).outer_diameter == pytest.approx(1.062e-3)


def test_metric_near_match_and_estimate():
    near = wire_from_spec({"diameter_mm": 0.201})
    assert near.bare_diameter == pytest.approx(0.2e-3) and near.label == "0.200 mm grade 1"
    odd = wire_from_spec({"diameter_mm": 0.212})
    assert odd.bare_diameter == pytest.approx(0.212e-3)
    assert 0.226e-3 < odd.outer_diameter < 0.252e-3
    assert "not an IEC 60317 size" in odd.label
    tiny = wire_from_spec({"diameter_mm": 0.05})
    assert tiny.outer_diameter == pytest.approx(0.05e-3 * 0.117 / 0.100)
    assert "nearest" in tiny.label


def test_outer_diameter_override():
    w = wire_from_spec({"awg": 30, "outer_diameter_mm": 0.3})
    assert w.outer_diameter == pytest.approx(0.3e-3)
    assert w.bare_diameter == pytest.approx(0.2546e-3)
    assert "0.300 mm given" in w.label


@pytest.mark.parametrize(
    "spec, key",
    [
        ({"awg": 19}, "awg"),
        ({"awg": 41}, "awg"),
        ({"awg": "thirty"}, "awg"),
        ({"awg": 30.5}, "awg"),
        ({"diameter_mm": -0.2}, "diameter_mm"),
        ({"diameter_mm": 0}, "diameter_mm"),
        ({"diameter_mm": "x"}, "diameter_mm"),
        ({"awg": 30, "insulation": "grade3"}, "insulation"),
        ({"awg": 30, "gauge": 3}, "gauge"),
        ({"awg": 30, "diameter_mm": 0.2}, "awg/diameter_mm"),
        ({}, "awg/diameter_mm"),
        ({"awg": 30, "outer_diameter_mm": 0.1}, "outer_diameter_mm"),
        ({"awg": 30, "outer_diameter_mm": -1}, "outer_diameter_mm"),
    ],
)
def test_bad_wire_specs_name_the_key(spec, key):
    with pytest.raises(ValueError) as err:
        wire_from_spec(spec)
    assert str(err.value).startswith(key)


def test_wire_validation():
    with pytest.raises(ValueError):
        Wire("bad", 0.2e-3, 0.1e-3)
    with pytest.raises(ValueError):
        Wire("bad", -1.0, 0.1e-3)


def test_copper_resistivity():
    assert copper_resistivity(20.0) == COPPER_RHO20
    assert copper_resistivity(120.0) == pytest.approx(COPPER_RHO20 * (1 + 100 * COPPER_ALPHA20))
    assert copper_resistivity(-20.0) < COPPER_RHO20


@pytest.mark.parametrize("temperature", [-300.0, -273.15, -250.0, COPPER_ZERO_RESISTIVITY_C])
def test_copper_resistivity_refuses_where_the_linear_law_gives_no_resistance(temperature):
    """Below -234.45 C the linear law would give rho <= 0 (R = -5.2 ohm at -300 C in issue 12)."""
    with pytest.raises(ValueError, match="temperature_C: .* no positive resistivity"):
        copper_resistivity(temperature)
    with pytest.raises(ValueError):
        resistance(100, 0.1, wire_from_spec({"diameter_mm": 0.2}), temperature_c=temperature)


def test_copper_temperature_limits():
    assert abs(COPPER_ZERO_RESISTIVITY_C + 234.45) < 0.01
    assert ABSOLUTE_ZERO_C < COPPER_ZERO_RESISTIVITY_C < COPPER_USUAL_RANGE_C[0]
    assert copper_resistivity(COPPER_ZERO_RESISTIVITY_C + 1.0) > 0.0


def test_resistance_value_and_temperature():
    w = wire_from_spec({"diameter_mm": 0.2})
    # 100 turns x 0.1 m = 10 m of 0.2 mm wire; table R20 = 0.5488 ohm/m
    r20 = resistance(100, 0.1, w)
    assert r20 == pytest.approx(5.488, rel=1e-3)
    r80 = resistance(100, 0.1, w, temperature_c=80.0)
    assert r80 / r20 == pytest.approx(1 + 0.00393 * 60, rel=1e-12)
    assert resistance(200, 0.1, w) == pytest.approx(2 * r20)
    with pytest.raises(ValueError):
        resistance(-1, 0.1, w)


def test_fill_functions_consistent():
    w = wire_from_spec({"awg": 30})
    for fill in (0.7, 1.0, ORTHOCYCLIC_IDEAL_FILL):
        for n in (0, 1, 7, 200, 1035, 12345):
            area = winding_area_needed(n, w, fill)
            assert turns_that_fit(area, w, fill) == n
            assert turns_that_fit(area * (1 - 1e-6), w, fill) == max(n - 1, 0)
    area = 30e-6
    n = turns_that_fit(area, w, 0.9)
    assert winding_area_needed(n, w, 0.9) <= area < winding_area_needed(n + 1, w, 0.9)
    assert n == math.floor(0.9 * area / w.outer_diameter**2)
    with pytest.raises(ValueError):
        turns_that_fit(area, w, 0.0)


def test_fill_convention_limits():
    assert pytest.approx(2 / math.sqrt(3), rel=1e-12) == ORTHOCYCLIC_IDEAL_FILL
    w = wire_from_spec({"diameter_mm": 0.25})
    # docs/data_sources.md §3: ideal hexagonal packing of 0.25 mm grade-1 wire gives ~72 % copper
    assert copper_fraction(ORTHOCYCLIC_IDEAL_FILL, w) == pytest.approx(0.72, abs=0.01)
    assert copper_fraction(1.0, w) == pytest.approx(math.pi / 4 * (0.25 / 0.281) ** 2)
