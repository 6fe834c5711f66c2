"""The pieces of the fast static solve, each against its reference: banded Cholesky against
SuperLU, block CG against a direct solve, the second-order inductance form against the exact
one, and the warm-start predictor on a field that is exactly quadratic in the currents."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from mrvalve.magnetics.discretise import _band_order
from mrvalve.magnetics.fd import WarmStart, prepare
from mrvalve.magnetics.newton import (
    MAX_BAND_WIDTH,
    BandedCholesky,
    BandTooWideError,
    EnergyState,
    Tangent,
    _pcg,
    factorise,
    factorise_spd,
    inductance_and_slopes,
    jacobian,
)


@pytest.fixture(scope="module")
def model(dual_design):
    return prepare(dual_design.geometry, dual_design.materials, dual_design.settings)


def _jacobian_at(model, currents):
    sol = model.solve(currents)
    state = EnergyState(model.system, model.cells.groups(), sol.state.psi_free, np.zeros(len(model.system.free)))
    return jacobian(model.system, state)


@pytest.fixture(scope="module")
def saturated(model):
    return _jacobian_at(model, [0.6, 1.2])


@pytest.fixture(scope="module")
def loads(model):
    return np.asfortranarray(np.column_stack(model.coil_loads))


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.fixture(scope="module")
def stale(model):
    """The factorisation of a neighbouring point's Jacobian."""
    return factorise(_jacobian_at(model, [0.3, 0.6]))


def test_jacobian_is_symmetric(saturated):
    assert abs(saturated - saturated.T).max() <= 1e-14 * abs(saturated).max()


@pytest.mark.parametrize("permuted", [False, True])
def test_banded_cholesky_solves_like_sparse_lu(model, saturated, loads, permuted):
    nz, nr = model.grid.shape
    order = np.arange(saturated.shape[0]).reshape(nz - 2, nr - 2).T.ravel() if permuted else None
    exact = factorise(saturated).solve(loads)
    banded = BandedCholesky(saturated, order)
    assert _rel(banded.solve(loads), exact) < 1e-10
    assert _rel(banded.solve(loads[:, 0].copy()), exact[:, 0]) < 1e-10


def test_band_order_numbers_along_the_shorter_side():
    assert _band_order(40, 45) is None  # nearly square: the natural order, no permutation
    order = _band_order(4, 10)
    assert sorted(order) == list(range(40))
    assert list(order[:4]) == [0, 10, 20, 30]  # column by column


def test_indefinite_matrix_falls_back_to_sparse_lu(saturated, loads):
    indefinite = (-saturated).tocsc()
    with pytest.raises(np.linalg.LinAlgError):
        BandedCholesky(indefinite)
    fallback = factorise_spd(indefinite)
    assert isinstance(fallback, spla.SuperLU)
    assert _rel(indefinite @ fallback.solve(loads), loads) < 1e-8


def test_too_wide_a_band_falls_back_to_sparse_lu():
    n = 2 * MAX_BAND_WIDTH
    matrix = (4.0 * sp.identity(n) + 0.5 * sp.coo_matrix(([1.0, 1.0], ([0, n - 1], [n - 1, 0])), shape=(n, n))).tocsc()
    with pytest.raises(BandTooWideError):
        BandedCholesky(matrix)
    rhs = np.arange(n, dtype=float)
    solver = factorise_spd(matrix)
    assert isinstance(solver, spla.SuperLU)
    np.testing.assert_allclose(matrix @ solver.solve(rhs), rhs, rtol=1e-13, atol=1e-12)


def test_block_cg_reaches_its_tolerance_per_column(saturated, loads, stale):
    rhs = np.column_stack([loads, np.zeros(len(loads))])  # a zero column has the solution zero
    x, ok = _pcg(saturated, rhs, stale.solve, 1e-9, 60)
    assert ok
    residual = np.linalg.norm(saturated @ x - rhs, axis=0)
    assert np.all(residual[:2] <= 1e-9 * np.linalg.norm(rhs[:, :2], axis=0))
    assert not np.any(x[:, 2])
    _, ok = _pcg(saturated, rhs, stale.solve, 1e-12, 2)
    assert not ok


def test_inductance_from_a_stale_preconditioner_matches_the_exact_one(model, saturated, loads, stale):
    exact_x = factorise(saturated).solve(loads)
    exact = loads.T @ exact_x
    tangent = Tangent(saturated, stale, max_cg=60)  # not fresh: the CG path, to INDUCTANCE_RTOL only
    inductance, slopes = inductance_and_slopes(model.coil_loads, tangent)
    assert tangent.factorisations == 0
    assert _rel(inductance, exact) < 1e-9
    assert _rel(slopes, exact_x) < 1e-4
    assert np.array_equal(inductance, inductance.T)


def test_prediction_is_exact_for_a_field_quadratic_in_the_currents():
    rng = np.random.default_rng(7)
    a, b, c = rng.standard_normal((3, 5, 2))  # ψ(I) = a·I + Σ_k b_k I_k² + c·I_0·I_1 per node
    psi = lambda i: a @ i + b @ (i * i) + c[:, 0] * i[0] * i[1]  # noqa: E731
    slope = lambda i: a + 2.0 * b * i + c[:, :1] * i[::-1]  # noqa: E731  ∂ψ/∂I_k
    before, here, ahead = np.array([0.1, 0.2]), np.array([0.3, 0.5]), np.array([0.6, 0.95])  # collinear
    warm = WarmStart(psi(here), None, here, slope(here), (before, psi(before)))
    (straight,) = warm.predict(ahead)
    np.testing.assert_allclose(straight, psi(ahead), rtol=1e-12, atol=1e-12)
    turn = np.array([0.3, 0.9])  # off the line: the Taylor step, off by the curvature, and ψ itself
    taylor, own = warm.predict(turn)
    np.testing.assert_allclose(taylor, psi(here) + slope(here) @ (turn - here), rtol=1e-12, atol=1e-12)
    assert np.array_equal(own, psi(here))
    assert [np.array_equal(p, psi(here)) for p in WarmStart(psi(here), None).predict(ahead)] == [True]
