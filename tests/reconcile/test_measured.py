"""Measured rig data: kinds, units, sidecars, the canonical writer and every user-error message."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mrvalve.base.errors import MrvalveError
from mrvalve.reconcile.measured import (
    CurrentStep,
    DataError,
    FieldCurve,
    FlowCurve,
    PressureStep,
    read_measurement,
    read_measurements,
)
from mrvalve.reconcile.records import describe, write_measurement

COILS = ("small", "large")


def _write(tmp_path: Path, lines: list[str], name: str = "data.csv", sidecar: str | None = None) -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    if sidecar is not None:
        path.with_suffix(".yaml").write_text(sidecar, encoding="utf-8")
    return path


def _read(tmp_path: Path, lines: list[str], sidecar: str | None = None):
    return read_measurement(_write(tmp_path, lines, sidecar=sidecar), COILS)


def _message(tmp_path: Path, lines: list[str], sidecar: str | None = None, name: str = "data.csv") -> str:
    with pytest.raises(DataError) as info:
        read_measurement(_write(tmp_path, lines, name=name, sidecar=sidecar), COILS)
    message = str(info.value)
    assert "\n" not in message
    return message


# --- round trips -------------------------------------------------------------------------------

RNG = np.random.default_rng(7)
N = 12


def _examples() -> list:
    t = np.concatenate([[0.0], np.cumsum(RNG.uniform(1e-4, 1e-3, N - 1))])
    return [
        FlowCurve("a.csv", RNG.uniform(0, 1e-3, N), RNG.normal(0, 1e6, N), RNG.normal(0, 1, (N, 2)), np.arange(N)),
        CurrentStep("b.csv", t, RNG.normal(0, 1, N), "large", {"small": 3.3, "large": 24.0 / 7}, np.arange(N)),
        FieldCurve("c.csv", RNG.normal(0, 1, (N, 2)), RNG.uniform(0, 3e5, N), np.arange(N)),
        PressureStep("d.csv", t, RNG.normal(3e6, 1e5, N), 1 / 3e4, {"small": 12.0 / 11}, np.arange(N)),
    ]


@pytest.mark.parametrize("m", _examples(), ids=lambda m: m.kind)
def test_round_trip_is_exact(tmp_path, m):
    path = write_measurement(m, tmp_path / "out.csv", COILS)
    back = read_measurement(path, COILS)
    assert type(back) is type(m) and back.kind == m.kind and back.label == "out.csv"
    for name in ("flow", "dp", "currents", "t", "current", "h"):
        if hasattr(m, name):
            assert np.array_equal(getattr(back, name), getattr(m, name)), name
    for name in ("coil", "voltages"):
        if hasattr(m, name):
            assert getattr(back, name) == getattr(m, name), name
    assert np.array_equal(back.lines, np.arange(2, N + 2))
    assert not tmp_path.joinpath("out.yaml").exists()


def test_write_needs_matching_coil_names(tmp_path):
    m = _examples()[0]
    with pytest.raises(DataError, match="3 coil names"):
        write_measurement(m, tmp_path / "x.csv", ("small", "large", "extra"))


# --- units, kinds and file forms ---------------------------------------------------------------


def test_flow_curve_units_and_idle_coils(tmp_path):
    m = _read(tmp_path, ["Flow_LPM, dp_kPa, I_small_mA", "60, 250, 500", "30, 120, 500", "0, 1.5, -250"])
    assert isinstance(m, FlowCurve)
    np.testing.assert_allclose(m.flow, [1e-3, 5e-4, 0])
    np.testing.assert_allclose(m.dp, [2.5e5, 1.2e5, 1.5e3])
    np.testing.assert_allclose(m.currents, [[0.5, 0], [0.5, 0], [-0.25, 0]])
    assert describe(m) == "ΔP–flow, 2 current settings, 3 points"


def test_field_units(tmp_path):
    m = _read(tmp_path, ["I_large,H_kApm,I_small_A", "1.2,150,0", "0.6,80.5,0.3", "0,0,0"])
    assert isinstance(m, FieldCurve)
    np.testing.assert_allclose(m.h, [1.5e5, 8.05e4, 0])
    np.testing.assert_allclose(m.currents, [[0, 1.2], [0.3, 0.6], [0, 0]])
    assert describe(m) == "|H| vs coil currents, 3 points, |I| ≤ 1.2 A"


def test_step_units_and_coil_from_the_only_nonzero_voltage(tmp_path):
    m = _read(tmp_path, ["t_ms,current_mA,V_small_V,V_large", "0,0,12,0", "5,150,12,0", "10,260,12,0"])
    assert isinstance(m, CurrentStep)
    np.testing.assert_allclose(m.t, [0, 5e-3, 1e-2])
    np.testing.assert_allclose(m.current, [0, 0.15, 0.26])
    assert m.coil == "small" and m.voltages == {"small": 12.0}
    assert describe(m) == "current step of coil small at 12 V, 3 samples, 0–0.01 s"


def test_pressure_step_with_flow_column(tmp_path):
    m = _read(tmp_path, ["t_s,dp_MPa,flow_lps,V_large", "0,0.1,0.5,24", "0.1,1.5,0.5,24", "0.2,2,0.5,24"])
    assert isinstance(m, PressureStep)
    assert m.flow == pytest.approx(5e-4) and m.voltages == {"large": 24.0}
    np.testing.assert_allclose(m.dp, [1e5, 1.5e6, 2e6])
    assert describe(m) == "ΔP step at 0.5 L/s, large at 24 V, 3 samples, 0–0.2 s"


def test_sidecar_gives_coil_and_voltage_of_a_current_step(tmp_path):
    m = _read(tmp_path, ["t_s,current_A", "0,0", "0.1,0.2", "0.2,0.3"], sidecar="coil: large\nvoltage_V: 24\nnotes: x")
    assert isinstance(m, CurrentStep) and m.coil == "large" and m.voltages == {"large": 24.0}


def test_sidecar_gives_flow_and_voltages_of_a_pressure_step(tmp_path):
    side = "flow_lps: 0.25\nvoltages_V: {small: 12, large: 0}\n"
    m = _read(tmp_path, ["t_s;dp_bar", "0;1", "0,5;20", "1;30"], sidecar=side)
    assert isinstance(m, PressureStep)
    assert m.flow == pytest.approx(2.5e-4) and m.voltages == {"small": 12.0}
    np.testing.assert_allclose(m.t, [0, 0.5, 1])


def test_coil_column_with_voltage_and_a_second_stepped_coil(tmp_path):
    rows = ["t_s\tcurrent_A\tcoil\tvoltage_V\tV_large", *(f"{t}\t{t / 2}\tsmall\t12\t24" for t in range(3))]
    m = _read(tmp_path, rows)
    assert m.coil == "small" and m.voltages == {"small": 12.0, "large": 24.0}
    assert describe(m) == "current step of coil small at 12 V (with large at 24 V), 3 samples, 0–2 s"


def test_comments_blank_lines_bom_and_whitespace(tmp_path):
    path = tmp_path / "dp.csv"
    text = "\ufeff# rig 3\n\nflow_lps , dp_bar\n# first run\n0.1, 1\n\n 0.2 ,2\n0.3,3\n"
    path.write_text(text, encoding="utf-8")
    m = read_measurement(path, COILS)
    assert list(m.lines) == [5, 7, 8] and m.label == "dp.csv"
    np.testing.assert_allclose(m.dp, [1e5, 2e5, 3e5])


def test_comment_lines_keep_error_line_numbers(tmp_path):
    message = _message(tmp_path, ["# header follows", "", "flow_lps,dp_bar", "# note", "0.1,1", "", "0.2,x", "0.3,3"])
    assert "data.csv:7: column 2 (dp_bar): 'x'" in message


def test_read_measurements_keeps_order_and_error_is_a_mrvalve_error(tmp_path):
    a = _write(tmp_path, ["flow_lps,dp_bar", "0,0", "1,1", "2,2"], name="a.csv")
    b = _write(tmp_path, ["I_small,H_Apm", "0,0", "1,1", "2,2"], name="b.csv")
    assert [m.kind for m in read_measurements([a, str(b)], COILS)] == ["dp_flow", "field"]
    with pytest.raises(MrvalveError, match="file not found"):
        read_measurements([a, tmp_path / "missing.csv"], COILS)


# --- user errors -------------------------------------------------------------------------------

STEP = ["t_s,current_A,V_small", "0,0,12", "0.1,0.1,12", "0.2,0.2,12"]

ERRORS = [
    pytest.param(
        ["t_s,current_A,temp_C", "0,0,1", "1,1,1", "2,2,1"],
        None,
        ["data.csv:1:", "column 3 (temp_C)", "t_ms"],
        id="unknown column",
    ),
    pytest.param(
        ["flow_gpm,dp_bar", "0,0", "1,1", "2,2"],
        None,
        ["data.csv:1:", "column 1 (flow_gpm)", "'gpm'", "flow_lpm"],
        id="unknown unit",
    ),
    pytest.param(
        ["flow,dp_bar", "0,0", "1,1", "2,2"], None, ["data.csv:1:", "column 1 (flow)", "flow_lps"], id="unit missing"
    ),
    pytest.param(
        ["I_small_uA,H_Apm", "0,0", "1,1", "2,2"],
        None,
        ["column 1 (I_small_uA)", "'uA'", "I_small_mA"],
        id="unknown coil unit",
    ),
    pytest.param(
        ["flow_lps,dp_bar,I_medium_mA", "0,0,1", "1,1,1", "2,2,1"],
        None,
        ["data.csv:1:", "column 3 (I_medium_mA)", "'medium'", "small, large"],
        id="unknown coil",
    ),
    pytest.param(
        ["I_Small,H_Apm", "0,0", "1,1", "2,2"],
        None,
        ["column 1 (I_Small)", "'Small'", "case-sensitive"],
        id="coil case",
    ),
    pytest.param(
        ["t_s,t_ms,current_A", "0,0,0", "1,1,1", "2,2,2"],
        None,
        ["data.csv:1:", "column 2 (t_ms)", "column 1 (t_s)"],
        id="duplicate",
    ),
    pytest.param(
        ["t_s,,current_A", "0,0,0", "1,1,1", "2,2,2"],
        None,
        ["data.csv:1:", "column 2 has no name"],
        id="unnamed column",
    ),
    pytest.param(
        ["flow_lps,dp_bar", "0,0", "1,abc", "2,2"],
        None,
        ["data.csv:3:", "column 2 (dp_bar)", "'abc' is not a number"],
        id="not a number",
    ),
    pytest.param(
        ["flow_lps,dp_bar", "0,0", "1,nan", "2,2"],
        None,
        ["data.csv:3:", "column 2 (dp_bar)", "finite"],
        id="not finite",
    ),
    pytest.param(
        ["flow_lps,dp_bar", "0,0", ",1", "2,2"], None, ["data.csv:3:", "column 1 (flow_lps)", "empty"], id="empty cell"
    ),
    pytest.param(
        ["flow_lps,dp_bar", "0,0", "1,1,1", "2,2"], None, ["data.csv:3:", "3 cells", "2 columns"], id="ragged row"
    ),
    pytest.param(
        ["flow_lps,dp_bar", "0,0", "-1,1", "2,2"],
        None,
        ["data.csv:3:", "column 1 (flow_lps)", "negative"],
        id="negative flow",
    ),
    pytest.param(
        ["I_small,H_Apm", "0,0", "1,-1", "2,2"],
        None,
        ["data.csv:3:", "column 2 (H_Apm)", "negative"],
        id="negative field",
    ),
    pytest.param(
        ["t_s,current_A,V_small", "0,0,12", "0.1,0,12", "0.1,0,12"],
        None,
        ["data.csv:4:", "column 1 (t_s)", "line 3"],
        id="time not increasing",
    ),
    pytest.param(
        ["t_ms,current_A,V_small", "-1,0,12", "0,0,12", "1,0,12"],
        None,
        ["data.csv:2:", "column 1 (t_ms)", "t = 0"],
        id="time negative",
    ),
    pytest.param(
        ["t_s,current_A,V_small", "0,0,12", "0.1,0,12", "0.2,0,10"],
        None,
        ["data.csv:4:", "column 3 (V_small)", "same value"],
        id="changing voltage",
    ),
    pytest.param(
        ["t_s,dp_bar,flow_lpm,V_small", "0,0,6,12", "1,1,7,12", "2,2,6,12"],
        None,
        ["data.csv:3:", "column 3 (flow_lpm)", "same value"],
        id="changing flow",
    ),
    pytest.param(
        ["t_s,current_A,coil,voltage_V", "0,0,small,1", "1,1,large,1", "2,2,small,1"],
        None,
        ["data.csv:3:", "column 3 (coil)", "'large'"],
        id="changing coil",
    ),
    pytest.param(
        ["t_s,current_A,coil,voltage_V", "0,0,mid,1", "1,1,mid,1", "2,2,mid,1"],
        None,
        ["data.csv:2:", "column 3 (coil)", "'mid'"],
        id="unknown coil cell",
    ),
    pytest.param(
        ["t_s,current_A,coil", "0,0,small", "1,1,small", "2,2,small"],
        None,
        ["data.csv", "coil small", "data.yaml", "V_small", "voltage_V"],
        id="missing voltage",
    ),
    pytest.param(
        ["t_s,dp_bar,flow_lps", "0,0,1", "1,1,1", "2,2,1"],
        None,
        ["data.yaml", "V_<coil>", "voltages_V"],
        id="missing dp-step voltage",
    ),
    pytest.param(
        ["t_s,dp_bar,flow_lps,V_small", "0,0,1,0", "1,1,1,0", "2,2,1,0"],
        None,
        ["data.csv", "0 V"],
        id="all voltages zero",
    ),
    pytest.param(
        ["t_s,current_A,V_small,V_large", "0,0,1,2", "1,1,1,2", "2,2,1,2"],
        None,
        ["data.csv", "which coil", "data.yaml"],
        id="which coil",
    ),
    pytest.param(
        ["t_s,dp_bar,flow_lps,voltage_V", "0,0,1,5", "1,1,1,5", "2,2,1,5"],
        None,
        ["data.csv:2:", "column 4 (voltage_V)", "data.yaml"],
        id="voltage without coil",
    ),
    pytest.param(
        ["t_s,dp_bar,V_small", "0,0,12", "1,1,12", "2,2,12"],
        None,
        ["data.csv", "no flow", "flow_lps", "data.yaml"],
        id="missing flow",
    ),
    pytest.param(
        ["flow_lps,dp_bar", "0,0", "# 1,1", "2,2"], None, ["data.csv", "2 data rows", "at least 3"], id="too few rows"
    ),
    pytest.param(["# nothing", ""], None, ["data.csv", "no header"], id="no header"),
    pytest.param(
        STEP,
        "voltage_V: 10\n",
        ["data.yaml (key voltage_V)", "10 V", "data.csv:2: column 3 (V_small)", "12 V"],
        id="conflicting sidecar",
    ),
    pytest.param(
        ["t_s,current_A,coil,voltage_V", "0,0,small,1", "1,1,small,1", "2,2,small,1"],
        "coil: large",
        ["data.yaml (key coil)", "data.csv:2: column 3 (coil)"],
        id="conflicting sidecar coil",
    ),
    pytest.param(
        ["t_s,dp_bar,flow_lps,V_small", "0,0,1,1", "1,1,1,1", "2,2,1,1"],
        "flow_lps: 2",
        ["data.yaml (key flow_lps)", "column 3 (flow_lps)"],
        id="conflicting sidecar flow",
    ),
    pytest.param(STEP, "coil: small\nvolts: 12\n", ["data.yaml", "'volts'", "voltage_V"], id="unknown sidecar key"),
    pytest.param(
        STEP, "voltages_V: {medium: 1}\n", ["data.yaml (key voltages_V)", "'medium'"], id="sidecar unknown coil"
    ),
    pytest.param(STEP, "voltage_V: 12 V\n", ["data.yaml (key voltage_V)", "'12 V'"], id="sidecar not a number"),
    pytest.param(STEP, "coil: [small\n", ["data.yaml:", "not valid YAML"], id="sidecar bad yaml"),
    pytest.param(["t_s,current_A", "0,0", "0.1,-0.2", "0.2,-0.3"], "coil: small\nvoltage_V: -12\n",
                 ["data.yaml (key voltage_V)", "-12 V", "positive"], id="negative sidecar voltage"),
    pytest.param(
        ["t_s,H_Apm", "0,0", "1,1", "2,2"],
        None,
        ["data.csv:1:", "t_s, H_Apm", "dp_flow needs", "field needs"],
        id="no kind",
    ),
    pytest.param(
        ["t_s,current_A,dp_bar", "0,0,0", "1,1,1", "2,2,2"],
        None,
        ["data.csv:1:", "current_step and dp_step"],
        id="two kinds",
    ),
    pytest.param(
        ["t_s,current_A,flow_lps,V_small", "0,0,1,1", "1,1,1,1", "2,2,1,1"],
        None,
        ["data.csv:1:", "column 3 (flow_lps)", "current_step"],
        id="column of another kind",
    ),
]


@pytest.mark.parametrize("rows, sidecar, fragments", ERRORS)
def test_error_messages(tmp_path, rows, sidecar, fragments):
    message = _message(tmp_path, rows, sidecar)
    for fragment in fragments:
        assert fragment in message, (fragment, message)


def test_not_utf8_names_file_and_line(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes(b"flow_lps,dp_bar\n0,0\n1,1 \xb0C\n")
    with pytest.raises(DataError, match=r"latin\.csv:3: .*UTF-8"):
        read_measurement(path, COILS)


def test_sidecar_noise_is_read_in_si(tmp_path):
    csv = tmp_path / "step.csv"
    csv.write_text("t_s,current_A\n0,0\n0.01,0.5\n0.02,0.8\n")
    (tmp_path / "step.yaml").write_text("coil: small\nvoltage_V: 12\nnoise_A: 0.02\n")
    assert read_measurement(csv, ("small", "large")).noise == 0.02
    dp = tmp_path / "dp.csv"
    dp.write_text("t_s,dp_bar\n0,1\n0.01,2\n0.02,3\n")
    (tmp_path / "dp.yaml").write_text("voltages_V: {small: 12}\nflow_lps: 0.2\nnoise_bar: 0.1\n")
    assert read_measurement(dp, ("small", "large")).noise == pytest.approx(1e4)
    (tmp_path / "dp.yaml").write_text("voltages_V: {small: 12}\nflow_lps: 0.2\nnoise_bar: -1\n")
    with pytest.raises(DataError, match="noise_bar"):
        read_measurement(dp, ("small", "large"))
