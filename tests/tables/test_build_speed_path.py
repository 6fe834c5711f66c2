"""The fast table path (predicted warm starts, reused factorisations, banded Cholesky, cheap
inductance solves) against a reference: every point solved from zero at a tight tolerance, its
incremental inductances by a sparse direct solve with the exact Jacobian at the solution."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse.linalg as spla
import shipped
import yaml

from mrvalve.design.parser import design_from_dict
from mrvalve.magnetics.fd import FdModel, prepare
from mrvalve.magnetics.newton import EnergyState, jacobian
from mrvalve.magnetics.settings import SolverSettings
from mrvalve.tables.build import build_table

REFERENCE_TOLERANCE = 1e-11  # relative Newton residual of the reference solves (the default is 1e-7)
AGREEMENT = 1e-5  # of each quantity's largest magnitude over the table


def _design():
    """The dual-coil valve on a 4 × 4 current grid spanning both coils' signs and saturation."""
    raw = yaml.safe_load(Path(shipped.DUAL).read_text(encoding="utf-8"))
    raw["tables"] = {"currents": {"small": {"min": -0.6, "max": 0.6, "steps": 4},
                                  "large": {"min": -1.2, "max": 1.2, "steps": 4}}}
    return design_from_dict(raw)


def _reference_solver(model: FdModel):
    """Each point from zero; L_incremental = Fᵀ·J⁻¹·F by SuperLU with J rebuilt at the solution."""
    def solve(currents, previous=None):
        sol = model.solve(currents)
        state = EnergyState(model.system, model.cells.groups(), sol.state.psi_free, np.zeros(len(model.system.free)))
        loads = np.column_stack(model.coil_loads)
        exact = loads.T @ spla.spsolve(jacobian(model.system, state).tocsc(), loads)
        return replace(sol, inductance_incremental=0.5 * (exact + exact.T))
    return solve


@pytest.fixture(scope="module")
def tables():
    design = _design()
    fast = prepare(design.geometry, design.materials, design.settings)
    settings: SolverSettings = design.settings
    tight = replace(settings, newton=replace(settings.newton, tolerance=REFERENCE_TOLERANCE))
    reference = _reference_solver(prepare(design.geometry, design.materials, tight))
    return (build_table(design, fast.solve), build_table(design, fast.solve),
            build_table(design, reference, warm=False))


def _worst(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


@pytest.mark.slow  # 1-7 s: in the slow tier, so the edit loop stays under 2.5 min
def test_every_tabulated_quantity_matches_cold_tight_solves(tables):
    fast, _, reference = tables
    assert set(fast.quantities) == set(reference.quantities)
    worst = {name: _worst(fast.quantities[name], reference.quantities[name]) for name in reference.quantities}
    assert max(worst.values()) <= AGREEMENT, worst
    for name in ("small.L_incremental", "large.L_incremental", "L_incremental[small,large]", "energy"):
        assert name in worst


def test_probe_profiles_match_cold_tight_solves(tables):
    fast, _, reference = tables
    for probe, (z, h) in reference.profiles.items():
        zf, hf = fast.profiles[probe]
        np.testing.assert_array_equal(zf, z)
        assert _worst(hf, h) <= AGREEMENT, probe


def test_fast_path_is_deterministic(tables):
    first, second, _ = tables
    for name, values in first.quantities.items():
        np.testing.assert_array_equal(values, second.quantities[name], err_msg=name)
    for probe, (_, h) in first.profiles.items():
        np.testing.assert_array_equal(h, second.profiles[probe][1], err_msg=probe)
