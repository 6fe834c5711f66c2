"""`field_drops` (many |H| profiles at one flow, one pass) against `pressure_drop` called once per profile."""

from __future__ import annotations

import numpy as np
import pytest

from mrvalve.hydraulics.annulus import Annulus, field_drops, pressure_drop
from mrvalve.hydraulics.rheology import Viscosity, YieldStress

ANNULUS = Annulus(gap=0.51e-3, mean_radius=27.3e-3, length=0.05)
Z = np.linspace(-0.02, 0.02, 41)
TAU = YieldStress("carlson", phi=0.32).scaled_to_saturate_at(40e3)
RNG = np.random.default_rng(7)
PROFILES = np.array([a * 3e5 * np.exp(-(Z / 0.012) ** 2) * (1 + 0.05 * RNG.standard_normal(Z.size))
                     for a in np.linspace(0.0, 1.2, 9)])  # zero field to saturation, with ripple
CASES = {
    "bingham, Yang's c": ("bingham", 0.11, {"c": "yang"}),
    "bingham, exact": ("bingham", 0.11, {"c": "exact"}),
    "bingham, c = 2.5": ("bingham", 0.11, {"c": 2.5}),
    "bingham, thinning plastic law": ("bingham", Viscosity.carreau(0.11, 2e4, 0.5), {"c": "yang"}),
    "grobler": ("grobler", None, {}),
    "shear thinning (thesis eq. 21)": ("shear_thinning", None, {}),
    "bingham with a field loss": ("bingham", 0.11, {"field_loss_flow": 1e-4, "field_loss_exponent": 1.5}),
}


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("flow", [0.0, 2e-4])
def test_each_profile_gets_the_field_part_of_pressure_drop(case, flow):
    model, viscosity, options = CASES[case]
    batch = field_drops(model, flow, ANNULUS, Z, PROFILES, TAU, viscosity, **options)
    one_by_one = [float(pressure_drop(model, [flow], ANNULUS, Z, h, TAU, viscosity, **options).field[0])
                  for h in PROFILES]
    assert batch.shape == (len(PROFILES),)
    assert batch[0] == 0.0 and batch[-1] > 0.0
    np.testing.assert_allclose(batch, one_by_one, rtol=1e-12, atol=0.0)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="one flow and a 2-D array"):
        field_drops("bingham", [1e-4, 2e-4], ANNULUS, Z, PROFILES, TAU, 0.11)
    with pytest.raises(ValueError, match="finite"):
        field_drops("bingham", 1e-4, ANNULUS, Z, np.full((2, Z.size), np.nan), TAU, 0.11)
    with pytest.raises(ValueError, match="model"):
        field_drops("casson", 1e-4, ANNULUS, Z, PROFILES, TAU, 0.11)
