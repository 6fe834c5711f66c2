"""Convergence study of the fe backend on valves of different character (slow tier).

Each geometry is solved on its default mesh and on two nested uniform
refinements (each triangle split into four, h halved each time). From the
three levels come, per figure (gap mean |H|, each active segment's mean, each
coil's λ): the observed order p = log2(|Q0 − Q1| / |Q1 − Q2|), the
Richardson-extrapolated answer Q* = Q2 + (Q2 − Q1)/(2^p − 1) (p clipped to
[1, 4]), the default mesh's error against Q*, and the estimator's own figure
(levels 0 and 1 with p = 2) against that error.

Asserted: every default figure within 0.3 % of Q*; λ converging at an order of
at least 1.2; and the estimate bracketing the true error within a factor of 3
wherever that error is above 2e-4 (below it the levels may oscillate by as
much, so the error is not resolved; the estimate must then stay under 0.1 %).
"""

from __future__ import annotations

import numpy as np
import pytest
import shipped

from mrvalve.design.model import with_currents
from mrvalve.design.parser import load_design
from mrvalve.magnetics.estimate import ASSUMED_ORDER, nested_solutions
from mrvalve.magnetics.fe import prepare_fe

pytestmark = pytest.mark.slow

DEFAULT_TOLERANCE = 3e-3
MIN_LAMBDA_ORDER = 1.2
RESOLVED = 2e-4  # errors below this are at the level where nested levels oscillate (the meshes' own noise)


STUDY = {  # valve → config: in words, the module doc of each config file
    "dual_coil_housing": shipped.CONFIGS / "dual_coil_051.yaml",
    "single_coil_saturating": shipped.CONFIGS / "original_single_coil.yaml",
    **{p.stem: p for p in sorted((shipped.CONFIGS / "study").glob("*.yaml"))},
}
GEOMETRIES = tuple(STUDY)


def _figures(solution) -> dict[str, float]:
    out = {}
    for p in solution.probes:
        out[f"{p.name}.mean_H"] = p.mean_h
        for k, s in enumerate(p.segments):
            out[f"{p.name}.active_H[{k}]"] = s.mean_h
    for name, lam in zip(solution.coil_names, solution.flux_linkage, strict=True):
        out[f"λ {name}"] = float(lam)
    return out


def _study(design) -> list[dict[str, float]]:
    """Figures on the default mesh and two nested refinements."""
    model = prepare_fe(design.geometry, design.materials, design.settings)
    return [_figures(s) for s in nested_solutions(model, with_currents(design, {}))]


@pytest.fixture(scope="module", params=GEOMETRIES)
def study(request):
    return request.param, _study(load_design(str(STUDY[request.param])))


def test_default_mesh_within_tolerance_with_its_observed_order_and_an_honest_estimate(study):
    name, levels = study
    print(f"\n{name}: figure, default, observed order, extrapolated, default error, estimate")
    for key in levels[0]:
        q0, q1, q2 = (lev[key] for lev in levels)
        if q2 == 0.0:
            continue
        ratio = abs(q0 - q1) / max(abs(q1 - q2), 1e-300)
        order = float(np.log2(ratio)) if ratio > 0 else float("nan")
        p = float(np.clip(order if np.isfinite(order) else ASSUMED_ORDER, 1.0, 4.0))
        converged = q2 + (q2 - q1) / (2.0**p - 1.0)
        error = q0 / converged - 1.0
        estimate = 2.0**ASSUMED_ORDER / (2.0**ASSUMED_ORDER - 1.0) * (q0 - q1) / q0
        print(f"  {key:18s} {q0:14.6g}  p = {order:5.2f}  Q* = {converged:14.6g}  error {error * 100:+.4f} %"
              f"  estimate {estimate * 100:+.4f} %")
        assert abs(error) < DEFAULT_TOLERANCE, (name, key, error)
        if key.startswith("λ"):
            assert order >= MIN_LAMBDA_ORDER, (name, key, order)
        if abs(error) > RESOLVED:
            assert 1 / 3 <= abs(estimate) / abs(error) <= 3, (name, key, error, estimate)
        else:
            assert abs(estimate) < 1e-3, (name, key, error, estimate)
