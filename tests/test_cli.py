"""The command line's contract: ordinary faults end in one line and exit 2, long work reports progress when
piped, help and notes say what happens. The physics behind each command is tested in its own folder."""

import io
import re
from pathlib import Path

import pytest
import shipped
import yaml
from cli_runner import one_error_line, run
from shipped import CONFIGS, DUAL, DUAL_TABLE, ORIGINAL, ORIGINAL_TABLE, WIDE_TABLE

from mrvalve.base.errors import MrvalveError
from mrvalve.cli.console import PlainProgress, PlainStatus
from mrvalve.io.outputs import figure_path, write_or_rescue

SWEEP = str(CONFIGS / "sweeps" / "dual_coil_gap_turns.yaml")
OPTIMISE = str(CONFIGS / "optimise" / "dual_coil_thesis.yaml")
MR4S4 = str(shipped.MR4S4)
COMMANDS = ("solve", "tables", "sweep", "optimise", "transient", "femm-lua", "evaluate", "reconcile", "strut", "ride")




def unwritable_cases(blocked: Path, data: Path) -> list[tuple[str, list]]:
    """(option, argv) for every command with an output path below a plain file."""
    return [
        ("--plot", ["solve", DUAL, "--plot", blocked / "field.png"]),
        ("--out", ["tables", DUAL, "--out", blocked / "table"]),
        ("--out", ["sweep", SWEEP, "--out", blocked / "sweep"]),
        ("--out", ["optimise", OPTIMISE, "--out", blocked / "opt"]),
        ("--csv", ["transient", DUAL, "--step", "small=12", "--csv", blocked / "run.csv"]),
        ("--plot", ["transient", DUAL, "--step", "small=12", "--plot", blocked / "run.png"]),
        ("--output", ["femm-lua", DUAL, "-o", blocked / "valve.lua"]),
        ("--plot", ["evaluate", DUAL, "--table", DUAL_TABLE, "--plot", blocked / "plots"]),
        ("--out", ["reconcile", ORIGINAL, data, "--out", blocked / "rec"]),
        ("--plot", ["strut", MR4S4, "--plot", blocked / "strut"]),
        ("--plot", ["ride", MR4S4, "--road", "step", "--plot", blocked / "ride"]),
    ]


def test_every_command_with_an_unwritable_output_fails_at_once_in_one_line(tmp_path):
    """Checked before any work: one line naming the option and the path, exit 2, nothing printed on stdout."""
    blocker = tmp_path / "plain_file"
    blocker.write_text("not a folder")
    data = tmp_path / "step.csv"
    data.write_text("t_s,current_A\n0,0\n0.1,0.2\n0.2,0.3\n")
    cases = unwritable_cases(blocker, data)
    assert {argv[0] for _, argv in cases} == set(COMMANDS)
    for option, argv in cases:
        result = run(*argv)
        line = one_error_line(result)
        assert option in line and str(blocker) in line and "is a file, not a folder" in line, (argv, line)
        assert result.stdout == "", argv


def test_a_write_that_fails_after_the_work_keeps_the_result_and_says_where(tmp_path):
    calls = []

    def write(path: Path) -> Path:
        calls.append(path)
        if len(calls) == 1:
            raise OSError(28, "No space left on device")
        path.write_text("result")
        return path

    with pytest.raises(MrvalveError, match="No space left on device.*kept in") as err:
        write_or_rescue(tmp_path / "out.csv", write, "--csv")
    kept = calls[1]
    assert kept != tmp_path / "out.csv" and kept.name == "out.csv" and kept.read_text() == "result"
    assert str(kept) in str(err.value)


def test_a_figure_without_extension_is_a_png_and_the_note_says_so(tmp_path):
    target = tmp_path / "field"
    result = run("solve", DUAL, "--plot", target)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "field.png").stat().st_size > 1000 and not target.exists()
    assert f"field map written to {target}.png" in result.stdout
    with pytest.raises(MrvalveError, match=r"\.xyz"):
        figure_path(tmp_path / "field.xyz", "--plot")


def test_ordinary_faults_are_one_line(tmp_path):
    not_a_folder = tmp_path / "table.json"
    not_a_folder.write_text("{}")
    assert "at least one time step" in one_error_line(run("transient", DUAL, "--step", "small=12", "--steps", "0"))
    assert "is not a folder" in one_error_line(run("evaluate", DUAL, "--table", not_a_folder))
    assert "not a table written by mrvalve" in one_error_line(run("evaluate", DUAL, "--table", tmp_path))
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "holds no table" in one_error_line(run("evaluate", DUAL, "--table", empty))
    assert "jobs" in one_error_line(run("optimise", OPTIMISE, "--jobs", "0", "--out", tmp_path / "o"))


STEP_CSV = shipped.EXAMPLES / "thesis" / "original_12V_current.csv"


@pytest.mark.parametrize(("argv", "words"), [
    (["optimise", OPTIMISE, "--coils", "2", "--budget", "8", "--seed", "-1"], "--seed: must be a whole number >= 0"),
    (["transient", DUAL, "--step", "small=nan"], "--step small=nan: the voltage must be a finite number"),
    (["transient", DUAL, "--step", "small=12", "--duration", "inf"], "--duration: must be a finite number"),
    (["reconcile", ORIGINAL, STEP_CSV, "--max-effects", "0"],
     "--max-effects: must be a whole number >= 1"),
    (["reconcile", ORIGINAL, STEP_CSV, "--max-effects", "-1"], "--max-effects"),
    (["reconcile", ORIGINAL, STEP_CSV, "--time-budget", "0"], "--time-budget"),
])
def test_bad_run_options_are_refused_up_front(tmp_path, argv, words):
    assert words in one_error_line(run(*argv, "--out", tmp_path / "o") if argv[0] in ("optimise", "reconcile")
                                   else run(*argv))
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_a_step_voltage_in_mv_typed_as_v_names_the_sidecar(tmp_path):
    for suffix in (".csv", ".yaml"):
        source = (shipped.EXAMPLES / "thesis" / "original_12V_current").with_suffix(suffix)
        text = source.read_text(encoding="utf-8")
        (tmp_path / source.name).write_text(text.replace("voltage_V: 13.94", "voltage_V: 13940"), encoding="utf-8")
    line = one_error_line(run("reconcile", ORIGINAL, tmp_path / "original_12V_current.csv", "--out", tmp_path / "o"))
    assert "13940 V" in line and "looks like mV" in line and str(tmp_path / "original_12V_current.yaml") in line


def test_a_table_of_another_valve_is_refused_naming_both_configs():
    line = one_error_line(run("evaluate", DUAL, "--table", WIDE_TABLE))
    assert "dual_coil_120" in line and "dual_coil_051" in line and "--foreign-table" in line
    fewer = one_error_line(run("evaluate", DUAL, "--table", ORIGINAL_TABLE))
    assert "has coils" in fewer and "small" in fewer


@pytest.mark.slow
def test_a_foreign_table_is_used_when_asked_with_a_warning():
    result = run("evaluate", DUAL, "--table", WIDE_TABLE, "--foreign-table")
    assert result.exit_code == 0, result.output
    assert "warning: " in result.stderr and "dual_coil_120" in result.stderr


def test_a_grid_far_too_large_is_refused_before_solving(tmp_path):
    raw = yaml.safe_load(Path(DUAL).read_text(encoding="utf-8"))
    raw["geometry"]["core_radius"] = 2701  # a slip of the decimal point: 2.7 m
    cfg = tmp_path / "huge.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    at = next(n for n, text in enumerate(cfg.read_text().splitlines(), 1) if text.strip().startswith("core_radius:"))
    line = one_error_line(run("solve", cfg))
    assert line.startswith(f"error: {cfg}:{at}: geometry.core_radius: 2701 mm, the geometry's largest dimension")
    assert "triangles" in line and "solver.max_elements" in line and "s per nonlinear solve" in line
    line = one_error_line(run("solve", cfg, "--backend", "fd"))
    assert line.startswith(f"error: {cfg}:{at}: geometry.core_radius: 2701 mm")
    assert "cells" in line and "solver.max_cells" in line and "s per nonlinear solve" in line
    raw["geometry"]["core_radius"] = 27.01
    raw["solver"] = {"max_cells": 1000, "max_elements": 1000}
    small = tmp_path / "small.yaml"
    small.write_text(yaml.safe_dump(raw))
    line = one_error_line(run("solve", small))
    assert re.match(rf"error: {re.escape(str(small))}:\d+: solver.max_elements: .*above the 1000 allowed", line), line
    line = one_error_line(run("solve", small, "--backend", "fd"))
    assert re.match(rf"error: {re.escape(str(small))}:\d+: solver.max_cells: .*above the 1000 allowed", line), line


def test_piped_progress_prints_plain_lines(tmp_path):
    """Under CliRunner stderr is not a terminal: the table build reports in plain lines, last one complete."""
    raw = yaml.safe_load(Path(DUAL).read_text(encoding="utf-8"))
    raw["tables"] = {"currents": {"small": [0.0, 0.5], "large": [0.0, 1.0]}}
    cfg = tmp_path / "valve.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    result = run("tables", cfg, "--out", tmp_path / "tab")
    assert result.exit_code == 0, result.output
    assert re.search(r"solving table points: 4/4 \(100 %\), \d+:\d\d elapsed", result.stderr), result.stderr


def test_plain_progress_is_rate_limited_with_eta():
    now = [0.0]
    out = io.StringIO()
    report = PlainProgress("sweep points", out, interval=10.0, clock=lambda: now[0])
    for done in range(0, 101):
        now[0] = done * 1.0  # one point a second
        report(done, 100)
    lines = out.getvalue().splitlines()
    assert lines[0] == "sweep points: 0/100 (0 %), 0:00 elapsed"
    assert lines[1] == "sweep points: 10/100 (10 %), 0:10 elapsed, ETA 1:30"
    assert lines[-1] == "sweep points: 100/100 (100 %), 1:40 elapsed"
    assert len(lines) == 11
    status = io.StringIO()
    now[0] = 0.0
    stage = PlainStatus("reconcile", status, clock=lambda: now[0])
    for now[0], name in ((0.0, "fitting a"), (10.0, "fitting a"), (75.0, "fitting b")):
        stage(name)
    assert status.getvalue().splitlines() == ["reconcile: fitting a, 0:00 elapsed",
                                              "reconcile: fitting b, 1:15 elapsed"]


def test_ctrl_c_says_what_is_kept_and_how_to_go_on(tmp_path, monkeypatch):
    import mrvalve.studies.sweep as sweep_module

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_module, "run_sweep", interrupted)
    result = run("sweep", SWEEP, "--out", tmp_path / "s")
    assert result.exit_code == 130
    assert "interrupted" in result.stderr and "--resume" in result.stderr


def test_transient_says_when_a_level_is_not_reached_and_what_it_wrote(tmp_path):
    result = run("transient", DUAL, "--step", "small=12", "--duration", "0.001", "--steps", "10",
                 "--csv", tmp_path / "run.csv")
    assert result.exit_code == 0, result.output
    assert "not reached within the 1 ms run" in result.stdout
    assert f"time series written to {tmp_path / 'run.csv'}" in result.stdout
    assert (tmp_path / "run.csv").stat().st_size > 100


def test_femm_lua_says_where_it_wrote(tmp_path):
    result = run("femm-lua", DUAL, "-o", tmp_path / "valve.lua")
    assert result.exit_code == 0, result.output
    assert "FEMM script written" in result.stdout and (tmp_path / "valve.lua").exists()


def test_the_optimise_help_states_the_library_default_budget():
    from mrvalve.studies.optimise.search import DEFAULT_BUDGET

    assert f"default {DEFAULT_BUDGET}" in run("optimise", "--help").stdout


def test_help_reads_as_a_user_expects():
    from mrvalve.base.version import __version__

    assert run("--version").stdout.strip() == f"mrvalve {__version__}"
    top = run("--help").stdout
    assert "No physics" not in top and "--version" in top
    for command in COMMANDS:
        text = run(command, "--help").stdout
        usage = text.splitlines()[0]
        assert "CONFIG" in usage and "{" not in usage, usage
        assert not re.search(r"<(bool|str|int|float|path)>", text), (command, text)


def test_ride_runs_settings_and_skyhook_and_prints_json():
    result = run("ride", MR4S4, "--road", "step", "--setting", "soft_0", "--setting", "lock", "--skyhook", "2000",
                 "--delay", "10", "--json")
    assert result.exit_code == 0, result.output
    import json

    data = json.loads(result.stdout)
    cases = {c["case"]: c for c in data["cases"]}
    assert set(cases) == {"soft_0", "lock", "skyhook 2000 on soft_0"}
    assert cases["soft_0"]["wb_rms_m_s2"] < cases["lock"]["wb_rms_m_s2"]  # thesis §7.2.1: soft rides best
    assert all(c["duration_s"] > 2 for c in cases.values())


def test_strut_and_ride_refuse_bad_options_in_one_line():
    assert "--road" in one_error_line(run("ride", MR4S4, "--road", "cobbles"))
    assert "--speed" in one_error_line(run("ride", MR4S4, "--road", "D", "--speed", "0"))
    assert "soft_0" in one_error_line(run("ride", MR4S4, "--road", "step", "--setting", "sporty"))
    assert "--velocity" in one_error_line(run("strut", MR4S4, "--velocity", "-5"))


def test_strut_characterises_a_setting_with_its_leak():
    result = run("strut", MR4S4, "--setting", "hard_0", "--velocity", "50")
    assert result.exit_code == 0, result.output
    assert "hard_0" in result.stdout and "large at +2" in result.stdout  # the Fig. 6.10 kink near 25 mm
