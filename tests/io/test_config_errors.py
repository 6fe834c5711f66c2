"""Every config mistake is one clear ConfigError naming its key path and file:line; the CLI prints it cleanly.

Bad configs are written to `tmp_path` from a copy of configs/dual_coil_051.yaml (template form) or of a
small explicit-region pot core (`POT`). The expected line is found in the written text by a pattern of
the offending key, independently of how mrvalve tracks lines.
"""

from __future__ import annotations

import copy
import math
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import shipped
import yaml
from pot import POT
from typer.testing import CliRunner

from mrvalve.base.errors import ConfigError, MrvalveWarning
from mrvalve.cli import app
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.design.solve import solve_design
from mrvalve.geometry.model import Winding
from mrvalve.materials.wires import resistance, turns_that_fit, wire_from_spec

DUAL = shipped.DUAL


CORE_COIL = {
    "template": "annular_core_coil", "core_radius": 10, "gap": 1, "pole_length": 5,
    "groove_width": 6, "groove_depth": 3, "housing_thickness": 6, "stages": 2,
}


# -- helpers ---------------------------------------------------------------------------------------
def dual() -> dict:
    return yaml.safe_load(DUAL.read_text(encoding="utf-8"))


def pot() -> dict:
    return copy.deepcopy(POT)


def write(tmp_path: Path, cfg: dict | None = None, text: str | None = None) -> Path:
    """Write a config; leaf lists and mappings in flow style so each key has its own line."""
    path = tmp_path / "valve.yaml"
    if text is None:
        text = yaml.safe_dump(cfg, sort_keys=False, default_flow_style=None, width=1000)
    path.write_text(text, encoding="utf-8")
    return path


def line_of(path: Path, pattern: str | tuple[str, int]) -> int:
    """1-based number of the one line of `path` matching regex `pattern` (or of its n-th match)."""
    pattern, nth = (pattern, None) if isinstance(pattern, str) else pattern
    lines = path.read_text(encoding="utf-8").splitlines()
    hits = [i for i, ln in enumerate(lines, 1) if re.search(pattern, ln)]
    if nth is not None:
        return hits[nth]
    assert len(hits) == 1, f"{pattern!r} matches lines {hits}"
    return hits[0]


def error_of(path: Path) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_design(path)
    return info.value


def check(exc: ConfigError, key: str, path: Path, pattern, *phrases: str) -> None:
    """`exc` is one sentence at `key`, placed at the line matching `pattern` (None: no line)."""
    where = str(path) if pattern is None else f"{path}:{line_of(path, pattern)}"
    assert exc.key == key
    assert exc.where == where
    text = str(exc)
    assert text.startswith(f"{where}: {key}: ")
    assert "\n" not in text and not re.search(r"[.!?]\s+[A-Z]", exc.message), text
    for phrase in phrases:
        assert phrase in text


def failing(tmp_path: Path, cfg: dict, key: str, pattern, *phrases: str) -> ConfigError:
    path = write(tmp_path, cfg)
    exc = error_of(path)
    check(exc, key, path, pattern, *phrases)
    return exc


# -- the starting points are good ------------------------------------------------------------------
def test_base_configs_load(tmp_path):
    assert load_design(write(tmp_path, dual())).geometry.coils
    assert load_design(write(tmp_path, pot())).geometry.coils[0].turns == 300


# -- numbers and template parameters ---------------------------------------------------------------
@pytest.mark.parametrize(
    ("key", "value", "phrase"),
    [
        ("gap", 0, "must be > 0 (mm), got 0"),
        ("gap", -0.51, "must be > 0 (mm), got -0.51"),
        ("core_radius", -21.72, "must be > 0 (mm), got -21.72"),
        ("gap", "wide", "must be a number (mm), got 'wide'"),
        ("gap", True, "must be a number (mm), got True"),
        ("pole_length", math.inf, "must be a finite number (mm), got inf"),
        ("pole_length", math.nan, "must be a finite number (mm), got nan"),
    ],
)
def test_bad_template_number(tmp_path, key, value, phrase):
    cfg = dual()
    cfg["geometry"][key] = value
    failing(tmp_path, cfg, f"geometry.{key}", rf"^\s+{key}: ", phrase)


def test_missing_template_parameter(tmp_path):
    cfg = dual()
    del cfg["geometry"]["pole_length"]
    failing(tmp_path, cfg, "geometry.pole_length", r"^geometry:", "is required by template annular_housing_coil")


def test_unknown_template(tmp_path):
    cfg = dual()
    cfg["geometry"]["template"] = "annular_housing"
    failing(tmp_path, cfg, "geometry.template", r"^\s+template: ",
            "must be one of annular_housing_coil, annular_core_coil; got 'annular_housing'")


def test_geometry_without_template_or_regions(tmp_path):
    cfg = dual()
    cfg["geometry"]["templat"] = cfg["geometry"].pop("template")
    failing(tmp_path, cfg, "geometry.templat", r"^\s+templat: ", "unknown key; did you mean 'template'?")
    failing(tmp_path, {"geometry": {}}, "geometry", r"^geometry:", "needs template: (one of", "or regions:")


@pytest.mark.parametrize(
    ("edit", "key", "pattern", "suggestion"),
    [
        (lambda c: c["geometry"].__setitem__("pole_lenght", 16), "geometry.pole_lenght", r"pole_lenght:",
         "pole_length"),
        (lambda c: c.__setitem__("coil", []), "coil", r"^coil:", "coils"),
        (lambda c: c["coils"][1].__setitem__("turn", 5), "coils[1].turn", r"^\s+turn:", "turns"),
        (lambda c: c["coils"][0]["supply"].__setitem__("volts", 5), "coils[0].supply.volts", r"volts: 5",
         "voltage"),
        (lambda c: c.__setitem__("solver", {"hmax": 1}), "solver.hmax", r"hmax: 1", "h_max"),
        (lambda c: c["geometry"]["materials"].__setitem__("cores", "en3a"), "geometry.materials.cores",
         r"cores: en3a", "core"),
    ],
)
def test_unknown_key_suggests_the_close_one(tmp_path, edit, key, pattern, suggestion):
    cfg = dual()
    edit(cfg)
    failing(tmp_path, cfg, key, pattern, f"unknown key; did you mean {suggestion!r}?", "(known: ")


@pytest.mark.parametrize(
    ("text", "line", "phrase"),
    [
        ("name: x\ngeometry:\n  gap: [1, 2\n  core_radius: 3\n", 4, "expected ',' or ']'"),
        ("name: x\ngeometry:\n  gap: 1\n   core_radius: 3\n", 4, "mapping values are not allowed here"),
        ("name: x\ncoils:\n- name: a\n\tturns: 3\n", 4, "invalid YAML"),
    ],
)
def test_yaml_syntax_error_names_the_line(tmp_path, text, line, phrase):
    path = write(tmp_path, text=text)
    exc = error_of(path)
    assert exc.key == "(syntax)"
    assert exc.where == f"{path}:{line}"
    assert str(exc).startswith(f"{path}:{line}: (syntax): invalid YAML: ")
    assert phrase in str(exc)


def test_key_given_twice_names_file_and_line(tmp_path):
    path = write(tmp_path, text="name: a\ngeometry: {}\nname: b\n")
    check(error_of(path), "name", path, r"^name: b", "key given twice")


@pytest.mark.parametrize(
    ("content", "phrase"),
    [(None, "No such file or directory"), (b"name: \xff\xfe\n", "not UTF-8 text")],
)
def test_unreadable_file(tmp_path, content, phrase):
    path = tmp_path / "valve.yaml"
    if content is not None:
        path.write_bytes(content)
    check(error_of(path), "(file)", path, None, "cannot read config", phrase)


@pytest.mark.parametrize(
    ("text", "key", "pattern", "phrase"),
    [
        ("", "geometry", None, "is required but missing"),
        ("name: x\n", "geometry", r"^name:", "is required but missing"),
        ("- 1\n- 2\n", "(top level)", r"^- 1", "must be a mapping of sections"),
    ],
)
def test_missing_or_misshapen_top_level(tmp_path, text, key, pattern, phrase):
    path = write(tmp_path, text=text)
    check(error_of(path), key, path, pattern, phrase)


def test_dict_config_errors_have_no_line():
    cfg = dual()
    cfg["geometry"]["gap"] = -1
    with pytest.raises(ConfigError) as info:
        design_from_dict(cfg)
    assert info.value.key == "geometry.gap"
    assert str(info.value) == "<dict>: geometry.gap: must be > 0 (mm), got -1"


# -- coils that do not fit -------------------------------------------------------------------------
@pytest.mark.parametrize("stack", ["radial", "axial"])
def test_template_coil_too_many_turns(tmp_path, stack):
    cfg = dual()
    cfg["geometry"]["coil_stack"] = stack
    cfg["coils"][1]["turns"] = 100000
    failing(tmp_path, cfg, "coils", r"^coils:", "the coils do not fit their window", "large: 100000 turns need")


def test_template_turns_max_without_room(tmp_path):
    cfg = dual()
    cfg["geometry"]["window_depth"] = 0.05
    cfg["coils"] = [{"name": "only", "turns": "max", "wire": {"diameter_mm": 1.0}, "supply": {"voltage": 12}}]
    failing(tmp_path, cfg, "coils[0]", r"- name: only", "turns: max leaves room for no turn of this wire")


def test_core_coil_too_many_turns_for_groove(tmp_path):
    cfg = dual()
    cfg["geometry"] = dict(CORE_COIL)
    cfg["coils"] = cfg["coils"][:1]
    cfg["coils"][0]["turns"] = 5000
    failing(tmp_path, cfg, "coils[0].turns", r"turns: 5000", "the coil does not fit its window")


def test_explicit_coil_too_many_turns(tmp_path):
    cfg = pot()
    cfg["coils"][0]["turns"] = 3000
    failing(tmp_path, cfg, "coils[0].turns", r"turns: 3000", "3000 turns of 0.315 mm grade 1",
            "region 'winding' has 60.0 mm²", "use fewer turns")


def test_explicit_wire_too_thick_for_turns(tmp_path):
    cfg = pot()
    cfg["coils"][0]["wire"] = {"diameter_mm": 1.0}
    failing(tmp_path, cfg, "coils[0].turns", r"turns: 300", "300 turns of 1.000 mm grade 1",
            "region 'winding' has 60.0 mm²", "a thinner wire")


def test_explicit_windings_list_too_many_turns(tmp_path):
    cfg = pot()
    coil = cfg["coils"][0]
    del coil["region"], coil["turns"]
    coil["windings"] = [{"region": "winding", "turns": 5000}]
    failing(tmp_path, cfg, "coils[0].windings[0].turns", r"turns: 5000", "region 'winding' has 60.0 mm²")


def test_explicit_turns_max_fills_region(tmp_path):
    cfg = pot()
    cfg["coils"][0]["turns"] = "max"
    coil = load_design(write(tmp_path, cfg)).geometry.coils[0]
    assert coil.turns == turns_that_fit(60e-6, wire_from_spec({"diameter_mm": 0.315}), 0.75)


def test_explicit_turns_max_without_room(tmp_path):
    cfg = pot()
    cfg["coils"][0]["turns"] = "max"
    cfg["geometry"]["regions"][6]["rect"] = [7, 7.2, -0.1, 0.1]
    failing(tmp_path, cfg, "coils[0].turns", r"turns: max", "turns: max leaves room for no turn of this wire")


# -- template parts ----------------------------------------------------------------------------------
@pytest.mark.parametrize("depth", [10, 12])
def test_core_coil_groove_through_axis(tmp_path, depth):
    cfg = dual()
    cfg["geometry"] = {**CORE_COIL, "groove_depth": depth}
    cfg["coils"] = cfg["coils"][:1]
    failing(tmp_path, cfg, "geometry.groove_depth", r"groove_depth: ", "cuts through the core axis",
            "groove and axis collide")


def test_core_coil_wrong_number_of_coils(tmp_path):
    cfg = dual()
    cfg["geometry"] = {**CORE_COIL, "stages": 3}
    failing(tmp_path, cfg, "coils", r"^coils:", "with 3 stages takes 1 coil")


def test_core_coil_fractional_stages(tmp_path):
    cfg = dual()
    cfg["geometry"] = {**CORE_COIL, "stages": 2.5}
    failing(tmp_path, cfg, "geometry.stages", r"stages: 2.5", "whole number of stages")


@pytest.mark.parametrize("key", ["region", "polarity"])
def test_template_coil_rejects_explicit_keys(tmp_path, key):
    cfg = dual()
    cfg["coils"][0][key] = "coil_small" if key == "region" else -1
    failing(tmp_path, cfg, f"coils[0].{key}", rf"^\s+{key}: ", "is for explicit regions only")


# -- materials -----------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("edit", "key", "pattern", "phrase"),
    [
        (lambda c: c["geometry"]["materials"].__setitem__("core", "en3b"), "geometry.materials.core",
         r"materials: \{core: en3b", "unknown material 'en3b'; did you mean en3a"),
        (lambda c: c["geometry"]["materials"].__setitem__("fluid", "mrf132dg"), "geometry.materials.fluid",
         r"fluid: mrf132dg", "did you mean mrf_132dg"),
        (lambda c: c["geometry"].__setitem__("background", "aer"), "geometry.background", r"background: aer",
         "did you mean air"),
    ],
)
def test_unknown_template_material(tmp_path, edit, key, pattern, phrase):
    cfg = dual()
    edit(cfg)
    failing(tmp_path, cfg, key, pattern, phrase, "define it under materials:")


def test_unknown_region_material(tmp_path):
    cfg = pot()
    cfg["geometry"]["regions"][0]["material"] = "en3"
    failing(tmp_path, cfg, "geometry.regions[0].material", r"material: en3$", "unknown material 'en3'",
            "did you mean en3a")


@pytest.mark.parametrize(
    ("spec", "key", "pattern", "phrase"),
    [
        ({"bh": [[0, 0], [100, 1.0], [200, 0.9]]}, "materials.mysteel.bh[2]", r"\[200, 0.9\]",
         "B must increase (B = 0.9 after 1.0 T)"),
        ({"bh": [[0, 0], [100, 1.0]], "mu_r": 100}, "materials.mysteel", r"^\s+mysteel:",
         "give only one of bh, mu_r, carlson"),
        ({"mu_r": -3}, "materials.mysteel.mu_r", r"mu_r: -3", "must be positive"),
        ({"mur": 3}, "materials.mysteel.mur", r"^\s+mysteel:", "unknown material key"),
        ({"like": "en3"}, "materials.mysteel.like", r"like: en3", "unknown material 'en3'"),
        ({"carlson": {"phi": 2}}, "materials.mysteel.carlson.phi", r"carlson: \{phi: 2\}", "must be in (0, 1)"),
        (3, "materials.mysteel", r"mysteel: 3", "must be a mapping"),
    ],
)
def test_bad_material_definition(tmp_path, spec, key, pattern, phrase):
    cfg = dual()
    cfg["materials"] = {"mysteel": spec}
    failing(tmp_path, cfg, key, pattern, phrase)


# -- currents and wire -------------------------------------------------------------------------------
def test_coil_without_current(tmp_path):
    cfg = dual()
    del cfg["coils"][0]["supply"]
    failing(tmp_path, cfg, "coils[0]", r"- name: small", "has no current", "supply.voltage",
            "--current small=AMPS")


@pytest.mark.parametrize(
    ("wire", "key", "phrase"),
    [
        ({"awg": 99}, "coils[0].wire.awg", "no table entry for AWG 99 (the table covers AWG 20-40)"),
        ({"awg": "twenty"}, "coils[0].wire.awg", "expected an integer gauge"),
        ({"diameter_mm": -0.2}, "coils[0].wire.diameter_mm", "must be a positive number (got -0.2)"),
        ({"diameter_mm": 0.2, "insulation": "grade3"}, "coils[0].wire.insulation",
         "unknown grade 'grade3' (use grade1 or grade2)"),
        ({"awg": 30, "diameter_mm": 0.2}, "coils[0].wire", "give exactly one of awg or diameter_mm"),
    ],
)
def test_bad_wire(tmp_path, wire, key, phrase):
    cfg = dual()
    cfg["coils"][0]["wire"] = wire
    failing(tmp_path, cfg, key, (r"^\s+wire: ", 0), phrase)


@pytest.mark.parametrize(
    ("key", "value", "phrase"),
    [
        ("current", "lots", "must be a number, got 'lots'"),
        ("turns", 0, "must be > 0, got 0"),
        ("turns", 20.5, "must be an integer, got 20.5"),
        ("fill", 1.2, "must be <= 1.155 (ideal orthocyclic packing), got 1.2"),
        ("fill", 1.16, "must be <= 1.155"),
        ("fill", 0, "must be > 0"),
    ],
)
def test_bad_coil_number(tmp_path, key, value, phrase):
    cfg = dual()
    cfg["coils"][0][key] = value
    failing(tmp_path, cfg, f"coils[0].{key}", (rf"^\s+{key}: ", 0), phrase)


def test_fill_above_orthocyclic_limit_in_explicit_config(tmp_path):
    cfg = pot()
    cfg["coils"][0]["fill"] = 1.16
    failing(tmp_path, cfg, "coils[0].fill", r"fill: 1.16", "ideal orthocyclic packing")


# -- a coil region under a later region: the winding window is what is left -----------------------------
INSERT = {"name": "insert", "material": "en3a", "rect": [9.5, 12, -6, 6]}  # covers the outer half of the winding


def covered(rect: list[float] | None = None) -> dict:
    """The pot core with a steel insert drawn after (so over) the 60 mm² winding."""
    cfg = pot()
    cfg["geometry"]["regions"].append({**INSERT, "rect": rect or INSERT["rect"]})
    return cfg


def test_partly_covered_coil_refuses_turns_that_no_longer_fit(tmp_path):
    cfg = covered()  # 300 turns of 0.315 mm need 48.7 mm² at fill 0.75; 30 mm² are left
    failing(tmp_path, cfg, "coils[0].turns", r"turns: 300", "need 48.7 mm² at fill 0.75",
            "region 'winding' has 30.0 mm² left of its 60.0 mm²", "since later region 'insert' (line ",
            "use fewer turns")
    path = write(tmp_path, cfg)
    assert f"'insert' (line {line_of(path, r'- name: insert')})" in str(error_of(path))


def test_partly_covered_windings_list_names_the_winding(tmp_path):
    cfg = covered()
    coil = cfg["coils"][0]
    del coil["region"], coil["turns"]
    coil["windings"] = [{"region": "winding", "turns": 300}]
    failing(tmp_path, cfg, "coils[0].windings[0].turns", r"turns: 300", "has 30.0 mm² left of its 60.0 mm²")


def test_partly_covered_coil_resistance_and_max_turns_use_what_is_left(tmp_path):
    wire = wire_from_spec({"diameter_mm": 0.315})
    cfg = covered()
    cfg["coils"][0]["turns"] = 150
    whole, left = (load_design(write(tmp_path, c)).geometry.coils[0] for c in (_with_turns(pot(), 150), cfg))
    # the mean turn length follows the remaining window's centroid: r = 8.25 mm, not the rectangle's 9.5 mm
    assert left.resistance == pytest.approx(resistance(150, 2 * math.pi * 8.25e-3, wire))
    assert left.resistance / whole.resistance == pytest.approx(8.25 / 9.5)
    cfg["coils"][0]["turns"] = "max"
    assert load_design(write(tmp_path, cfg)).geometry.coils[0].turns == turns_that_fit(30e-6, wire, 0.75)


def _with_turns(cfg: dict, turns: int) -> dict:
    cfg["coils"][0]["turns"] = turns
    return cfg


@pytest.mark.parametrize("windings", [False, True])
def test_wholly_covered_coil_names_the_coil_and_the_covering_region(tmp_path, windings):
    cfg = covered([6.5, 13, -7, 7])
    key, pattern = "coils[0].region", r"region: winding"
    if windings:
        coil = cfg["coils"][0]
        del coil["region"], coil["turns"]
        coil["windings"] = [{"region": "winding", "turns": 300}]
        key = "coils[0].windings[0].region"
    path = write(tmp_path, cfg)
    check(error_of(path), key, path, pattern, "coil 'main': its region 'winding' is covered entirely by later "
          f"region 'insert' (line {line_of(path, r'- name: insert')}), so nothing is left to wind")


def test_wholly_covered_coil_with_max_turns(tmp_path):
    cfg = covered([6.5, 13, -7, 7])
    cfg["coils"][0]["turns"] = "max"
    failing(tmp_path, cfg, "coils[0].region", r"region: winding", "is covered entirely by later region 'insert'")


# -- coil temperature ----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("temperature", "phrase"),
    [
        (-300, "must be above absolute zero (-273.15 °C), got -300 °C"),
        (-273.15, "must be above absolute zero (-273.15 °C), got -273.15 °C"),
        (-250, "-250 °C is beyond copper's linear resistivity law, which reaches zero at -234.45 °C"),
    ],
)
def test_impossible_coil_temperature(tmp_path, temperature, phrase):
    cfg = pot()
    cfg["coils"][0]["temperature_C"] = temperature
    failing(tmp_path, cfg, "coils[0].temperature_C", r"temperature_C: ", phrase)


@pytest.mark.parametrize("temperature", [-100, 251, 400])
def test_unusual_coil_temperature_warns(tmp_path, temperature):
    cfg = pot()
    cfg["coils"][0]["temperature_C"] = temperature
    path = write(tmp_path, cfg)
    with pytest.warns(MrvalveWarning) as record:
        coil = load_design(path).geometry.coils[0]
    assert coil.resistance > 0
    (warning,) = record
    where = f"{path}:{line_of(path, r'temperature_C: ')}"
    assert str(warning.message).startswith(f"{where}: coils[0].temperature_C: {temperature:g} °C is outside "
                                           "copper's usual -70…250 °C range")


@pytest.mark.parametrize("temperature", [-70, 20, 250])
def test_usual_coil_temperature_is_quiet(tmp_path, temperature):
    cfg = pot()
    cfg["coils"][0]["temperature_C"] = temperature
    with warnings.catch_warnings():
        warnings.simplefilter("error", MrvalveWarning)
        assert load_design(write(tmp_path, cfg)).geometry.coils[0].resistance > 0


def test_cli_prints_the_temperature_warning_and_refuses_absolute_zero(tmp_path):
    cfg = pot()
    cfg["coils"][0]["temperature_C"] = 300
    result = invoke(str(write(tmp_path, cfg)))
    assert result.exit_code == 0
    assert [ln for ln in result.stderr.splitlines() if ln.startswith("warning: ")] == result.stderr.splitlines()
    assert "300 °C is outside copper's usual" in result.stderr
    cfg["coils"][0]["temperature_C"] = -300
    result = invoke(str(write(tmp_path, cfg)))
    assert result.exit_code == 2 and "above absolute zero" in result.stderr and result.stdout == ""


# -- explicit regions, probes and names ---------------------------------------------------------------
def test_region_outside_box(tmp_path):
    cfg = pot()
    cfg["geometry"]["regions"][3]["rect"] = [12, 50, -10, 10]
    failing(tmp_path, cfg, "geometry.box", r"box: \[40", "region 'shell' lies (partly) outside the box")


@pytest.mark.parametrize(
    ("probe", "key", "pattern", "phrase"),
    [
        ({"name": "gap", "r": 45, "z": [-10, 10]}, "probes[0].r", r"r: 45", "outside the box (r_max 40 mm)"),
        ({"name": "gap", "r": -1, "z": [-10, 10]}, "probes[0].r", r"r: -1", "outside the box"),
        ({"name": "gap", "r": 5.25, "z": [-10, 50]}, "probes[0].z", r"z: \[-10, 50\]", "outside the box (z -40"),
        ({"name": "gap", "r": [1, 2], "z": [-1, 1]}, "probes[0]", ("- name: gap$", 1), "give r as a number"),
        ({"name": "gap", "r": 5.25}, "probes[0].z", r"- \{name: gap, r: 5.25\}", "is required but missing"),
    ],
)
def test_bad_probe(tmp_path, probe, key, pattern, phrase):
    cfg = pot()
    cfg["probes"] = [probe]
    failing(tmp_path, cfg, key, pattern, phrase)


def test_probe_outside_template_box(tmp_path):
    cfg = dual()
    cfg["probes"] = [{"name": "far", "r": 5000, "z": [-1, 1]}]
    failing(tmp_path, cfg, "probes[0].r", r"r: 5000", "lies outside the box")


def test_probe_not_a_mapping(tmp_path):
    cfg = pot()
    cfg["probes"] = ["gap"]
    failing(tmp_path, cfg, "probes[0]", r"^probes: \[gap\]", "each probe must be a mapping")


@pytest.mark.parametrize(
    ("polygon", "key", "pattern", "phrase"),
    [
        ([[-1, 6], [12, 6], [12, 10], [7, 10]], "geometry.regions[4].polygon[0]", r"\[-1, 6\]",
         "r must be >= 0"),
        ([[7, 6], [12, 10], [12, 6], [7, 10]], "geometry.regions[4].polygon", r"^\s+polygon:",
         "must be a simple (non-self-intersecting) polygon"),
        ([[7, 6], [12, 10]], "geometry.regions[4].polygon", r"^\s+polygon:", "at least 3 vertices"),
        ([[7, 6], [12, 10], [3]], "geometry.regions[4].polygon[2]", r"^\s+- \[3\]", "each vertex must be [r, z]"),
    ],
)
def test_bad_polygon(tmp_path, polygon, key, pattern, phrase):
    cfg = pot()
    cfg["geometry"]["regions"][4]["polygon"] = polygon
    failing(tmp_path, cfg, key, pattern, phrase)


@pytest.mark.parametrize(
    ("rect", "phrase"),
    [([5, 0, -10, 10], "0 <= r0 < r1 and z0 < z1"), ([-1, 5, -10, 10], "0 <= r0"), ([0, 5, -10], "4 numbers")],
)
def test_bad_rect(tmp_path, rect, phrase):
    cfg = pot()
    cfg["geometry"]["regions"][0]["rect"] = rect
    failing(tmp_path, cfg, "geometry.regions[0].rect", r"rect: \[" + re.escape(", ".join(map(str, rect))), phrase)


def test_region_with_rect_and_polygon(tmp_path):
    cfg = pot()
    cfg["geometry"]["regions"][4]["rect"] = [7, 12, 6, 10]
    failing(tmp_path, cfg, "geometry.regions[4]", r"- name: top", "needs exactly one of rect")


def test_coil_region_does_not_exist(tmp_path):
    cfg = pot()
    cfg["coils"][0]["region"] = "windng"
    failing(tmp_path, cfg, "coils[0].region", r"region: windng", "no region named 'windng'", "winding")


def test_winding_region_does_not_exist(tmp_path):
    cfg = pot()
    coil = cfg["coils"][0]
    del coil["region"], coil["turns"]
    coil["windings"] = [{"region": "nowhere", "turns": 10}]
    failing(tmp_path, cfg, "coils[0].windings[0].region", r"region: nowhere", "no region named 'nowhere'")


def test_windings_and_turns_conflict(tmp_path):
    cfg = pot()
    cfg["coils"][0]["windings"] = [{"region": "winding", "turns": 10}]
    failing(tmp_path, cfg, "coils[0].region", r"^\s+region: winding", "conflicts with windings")


@pytest.mark.parametrize(
    ("edit", "key", "pattern", "phrase"),
    [
        (lambda c: c["geometry"]["regions"][1].__setitem__("name", "post"), "geometry.regions[1].name",
         ("name: post$", 1), "region name 'post' is used twice"),
        (lambda c: c["coils"].append({**c["coils"][0], "region": "post"}), "coils[1].name",
         ("- name: main$", 1), "coil name 'main' is used twice"),
        (lambda c: c["probes"].append({"name": "gap", "r": 3, "z": [-1, 1]}), "probes[1].name",
         ("- name: gap$", 2), "probe name 'gap' is used twice"),
    ],
)
def test_duplicate_names(tmp_path, edit, key, pattern, phrase):
    cfg = pot()
    edit(cfg)
    failing(tmp_path, cfg, key, pattern, phrase)


def test_duplicate_template_coil_name(tmp_path):
    cfg = dual()
    cfg["coils"][1]["name"] = "small"
    failing(tmp_path, cfg, "coils[1].name", ("- name: small$", 1), "coil name 'small' is used twice")


# -- the command line -----------------------------------------------------------------------------------
def invoke(*args: str):
    result = CliRunner().invoke(app, ["solve", *args])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert "Traceback" not in result.output
    return result


def test_cli_bad_config(tmp_path):
    cfg = dual()
    cfg["geometry"]["gap"] = -0.51
    path = write(tmp_path, cfg)
    result = invoke(str(path))
    assert result.exit_code == 2
    assert result.stderr.startswith("error: ")
    line = line_of(path, r"^\s+gap: ")
    assert f"{path}:{line}: geometry.gap: must be > 0 (mm)" in result.stderr
    assert result.stdout == ""


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (["--current", "nocoil=1"], "error: --current: no coil named nocoil (coils: main)"),
        (["--current", "main=abc"], "error: --current 'main=abc': expected COIL=AMPS"),
        (["--current", "main"], "error: --current 'main': expected COIL=AMPS"),
        (["--current", "main=nan"], "error: --current: main: the current must be a finite number of amps"),
        (["--backend", "getdp"], "error: unknown backend 'getdp'; available: fe, fd, femm"),
    ],
)
def test_cli_bad_option(tmp_path, args, phrase):
    result = invoke(str(write(tmp_path, pot())), *args)
    assert result.exit_code == 2
    assert result.stderr.startswith(phrase)


def test_cli_missing_file(tmp_path):
    result = invoke(str(tmp_path / "nope.yaml"))
    assert result.exit_code == 2
    assert result.stderr.startswith(f"error: {tmp_path / 'nope.yaml'}: (file): cannot read config")


def test_cli_subprocess_prints_no_traceback(tmp_path):
    cfg = pot()
    cfg["coils"][0]["wire"] = {"awg": 99}
    path = write(tmp_path, cfg)
    proc = subprocess.run([sys.executable, "-m", "mrvalve", "solve", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    line = line_of(path, r"wire: ")
    assert proc.stderr.startswith(f"error: {path}:{line}: coils[0].wire.awg: ")
    assert "Traceback" not in proc.stderr + proc.stdout


# -- good configs -----------------------------------------------------------------------------------------
def test_explicit_pot_core_loads_and_solves(tmp_path):
    design = load_design(write(tmp_path, pot()))
    geo = design.geometry
    assert [r.name for r in geo.regions] == [r["name"] for r in POT["geometry"]["regions"]]
    assert geo.box == pytest.approx((40e-3, -40e-3, 40e-3))
    (coil,) = geo.coils
    assert coil.windings == (Winding("winding", 300, 1),)
    assert coil.resistance > 0 and coil.operating_current == 0.5
    (probe,) = geo.probes
    assert len(probe.active) == 1 and probe.active[0] == pytest.approx((-10e-3, 10e-3))
    solution = solve_design(design)
    mean_h = solution.probes[0].mean_h
    # the gap can take at most all the ampere-turns, shared by its two crossings (0.5 mm each)
    assert 0 < mean_h < 300 * 0.5 / (2 * 0.5e-3)
    result = invoke(str(write(tmp_path, pot())))
    assert result.exit_code == 0 and "probe gap" in result.stdout


@pytest.mark.parametrize("n_coils", [1, 2])
def test_core_coil_stages_have_opposite_polarity(tmp_path, n_coils):
    cfg = dual()
    cfg["geometry"] = dict(CORE_COIL)
    cfg["coils"] = [{"name": f"c{k}", "turns": 40, "wire": {"diameter_mm": 0.315}, "current": 1.0}
                    for k in range(n_coils)]
    design = load_design(write(tmp_path, cfg))
    windings = [w for c in design.geometry.coils for w in c.windings]
    assert [(w.region, w.turns, w.polarity) for w in windings] == [("groove_1", 40, 1), ("groove_2", 40, -1)]
    # opposed stages add their flux in the middle pole: twice the gap field of an end pole
    end, middle, other_end = solve_design(design).probes[0].segments
    assert middle.mean_h == pytest.approx(2 * end.mean_h, rel=0.1)
    assert other_end.mean_h == pytest.approx(end.mean_h, rel=0.01)
