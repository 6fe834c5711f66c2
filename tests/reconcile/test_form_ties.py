"""The separation behind `Round.form_ties`: two forms of one family whose fitted curves lie within
TIE_SEPARATION σ of each other are reported as tied, since noise alone often prefers the wrong one; forms
further apart are told apart."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mrvalve.reconcile.fit import TIE_SEPARATION, _Fitter


def _fit(prediction: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(datasets=(SimpleNamespace(prediction=prediction),))


def _separation(a: np.ndarray, b: np.ndarray, sigma: float = 1.0) -> float:
    return _Fitter.separation(SimpleNamespace(sigma=[sigma]), _fit(a), _fit(b))


def _wrong_choices(truth: np.ndarray, other: np.ndarray, seeds: int = 2000) -> float:
    """How often least squares on noisy data (σ 1) prefers `other` over the truth."""
    rng = np.random.default_rng(0)
    y = truth + rng.normal(size=(seeds, truth.size))
    return float(np.mean(np.sum((y - other) ** 2, axis=1) < np.sum((y - truth) ** 2, axis=1)))


def test_the_separation_is_the_sigma_distance_of_the_curves():
    x = np.linspace(0.0, 1.0, 25)
    assert _separation(x, x + 0.2) == np.sqrt(25 * 0.04)
    assert _separation(x, x + 0.2, sigma=0.1) == np.sqrt(25 * 4.0)


def test_below_the_tie_separation_noise_picks_the_wrong_form_often():
    x = np.linspace(0.0, 1.0, 33)
    truth = 10.0 * x ** 0.5
    for scale, tied in [(0.5, True), (0.9, True), (1.1, False), (2.0, False)]:
        other = truth + scale * TIE_SEPARATION / np.sqrt(x.size) * np.sign(np.sin(9.0 * x) + 0.1)
        assert (_separation(truth, other) < TIE_SEPARATION) is tied
        wrong = _wrong_choices(truth, other)
        assert (wrong > 0.025) is tied, (scale, wrong)
