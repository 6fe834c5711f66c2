"""No behaviour change: the shipped configs' `evaluate --json`, `strut --json` and `sweep.csv`, and
`reconcile --json` on the thesis' records of the original valve, agree with the record in tests/golden/
(floats within 1e-9 relative, everything else exactly; timings and written paths are left out).

A refactoring must keep these green. An intended change of output rewrites the record with
`python tests/golden_outputs.py`, and its commit says why.
"""

from __future__ import annotations

import golden_outputs as golden
import pytest


def _check(file: str) -> None:
    recorded = golden.parse(file, (golden.GOLDEN / file).read_text())
    produced = golden.parse(file, golden.outputs()[file]())
    differences = golden.same(recorded, produced, file)
    assert not differences, "\n".join(differences[:20])


@pytest.mark.parametrize("name", golden.DESIGNS)
def test_evaluate_json_is_unchanged(name):
    _check(f"evaluate_{name}.json")


@pytest.mark.slow
def test_strut_json_is_unchanged():
    _check("strut_mr4s4.json")


@pytest.mark.slow
def test_reconcile_json_is_unchanged():
    _check("reconcile_thesis_original.json")


@pytest.mark.slow
def test_sweep_csv_is_unchanged():
    _check("sweep_dual_coil_gap_turns.csv")


def test_the_comparison_sees_a_change():
    """The comparison is not blind: a float off in its tenth digit and a renamed key are differences."""
    assert golden.same({"a": [1.0, 2.0]}, {"a": [1.0, 2.0 * (1 + 1e-8)]})
    assert golden.same({"a": 1.0}, {"b": 1.0})
    assert not golden.same({"a": [1.0, "x"]}, {"a": [1.0 * (1 + 1e-12), "x"]})
