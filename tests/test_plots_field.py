"""The field map (plots/field.py) of a P2 mesh solution: a full-colour PNG, |B| jumping at region edges."""

from __future__ import annotations

import numpy as np
import pytest

from mrvalve.design.solve import solve_design
from mrvalve.magnetics.solution import MeshFieldMap
from mrvalve.plots.field import _region_node_field, field_map
from mrvalve.plots.figure import pyplot

MIN_PNG_BYTES = 50_000


@pytest.fixture(scope="module")
def fe_solution(dual_design):
    solution = solve_design(dual_design, backend="fe")
    assert isinstance(solution.field, MeshFieldMap)
    return solution


def test_a_mesh_solution_draws_a_full_colour_map(dual_design, fe_solution, tmp_path):
    path = field_map(dual_design.geometry, fe_solution, tmp_path / "field.png", mesh=True)
    assert path.stat().st_size > MIN_PNG_BYTES
    left = pyplot().imread(path)[:, :700, :3].reshape(-1, 3)  # the map panel
    assert len(np.unique(np.round(left * 255), axis=0)) > 2000  # a smooth map, not a blank or flat panel


def test_node_values_average_within_a_region_so_the_steel_fluid_jump_stays(dual_design, fe_solution):
    fm = fe_solution.field
    names = [r.name for r in dual_design.geometry.regions]
    core_nodes, core_sub, core_b = _region_node_field(fm, names.index("core"))
    gap_nodes, _, gap_b = _region_node_field(fm, names.index("gap"))
    assert core_sub.shape == (4 * np.sum(fm.region == names.index("core")), 3)
    assert core_sub.max() == len(core_nodes) - 1 and np.all(core_b >= 0)
    shared, in_core, in_gap = np.intersect1d(core_nodes, gap_nodes, return_indices=True)
    assert len(shared) > 50  # the interface r = 27.01 mm
    ratio = np.median(core_b[in_core] / gap_b[in_gap])
    assert ratio > 1.1  # steel carries more |B| than the fluid beside it (tangential H continuous, μ higher)
