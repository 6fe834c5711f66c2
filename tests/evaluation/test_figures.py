"""The figure columns: computed from the evaluation itself, they agree with the report, and their names parse."""

from __future__ import annotations

import math

import pytest

from mrvalve.evaluation.figures import figure_columns, is_figure, parse_column, requirement_margins
from mrvalve.evaluation.report import evaluation_summary


def test_columns_agree_with_the_report(dual_evaluation):
    """Two independent paths from one evaluation: the flat columns and the `evaluate --json` report."""
    columns = figure_columns(dual_evaluation)
    report = evaluation_summary(dual_evaluation)
    for state, s in report["states"].items():
        assert columns[f"{state}.gap_H_kApm"] == s["gap_H_active_kApm"]
        assert columns[f"{state}.blocking_dp_bar"] == s["blocking_dp_bar"]
        assert columns[f"{state}.dp_max_flow_bar"] == s["dp_bar"][-1]
        assert columns[f"{state}.power_W"] == s["power_W"]
        assert columns[f"{state}.field_saturation_flow_lps"] == s["field_saturation_flow_lps"]
    for step, r in report["responses"].items():
        for key, value in r.items():
            if key != "voltages_V":
                assert columns[f"step_{step}.{key}"] == value
    assert [v for _, v in requirement_margins(columns)] == [r["margin"] for r in report["requirements"]]
    assert columns["gap_mm"] == pytest.approx(0.51)


def test_every_column_parses_back_to_its_scope_and_unit(dual_evaluation):
    columns = figure_columns(dual_evaluation)
    for name in columns:
        column = parse_column(name)
        assert column.name == name and is_figure(name)
        assert column.scope in ("state", "step", "requirement", "design")
    assert parse_column("all.blocking_dp_bar").label == "all coils on: blocking ΔP (bar)"
    assert parse_column("step_small.current_t95_ms").label == "step on the small coil: current 95 % time (ms)"
    assert parse_column("req2.response_t95.margin").where == "2"
    assert not is_figure("coils[0].turns") and not is_figure("geometry.gap")


def test_an_unreached_level_is_none_not_nan(dual_evaluation):
    columns = figure_columns(dual_evaluation)
    assert all(v is None or math.isfinite(v) for v in columns.values())
