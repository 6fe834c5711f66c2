"""The evaluator on the shipped valves: thesis findings, requirements, score, report and errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shipped
import yaml
from typer.testing import CliRunner

from mrvalve.base.errors import ConfigError, MrvalveError
from mrvalve.cli import app
from mrvalve.design.parser import design_from_dict
from mrvalve.evaluation.evaluate import evaluate, gap_annulus
from mrvalve.evaluation.spec import eval_spec
from mrvalve.hydraulics.annulus import viscous_drop
from mrvalve.tables.store import load_table

DUAL = str(shipped.CONFIGS / "dual_coil_051.yaml")
WIDE = str(shipped.CONFIGS / "dual_coil_120.yaml")


@pytest.fixture(scope="module")
def dual(dual_design, dual_evaluation):
    return dual_design, dual_evaluation


@pytest.fixture(scope="module")
def wide(wide_design, wide_table):
    return wide_design, evaluate(wide_design, wide_table)


def test_annulus_comes_from_the_geometry(dual):
    design, ev = dual
    assert ev.annulus.gap == pytest.approx(0.51e-3, rel=1e-9)
    assert ev.annulus.mean_radius == pytest.approx(27.01e-3 + 0.255e-3, rel=1e-9)
    assert ev.annulus.length == pytest.approx(50e-3, rel=1e-9)
    assert gap_annulus(design, 10e-3).length == pytest.approx(60e-3)


def test_off_state_is_the_viscous_drop(dual):
    design, ev = dual
    off = ev.state("off")
    spec = eval_spec(design)
    expected = viscous_drop(off.flows, ev.annulus, spec.fluid.viscosity)
    assert np.allclose(off.dp.total, expected, rtol=1e-12)
    assert np.all(off.dp.field == 0)


def test_thesis_findings_on_the_dual_coil_valves(dual, wide):
    """§5.6–5.7: the 0.51 mm valve's off-state ΔP is several times the 1.2 mm version's; §4.2: the small
    coil alone gives well under half of the ≈ 220 kA/m blocking field; both coils reach it."""
    _, ev = dual
    _, ev_wide = wide
    q = 0.2e-3
    ratio = np.interp(q, ev.state("off").flows, ev.state("off").dp.total) / np.interp(
        q, ev_wide.state("off").flows, ev_wide.state("off").dp.total)
    assert ratio > 5  # (1.21/0.51)^3 at a similar circumference: ≈ 13
    assert ev.state("small").gap_h_active < 0.5 * 220e3
    assert ev.state("all").gap_h_active > 220e3
    # field-induced damping dominates at low flow, so switching on raises ΔP by a large factor
    assert ev.state("all").blocking_dp > 50 * ev.state("off").blocking_dp


def test_profile_integration_differs_from_one_mean_field(dual):
    """τy(H) saturates, so the dip beside the spacer costs less than one mean |H| would say."""
    _, ev = dual
    s = ev.state("all")
    assert s.blocking_field_dp < 0.9 * s.field_dp_uniform


def test_step_responses_and_the_thesis_requirement(dual):
    _, ev = dual
    small = ev.step("small")
    t63, t95 = small.times["current"]
    assert 0 < t63 < t95
    assert t95 > 2 * small.l_over_r  # saturation does not make 95 % = 3 L/R: here about 2.7
    assert small.times["field"][1] >= t95 * 0.95  # the field follows the current
    large = ev.step("large")
    assert large.times["current"][1] > 2 * t95
    req = {r.kind: r for r in ev.requirements}
    assert req["response_t95"].value == pytest.approx(t95 * 1e3)
    assert req["response_t95"].passed is (t95 <= 0.030)
    assert req["gap_field"].passed
    assert ev.feasible is all(r.passed for r in ev.requirements)
    assert ev.score == pytest.approx(min(r.margin for r in ev.requirements))


def _with(raw_path: str, **sections) -> dict:
    raw = yaml.safe_load(Path(raw_path).read_text(encoding="utf-8"))
    raw.update(sections)
    return raw


def test_requirement_kinds_report_value_bound_and_margin():
    raw = _with(DUAL, requirements=[
        {"kind": "off_state_dp", "flow_lps": 0.3, "max_bar": 5},
        {"kind": "blocking_dp", "min_bar": 30},
        {"kind": "dynamic_range", "flow_lps": 0.1, "min_ratio": 3},
        {"kind": "dp_band", "state": "small", "lower": [[0.1, 20], [0.5, 30]], "upper": [[0.1, 60], [0.5, 80]]},
        {"kind": "envelope", "max_radius_mm": 40, "max_length_mm": 100},
    ])
    design = design_from_dict(raw)
    ev = evaluate(design, load_table(str(shipped.RESULTS / "dual_coil_051")))
    by = {}
    for r in ev.requirements:
        by.setdefault(r.kind, []).append(r)
    off = by["off_state_dp"][0]
    off_dp = np.interp(0.3e-3, ev.state("off").flows, ev.state("off").dp.total) / 1e5
    assert off.value == pytest.approx(off_dp) and off.margin == pytest.approx((5 - off_dp) / 5)
    assert by["blocking_dp"][0].value == pytest.approx(ev.state("all").blocking_dp / 1e5)
    assert {r.description.split(" the ")[1].split(" band")[0] for r in by["dp_band"]} == {"lower", "upper"}
    assert all(r.passed for r in by["dp_band"])
    radius, length = by["envelope"]
    assert radius.value == pytest.approx(46.52, abs=0.01) and not radius.passed
    assert length.value == pytest.approx(50.0) and length.passed
    assert not ev.feasible and ev.score < 0


@pytest.mark.parametrize(
    ("sections", "key", "text"),
    [
        ({"requirements": [{"kind": "speed", "max": 1}]}, "requirements[0].kind", "must be one of"),
        ({"requirements": [{"kind": "response_t95", "coil": "tiny", "max_ms": 30}]}, "requirements[0].coil",
         "no coil named 'tiny'"),
        ({"requirements": [{"kind": "gap_field", "state": "both", "min_kApm": 220}]}, "requirements[0].state",
         "no state named 'both'"),
        ({"requirements": [{"kind": "off_state_dp", "max_bar": 5}]}, "requirements[0].flow_lps", "is required"),
        ({"requirements": [{"kind": "power", "max_W": -1}]}, "requirements[0].max_W", "must be > 0"),
        ({"requirements": [{"kind": "dp_band", "lower": [[0.3, 1], [0.1, 2]]}]}, "requirements[0].lower",
         "increasing flow"),
        ({"fluid": {"yield_stress": {"model": "carlson", "phi": 0.9}}}, "fluid.yield_stress.phi", "phi"),
        ({"fluid": {"yield_stress": {"model": "table", "points": [[0, 0], [1e5, 30e3], [2e5, 20e3]]}}},
         "fluid.yield_stress.points", "decrease"),
        ({"fluid": {"viscosity": 0}}, "fluid.viscosity", "must be > 0"),
        ({"hydraulics": {"model": "herschel"}}, "hydraulics.model", "must be one of"),
        ({"hydraulics": {"c": "fast"}}, "hydraulics.c", "yang / exact"),
        ({"hydraulics": {"model": "bingham", "C": 2}}, "hydraulics.C", "shear_thinning"),
        ({"hydraulics": {"flow_lps": {"min": 0.5, "max": 0.1}}}, "hydraulics.flow_lps.max", "must exceed"),
        ({"states": [{"name": "x", "currents": {"tiny": 1}}]}, "states[0].currents.tiny", "no coil named"),
    ],
)
def test_bad_evaluation_sections_name_the_key(sections, key, text):
    design = design_from_dict(_with(DUAL, **sections))
    with pytest.raises(ConfigError) as err:
        eval_spec(design)
    assert err.value.key == key
    assert text in str(err.value)


@pytest.mark.slow
def test_cli_evaluate_json_and_plots(tmp_path):
    runner = CliRunner()
    result = runner.invoke(app, ["evaluate", DUAL, "--table", str(shipped.RESULTS / "dual_coil_051"), "--json",
                                 "--plot", str(tmp_path)])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert set(data["states"]) == {"off", "small", "large", "all"}
    assert data["responses"]["small"]["current_t95_ms"] > data["responses"]["small"]["current_t63_ms"]
    assert data["feasible"] is False and data["score"] < 0
    assert {p.name for p in tmp_path.iterdir()} == {"dp_q.png", "step_response.png", "yield_stress.png"}
    text = runner.invoke(app, ["evaluate", DUAL])
    assert text.exit_code == 0 and "feasible: no" in text.stdout


@pytest.mark.slow
def test_transient_response_option_shows_the_eddy_current_lag(dual):
    """--response transient: with eddy currents in the solid steel (and the closed aluminium spacer ring)
    the small coil's current jumps within a millisecond while its gap field takes far longer."""
    design, lumped = dual
    ev = evaluate(design, load_table(str(shipped.RESULTS / "dual_coil_051")), response="transient")
    current_t63 = ev.step("small").times["current"][0]
    field_t63 = ev.step("small").times["field"][0]
    assert current_t63 < 1e-3 < field_t63
    assert field_t63 > 5 * lumped.step("small").times["field"][0]
    with pytest.raises(MrvalveError, match="unknown response model"):
        evaluate(design, load_table(str(shipped.RESULTS / "dual_coil_051")), response="fast")


def test_text_report_says_when_a_level_was_not_reached(dual_evaluation):
    from mrvalve.evaluation.report import evaluation_summary, evaluation_text

    data = evaluation_summary(dual_evaluation)
    assert "not reached" not in evaluation_text(data)
    data["responses"]["small"]["field_t95_ms"] = None
    text = evaluation_text(data)
    assert "—*" in text and "* not reached within the simulated run" in text


def test_a_state_at_an_absurd_current_warns_even_with_a_stored_table(dual_design, dual_table):
    """The table was solved elsewhere, so the evaluator checks the states' own currents (A/mm² in the wire)."""
    import dataclasses

    from mrvalve.base.errors import MrvalveWarning
    from mrvalve.evaluation.spec import CoilState

    spec = eval_spec(dual_design)
    absurd = dataclasses.replace(spec, states=(CoilState("absurd", (1e6, 0.0)),), requirements=())
    with pytest.warns(MrvalveWarning, match=r"coil 'small'.*A/mm²"), pytest.raises(MrvalveError, match="table"):
        evaluate(dual_design, dual_table, absurd)
