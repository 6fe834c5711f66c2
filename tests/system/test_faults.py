"""`mrvalve strut` and `mrvalve ride` held to the valve commands' standard: a bad option or section is one
`error:` line naming the option or file:line:key (exit 2); a doubtful result is one `warning:` line with its
figure and bound, and `--strict` makes it exit 2; an option that has no meaning for the road is refused;
defaults standing in for a missing section are noted."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import shipped
import yaml
from cli_runner import one_error_line, run

from mrvalve.design.parser import load_design
from mrvalve.system.spec import implausible, system_spec

MR4S4 = str(shipped.MR4S4)




def _config(tmp_path: Path, edit) -> Path:
    raw = yaml.safe_load(Path(MR4S4).read_text(encoding="utf-8"))
    edit(raw)
    path = tmp_path / "car.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def _line_of(path: Path, key: str) -> int:
    """The line of the last key `key:` in the file (the section's keys are unique in these configs)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    return max(i for i, line in enumerate(lines, 1) if re.match(rf"\s*{re.escape(key)}:", line))


# -- options: one line naming the option ----------------------------------------------------------
@pytest.mark.parametrize(("argv", "words"), [
    (["ride", MR4S4, "--road", "D", "--seed", "-1"], "--seed: must be a whole number >= 0"),
    (["ride", MR4S4, "--road", "step", "--seed", "3"], "--seed: only a random (ISO 8608) road"),
    (["strut", MR4S4, "--velocity", "inf", "--setting", "soft_0"], "--velocity inf: must be a finite number"),
    (["strut", MR4S4, "--velocity", "nan", "--setting", "soft_0"], "--velocity nan"),
    (["strut", MR4S4, "--amplitude", "1e-6", "--setting", "soft_0"], "--amplitude 1e-06: must be at least 1 mm"),
    (["strut", MR4S4, "--amplitude", "inf", "--setting", "soft_0"], "--amplitude inf"),
    (["ride", MR4S4, "--road", "D", "--speed", "0.001"], "--speed: 0.001 km/h for 20 s covers"),
    (["ride", MR4S4, "--road", "D", "--speed", "2000"], "--speed: the road reaches"),
    (["ride", MR4S4, "--road", "step", "--speed", "2000"], "--speed: the 0.1 m rise lasts"),
    (["ride", MR4S4, "--road", "D", "--speed", "inf"], "--speed: must be a finite number > 0"),
    (["ride", MR4S4, "--road", "D", "--duration", "1e9"], "--duration: 1e+09 s is over the 3600 s"),
    (["ride", MR4S4, "--road", "D", "--duration", "40000"], "GB at 3600 s"),
    (["ride", MR4S4, "--road", "D", "--duration", "0.001"], "--duration: 0.001 s at 1000 Hz is 2 samples"),
    (["ride", MR4S4, "--road", "step", "--duration", "0.5"], "--duration: the step at 1.0 s"),
    (["ride", MR4S4, "--road", "sine", "--speed", "80", "--duration", "2"], "--speed: the sine sweep"),
    (["ride", MR4S4, "--road", "step", "--delay", "10"], "--delay: is the skyhook controller's delay"),
    (["ride", MR4S4, "--road", "step", "--delay", "-5"], "--delay"),
    (["ride", MR4S4, "--road", "step", "--skyhook", "100", "--delay", "-5"], "--delay: must be a finite number >= 0"),
    (["ride", MR4S4, "--road", "step", "--skyhook", "-1"], "--skyhook"),
    (["ride", MR4S4, "--road", ""], "--road '': empty"),
    (["ride", MR4S4, "--road", "."], "--road '.': is a folder"),
])
def test_bad_system_options_are_one_line_naming_the_option(argv, words):
    line = one_error_line(run(*argv))
    assert words in line, line
    for foreign in ("--rate", "--at", "--rise-length", "--wavelength", "--class"):
        assert foreign not in line, line


def test_a_csv_road_names_its_file_and_refuses_what_a_time_profile_does_not_take(tmp_path):
    short = tmp_path / "short.csv"
    short.write_text("t_s,z_mm\n0,0\n0.001,1\n")
    assert str(short) in one_error_line(run("ride", MR4S4, "--road", short))
    profile = tmp_path / "bump.csv"
    profile.write_text("t_s,z_mm\n" + "".join(f"{k / 100:g},{k % 7}\n" for k in range(301)))
    assert "--speed: " in one_error_line(run("ride", MR4S4, "--road", profile, "--speed", "50"))
    assert "--duration: 9 s is longer than the 3 s profile" in one_error_line(
        run("ride", MR4S4, "--road", profile, "--duration", "9"))
    result = run("ride", MR4S4, "--road", profile, "--duration", "1.5", "--json")
    assert result.exit_code == 0, result.output
    assert '"duration_s": 1.5' in result.stdout


def test_the_sine_sweep_honours_duration():
    result = run("ride", MR4S4, "--road", "sine", "--duration", "2", "--json")
    assert result.exit_code == 0, result.output
    assert '"duration_s": 2.0' in result.stdout


# -- sections: file:line:key through ride and strut ----------------------------------------------
SECTION_MISTAKES = [  # (section, key, value, words)
    ("vehicle", "sprung_mass_kg", -5, "> 0"),
    ("vehicle", "tyre_stiffness_kN_m", "stiff", "number"),
    ("vehicle", "tyre_damping_Ns_m", -1, ">= 0"),
    ("strut", "piston_diameter_mm", 0, "> 0"),
    ("strut", "friction_N", -3, ">= 0"),
    ("strut", "damping_coil", "huge", "one of"),
    ("strut", "max_velocity_mm_s", 0, "> 0"),
]


@pytest.mark.parametrize("command", ["ride", "strut"])
@pytest.mark.parametrize(("section", "key", "value", "words"), SECTION_MISTAKES)
def test_section_mistakes_through_ride_and_strut_name_file_line_and_key(tmp_path, command, section, key, value,
                                                                        words):
    path = _config(tmp_path, lambda raw: raw[section].__setitem__(key, value))
    extra = ["--road", "step"] if command == "ride" else ["--setting", "soft_0", "--velocity", "50"]
    line = one_error_line(run(command, path, *extra))
    assert line.startswith(f"error: {path}:{_line_of(path, key)}: {section}.{key}: "), line
    assert words in line, line


def test_a_nested_strut_mistake_names_its_line_through_strut(tmp_path):
    path = _config(tmp_path, lambda raw: raw["strut"]["small"].__setitem__("polytropic_index", 3))
    line = one_error_line(run("strut", path, "--setting", "soft_0"))
    assert line.startswith(f"error: {path}:{_line_of(path, 'polytropic_index')}: strut.small.polytropic_index: ")


# -- doubtful results: a warning with figure and bound; --strict exits 2 -----------------------------
def test_an_implausible_vehicle_is_warned_about_with_figure_and_bound(tmp_path):
    path = _config(tmp_path, lambda raw: raw["vehicle"].__setitem__("sprung_mass_kg", 1.0e7))
    lines = implausible(system_spec(load_design(path)), str(path))
    assert len(lines) == 2
    assert "tyre deflection is 4.458e+05 mm" in lines[0] and "100 mm" in lines[0]
    assert "static pressure is 6.166e+05 bar" in lines[1] and "350 bar" in lines[1]
    assert all(line.startswith(f"{path}:") for line in lines)
    assert implausible(system_spec(load_design(MR4S4)), MR4S4) == []
    for argv in (("ride", path, "--road", "step"), ("strut", path, "--setting", "soft_0", "--velocity", "50")):
        result = run(*argv)  # a 10 000 t car: warned about first, then it runs or stops with one clear line
        warned = [w for w in result.stderr.splitlines() if w.startswith("warning: ")]
        assert len(warned) == 2 and "static tyre deflection" in warned[0] and "Traceback" not in result.output
        assert result.exit_code == 0 or result.stderr.strip().splitlines()[-1].startswith("error: ")


def test_a_flow_beyond_the_valve_map_is_warned_about_and_strict_refuses_it():
    argv = ["strut", MR4S4, "--setting", "soft_0", "--velocity", "100000", "--velocity", "50000"]
    result = run(*argv)
    assert result.exit_code == 0, result.output
    warned = [w for w in result.stderr.splitlines() if w.startswith("warning: ")]
    assert len(warned) == 2, warned  # once each, at the worst run
    assert warned[0].startswith("warning: strut soft_0 at 100000 mm/s (and 1 other run): the valve flow reaches")
    assert "beyond the valve map's 9.543 L/s" in warned[0]
    assert "bar absolute, below the bound of 0 bar" in warned[1]
    assert run(*argv, "--strict").exit_code == 2
    quiet = run("strut", MR4S4, "--setting", "soft_0", "--velocity", "100", "--strict")
    assert quiet.exit_code == 0 and "warning" not in quiet.stderr, quiet.output


def test_a_small_flow_grid_is_warned_about_on_a_ride(tmp_path):
    path = _config(tmp_path, lambda raw: raw["strut"].__setitem__("max_velocity_mm_s", 1))
    result = run("ride", path, "--road", "step")
    assert result.exit_code == 0, result.output
    assert "warning: ride soft_0: the valve flow reaches" in result.stderr


def test_a_short_iso_road_warns_and_strict_refuses_it():
    argv = ["ride", MR4S4, "--road", "D", "--speed", "5", "--duration", "2"]
    result = run(*argv)
    assert result.exit_code == 0, result.output
    assert re.search(r"warning: .*holds \d+ % of the class's variance \(bound 50 %", result.stderr), result.stderr
    assert run(*argv, "--strict").exit_code == 2


# -- defaults standing in for a missing section ------------------------------------------------------
def test_a_config_without_system_sections_says_the_defaults_stand_in():
    result = run("ride", shipped.DUAL, "--road", "step")
    assert result.exit_code == 0, result.output
    notes = [n for n in result.stderr.splitlines() if n.startswith("note: ")]
    assert len(notes) == 1 and "no strut: or vehicle: section" in notes[0] and "defaults stand in" in notes[0]
    assert "note:" not in run("ride", MR4S4, "--road", "step").stderr


def test_a_travel_beyond_a_plausible_stroke_is_warned_about():
    result = run("ride", MR4S4, "--road", "H", "--setting", "lock", "--duration", "5")
    assert result.exit_code == 0, result.output
    assert re.search(r"warning: ride lock: the strut travels [\d.]+ mm .*past its stroke of 1[02]0 mm", result.stderr)
    assert "warning" not in run("ride", MR4S4, "--road", "D").stderr  # the shipped ride is within every bound


@pytest.mark.slow  # 1-7 s: in the slow tier, so the edit loop stays under 2.5 min
def test_a_long_ride_reports_each_case_as_it_starts():
    result = run("ride", MR4S4, "--road", "step", "--duration", "121")
    assert result.exit_code == 0, result.output
    assert re.search(r"ride: case 1 of 1 \(soft_0\) over 121 s of road, \d+:\d\d elapsed", result.stderr), result.stderr
    assert "ride: " not in run("ride", MR4S4, "--road", "step").stderr  # a short ride stays quiet


def test_a_mistake_of_the_default_strut_names_the_file_alone_and_no_note():
    line = one_error_line(run("ride", shipped.ORIGINAL, "--road", "step"))
    assert line.startswith(f"error: {shipped.ORIGINAL}: strut.blocking_coil: the strut needs a damping and a blocking")
