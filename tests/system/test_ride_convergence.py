"""Every ride figure at the default tolerance against a run at a tenth of it (slow tier).

On ISO 8608 roads C and D at 50 km/h, for the valve as designed and at 10 % of its ΔP, passive soft_0
and skyhook 2000 N·s/m: each figure lies within 1 % of the finer run, or the run says it did not
converge (a chaotic case, whose figures are then not quoted), and the quoted error bounds the
difference to the finer run.
"""

from __future__ import annotations

import dataclasses

import pytest
import shipped

from mrvalve.design.parser import load_design
from mrvalve.evaluation.spec import eval_spec
from mrvalve.system.quarter_car import (
    CONVERGED_FIGURES,
    DEFAULT_TOLERANCE,
    quarter_car_for,
    ride_case,
    ride_figures,
    ride_with_error,
)
from mrvalve.system.roads import iso8608_road
from mrvalve.system.spec import system_spec
from mrvalve.system.strut import Strut, StrutLaw, strut_valve_map
from mrvalve.tables.store import load_table

pytestmark = pytest.mark.slow
CONVERGED_RTOL = 1e-2


@pytest.fixture(scope="module")
def world():
    design = load_design(shipped.MR4S4)
    return design, load_table(shipped.WIDE_TABLE)


def _case(world, scale: float, gain: float | None):
    design, table = world
    evaluation = eval_spec(design)
    law, vehicle, control = ride_case(design, table, system_spec(design), evaluation, "soft_0", gain)
    if scale != 1.0:
        spec = dataclasses.replace(law.strut.spec, valve_dp_scale=scale)
        vmap = strut_valve_map(design, table, spec, [law.strut.setting], evaluation)
        law = StrutLaw(Strut(spec, vmap, law.strut.setting))
    return law, vehicle, control


@pytest.mark.parametrize("road_class", ["C", "D"])
@pytest.mark.parametrize("scale", [1.0, 0.1])
@pytest.mark.parametrize("gain", [None, 2000.0])
def test_figures_at_the_default_tolerance_agree_with_a_tenth_of_it(world, road_class, scale, gain):
    road = iso8608_road(road_class, speed=50 / 3.6, duration=10.0, seed=1)
    law, vehicle, control = _case(world, scale, gain)
    run, figures, errors = ride_with_error(law, vehicle, road, control)
    if not errors.converged:
        print(f"{road_class} × {scale} sky {gain}: not converged ({max(errors.relative.values()):.1%})")
        return
    finer = ride_figures(quarter_car_for(law, vehicle, road, control, tolerance=run.tolerance / 10))
    for name in CONVERGED_FIGURES:
        a, b = getattr(figures, name), getattr(finer, name)
        assert a == pytest.approx(b, rel=CONVERGED_RTOL), name
        assert abs(a - b) <= max(errors.relative[name] * abs(a), 1e-3 * abs(b)), name  # the quote bounds it
    assert run.tolerance <= DEFAULT_TOLERANCE
