"""Coupled step responses kept beside the tables: a stored response gives the evaluation bit for bit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import shipped
import yaml

from mrvalve.design.parser import design_from_dict
from mrvalve.design.solve import point_solver
from mrvalve.evaluation.evaluate import evaluate
from mrvalve.evaluation.figures import figure_columns
from mrvalve.evaluation.stepstore import StepStore
from mrvalve.tables.build import build_table


def _design_and_table():
    raw = yaml.safe_load(shipped.DUAL.read_text(encoding="utf-8"))
    raw["solver"] = {"h_max": 2.0}
    raw["tables"] = {"currents": {"small": {"min": -0.2, "max": 0.7, "steps": 4},
                                  "large": {"min": -0.35, "max": 1.45, "steps": 4}}}
    design = design_from_dict(raw, source="<test>")
    return design, build_table(design, point_solver(design))


def test_a_stored_coupled_step_gives_the_same_evaluation(tmp_path):
    design, table = _design_and_table()
    store = StepStore(tmp_path / "steps")
    plain = figure_columns(evaluate(design, table))
    first = figure_columns(evaluate(design, table, store=store))
    assert len(list((tmp_path / "steps").glob("*.npz"))) == 1  # the step on all coils; one-coil steps are cheap
    again = figure_columns(evaluate(design, table, store=store))
    assert plain == first == again


def test_other_voltages_or_a_hand_made_table_are_not_read_from_the_store(tmp_path):
    design, table = _design_and_table()
    store = StepStore(tmp_path / "steps")
    evaluate(design, table, store=store)
    raw = {**design.raw, "coils": [{**c, "supply": {"voltage": 10}} for c in design.raw["coils"]]}
    other = design_from_dict(raw, source="<test>")
    hand_made = replace(table, meta={})
    assert figure_columns(evaluate(other, table, store=store)) == figure_columns(evaluate(other, table))
    assert figure_columns(evaluate(design, hand_made, store=store)) == figure_columns(evaluate(design, table))
    assert len(list((tmp_path / "steps").glob("*.npz"))) == 2
    assert np.all([p.stat().st_size > 0 for p in (tmp_path / "steps").glob("*.npz")])
