"""The optimiser's fast path: a design scored on the states, steps and table nodes its requirements read.

Reference: the full evaluation on the design's whole table grid. The score and
every figure the fast path reports must agree with it to the field solver's
tolerance (1e-6 relative here; the issue asks for 1 % on t63/t95), on designs
of the thesis optimisation that bind on different requirements.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mrvalve.case import case_from_dict
from mrvalve.design.parser import design_from_dict
from mrvalve.evaluation.scoring import scored_axes, scored_spec
from mrvalve.evaluation.spec import CoilState, Requirement, eval_spec
from mrvalve.studies.optimise.search import score_only
from mrvalve.studies.optimise.study import design_config, load_study
from mrvalve.studies.point import _scored_parts, evaluate_point
from mrvalve.tables.grid import current_axes

CONFIG = Path(__file__).parents[2] / "configs" / "optimise" / "dual_coil_thesis.yaml"
DESIGNS = (  # the thesis optimum (the envelope binds), a slow small coil (t95 binds), a weak design (field binds)
    {"geometry.pole_length": 17.7, "geometry.window_depth": 5.09, "coils[0].turns": 73, "coils[1].turns": 358,
     "coils[0].wire.diameter_mm": 0.2, "coils[1].wire.diameter_mm": 0.315},
    {"geometry.pole_length": 20.0, "geometry.window_depth": 8.0, "coils[0].turns": 300, "coils[1].turns": 200,
     "coils[0].wire.diameter_mm": 0.315, "coils[1].wire.diameter_mm": 0.4},
    {"geometry.pole_length": 23.0, "geometry.window_depth": 6.0, "coils[0].turns": 60, "coils[1].turns": 90,
     "coils[0].wire.diameter_mm": 0.25, "coils[1].wire.diameter_mm": 0.2},
)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return load_study(CONFIG, 2, tmp_path_factory.mktemp("cache"))


def test_the_thesis_search_reads_only_the_score(study):
    assert score_only(study.spec)


def test_the_spec_keeps_what_the_requirements_name(study):
    case = case_from_dict(design_config(study.raw, DESIGNS[0]), source="<test>")
    (step, step_axes), (states, state_axes) = _scored_parts(case, scored_spec(case.evaluation))
    assert step.steps == ("small",) and step.signals == ("current",) and not step.states
    assert [s.name for s in states.states] == ["all"] and not states.steps  # gap field and power, all coils on
    whole = current_axes(case.design)
    assert [len(a) for a in whole] == [4, 4]
    # the small coil from 0 A to its current with the large at 0 A; the one node of both on: 4 of 16 nodes
    assert [a.tolist() for a in step_axes] == [whole[0][1:].tolist(), [0.0]]
    assert [a.tolist() for a in state_axes] == [[whole[0][-1]], [whole[1][-1]]]


def test_one_coil_reads_its_state_on_its_steps_grid(tmp_path):
    study = load_study(CONFIG, 1, tmp_path)
    params = {"geometry.pole_length": 16.4, "geometry.window_depth": 5.7, "coils[0].turns": 77,
              "coils[0].wire.diameter_mm": 0.315}
    case = case_from_dict(design_config(study.raw, params), source="<test>")
    (part, axes), = _scored_parts(case, scored_spec(case.evaluation))  # one table: the axis holds the state
    assert part.steps == ("small",) and [s.name for s in part.states] == ["small"]
    assert [len(a) for a in axes] == [4]
    raw = design_config(study.raw, params)
    assert evaluate_point(raw, params, scored=True).score == pytest.approx(evaluate_point(raw, params).score,
                                                                           abs=1e-7)


def test_node_picking(study):
    axis = np.array([-1.0, 0.0, 1.0, 2.0])
    base = eval_spec(design_from_dict(design_config(study.raw, DESIGNS[0]), source="<test>"))
    spec = scored_spec(_spec(base, [CoilState("on", (1.0, 0.5))], [("gap_field", "on", {})]))
    a, b = scored_axes(spec, ("x", "y"), (axis, axis), {})
    assert a.tolist() == [1.0]  # on a node: that node alone
    assert b.tolist() == [0.0, 1.0]  # between nodes: the cell's two corners
    one = scored_spec(_spec(base, [], [("response_t95", "", {"coil": "x", "signal": "field"})]))
    a, b = scored_axes(one, ("x", "y"), (axis, axis), {"x": 1.5})
    assert a.tolist() == [0.0, 1.0, 2.0] and b.tolist() == [0.0]  # 0 … I∞ and the node past it; y idle at 0 A
    both = scored_spec(_spec(base, [], [("response_t63", "", {"coil": "all", "signal": "current"})]))
    a, b = scored_axes(both, ("x", "y"), (axis, axis), {"x": 2.0, "y": 2.0})
    assert a.tolist() == b.tolist() == axis.tolist()  # coupled coils swing anywhere in their axes
    states = [CoilState("off", (0.0, 0.0)), CoilState("on", (2.0, 2.0)), CoilState("x", (1.0, 0.0))]
    dynamic = scored_spec(_spec(base, states, [("dynamic_range", "on", {})]))
    assert [s.name for s in dynamic.states] == ["off", "on"]  # the ratio also reads the off state


def _spec(base, states, requirements):
    """`base` with these states (the base's when none) and requirements (kind, state, params)."""
    reqs = tuple(Requirement(kind, "requirements[0]", state, params) for kind, state, params in requirements)
    return replace(base, states=tuple(states) or base.states, requirements=reqs)


@pytest.mark.parametrize("params", DESIGNS, ids=["optimum", "slow_small_coil", "weak_field"])
def test_the_fast_path_scores_as_the_full_evaluation(study, params):
    raw = design_config(study.raw, params)
    full = evaluate_point(raw, params)
    fast = evaluate_point(raw, params, scored=True)
    assert full.error is None and fast.error is None
    assert fast.score == pytest.approx(full.score, rel=1e-6, abs=1e-7)
    assert fast.feasible == full.feasible
    assert set(fast.figures) < set(full.figures)
    for name, value in fast.figures.items():
        assert value == pytest.approx(full.figures[name], rel=1e-6, abs=1e-9), name
    assert "step_all.current_t95_ms" not in fast.figures  # not read by any requirement


def test_a_pressure_requirement_on_the_other_coil(study):
    """The large coil's field-ΔP t95 and the small coil's own field: other states, steps and signals."""
    raw = design_config(study.raw, DESIGNS[0])
    raw["requirements"] = [{"kind": "response_t95", "coil": "large", "signal": "pressure", "max_ms": 300},
                           {"kind": "gap_field", "state": "small", "min_kApm": 50}]
    full = evaluate_point(raw, {})
    fast = evaluate_point(raw, {}, scored=True)
    assert math.isfinite(full.score)
    assert fast.score == pytest.approx(full.score, rel=1e-6)
    for name in ("step_large.pressure_t95_ms", "step_large.pressure_t63_ms", "small.gap_H_kApm"):
        assert fast.figures[name] == pytest.approx(full.figures[name], rel=1e-6), name
    assert "step_large.field_t95_ms" not in fast.figures and "all.gap_H_kApm" not in fast.figures


@pytest.mark.slow
def test_a_scored_search_takes_the_reference_searchs_path(tmp_path):
    """The same seed gives the same designs and scores (to 1e-6) on the fast and the all-figures path; the best
    design is then evaluated in full, so its figures are the reference's."""
    from mrvalve.studies.optimise import run_optimisation

    fast = run_optimisation(CONFIG, 2, tmp_path / "fast", budget=12, seed=3, jobs=1)
    full = run_optimisation(CONFIG, 2, tmp_path / "full", budget=12, seed=3, jobs=1, all_figures=True)
    assert fast.scored and not full.scored
    assert [e.params for e in fast.evaluations] == [e.params for e in full.evaluations]
    for a, b in zip(fast.evaluations, full.evaluations, strict=True):
        assert a.score == pytest.approx(b.score, rel=1e-6, abs=1e-7)
    assert fast.best.score == pytest.approx(full.best.score, abs=1e-12)  # both evaluated in full
    assert set(fast.best.figures) == set(full.best.figures)
    assert "step_all.current_t95_ms" in full.evaluations[0].figures
    assert "step_all.current_t95_ms" not in fast.evaluations[0].figures
    report = (tmp_path / "fast" / "report.md").read_text(encoding="utf-8")
    assert "designs scored on what their requirements read" in report


@pytest.mark.slow  # 1-7 s: in the slow tier, so the edit loop stays under 2.5 min
def test_requirements_that_read_no_table_still_score(study):
    """Only the envelope: nothing reads the table, so the design is evaluated on its whole grid."""
    raw = design_config(study.raw, DESIGNS[0])
    raw["requirements"] = [{"kind": "envelope", "max_radius_mm": 50}]
    fast = evaluate_point(raw, {}, scored=True)
    assert fast.error is None
    assert fast.score == pytest.approx(evaluate_point(raw, {}).score, abs=1e-12)
