"""Tests of mrvalve.rheology and mrvalve.hydraulics: yield stress, viscosity, pressure drop."""

import math

import numpy as np
import pytest
import shipped
from scipy.optimize import brentq

from mrvalve.hydraulics.annulus import (
    GROBLER,
    Annulus,
    GroblerConstants,
    bingham_gradient_exact,
    minor_loss,
    pressure_drop,
    trapezoid_weights,
    viscous_drop,
    wall_shear_rate,
    yang_coefficient,
    yield_integral,
)
from mrvalve.hydraulics.limits import blocking_pressure, field_limit, field_saturation_flow
from mrvalve.hydraulics.rheology import (
    CARLSON_K,
    GROBLER_VISCOSITY,
    THESIS_VISCOSITY,
    Viscosity,
    YieldStress,
    carlson_yield_stress,
)

# A simple channel with round numbers: g = 1 mm, w = 2π r_m = 0.1 m, L = 50 mm.
GAP = 1e-3
WIDTH = 0.1
ANNULUS = Annulus(gap=GAP, mean_radius=WIDTH / (2 * math.pi), length=0.05)
ETA = 0.1  # Pa·s
Q = 1e-4  # m³/s
TAU = 20e3  # Pa
# The probe covers 40 of the 50 mm, with uneven sample spacing.
Z = np.array([-0.02, -0.017, -0.01, -0.004, 0.0, 0.003, 0.011, 0.02])
SPAN = 0.04
UNIFORM_TAU = YieldStress("table", table_h=(0.0, 1e6), table_tau=(TAU, TAU))  # τy = 20 kPa at any H
H_ANY = np.full(Z.size, 1e5)

MRF132 = YieldStress("carlson", phi=0.32)

# docs/data_sources.md §2b, [CALC] table of Carlson's fit: H in kA/m, τy in kPa for φ = 0.32
CARLSON_TAU_032 = [
    (0, 0.00), (20, 6.03), (40, 11.87), (60, 17.35), (80, 22.36), (100, 26.81), (150, 35.40),
    (200, 40.81), (250, 43.98), (300, 45.76), (400, 47.26), (500, 47.69), (700, 47.85), (1000, 47.86),
]  # fmt: skip

# docs/data_sources.md §4: R = ΔPτ/ΔPη, the exact c, Yang's c and the ΔP error of Yang's formula
C_TABLE_R = [0.01, 0.1, 1, 3, 10, 30, 100, 1000]
C_TABLE_EXACT = [3.000, 2.976, 2.709, 2.503, 2.313, 2.193, 2.110, 2.036]
C_TABLE_YANG = [3.066, 3.032, 2.784, 2.525, 2.270, 2.147, 2.094, 2.072]
C_TABLE_ERROR = [0.001, 0.004, 0.020, 0.008, -0.018, -0.021, -0.007, 0.018]

REPO = shipped.ROOT


def _exact_c(R: float) -> float:
    """Effective c of the exact solution at R = τy w g²/(12ηQ) (channel above, τy = TAU)."""
    q = TAU * WIDTH * GAP**2 / (12 * ETA * R)
    g_exact = float(bingham_gradient_exact(q, TAU, GAP, WIDTH, ETA))
    g_newton = 12 * ETA * q / (WIDTH * GAP**3)
    return (g_exact - g_newton) * GAP / TAU


# ---------------------------------------------------------------------------
# rheology


def test_carlson_constant_is_the_literature_value():
    assert CARLSON_K == 271700.0
    # saturation C·K·φ^1.5239 at φ = 0.32: 47.9 kPa (docs/data_sources.md §2b), not 4.8 kPa
    assert MRF132.saturation == pytest.approx(47.86e3, abs=20)


@pytest.mark.parametrize(("h_kam", "tau_kpa"), CARLSON_TAU_032)
def test_carlson_reproduces_data_table(h_kam, tau_kpa):
    assert float(carlson_yield_stress(h_kam * 1e3, 0.32)) / 1e3 == pytest.approx(tau_kpa, abs=0.05)
    assert float(MRF132(-h_kam * 1e3)) / 1e3 == pytest.approx(tau_kpa, abs=0.05)  # even in H


def test_carrier_factor_scales():
    h = np.array([5e4, 2e5])
    np.testing.assert_allclose(carlson_yield_stress(h, 0.32, 1.16), 1.16 * carlson_yield_stress(h, 0.32))


def test_scaled_to_saturate_at_40_kpa():
    thesis = MRF132.scaled_to_saturate_at(40e3)
    assert thesis.saturation == pytest.approx(40e3, rel=1e-12)
    assert float(thesis(1e8)) == pytest.approx(40e3, rel=1e-12)
    assert thesis.scale == pytest.approx(40e3 / 47.86e3, rel=1e-3)
    # the shape is kept: τy(100 kA/m) scales from 26.81 kPa by 40/47.86
    assert float(thesis(1e5)) == pytest.approx(26.81e3 * 40e3 / MRF132.saturation, rel=2e-4)
    table = YieldStress("table", table_h=(1e4, 1e5), table_tau=(5e3, 30e3))
    assert table.scaled_to_saturate_at(40e3).saturation == pytest.approx(40e3)


def test_table_yield_stress_is_monotone_pchip():
    # MRF-132DG datasheet spot points (docs/data_sources.md §2c) plus a plateau
    h_pts = (18e3, 46e3, 80e3, 200e3, 300e3)
    tau_pts = (4.64e3, 13.77e3, 23.47e3, 41e3, 45e3)
    ys = YieldStress("table", table_h=h_pts, table_tau=tau_pts, scale=1.0)
    np.testing.assert_allclose(ys(np.array(h_pts)), tau_pts, rtol=1e-12)
    assert ys.table_h[0] == 0.0 and float(ys(0.0)) == 0.0  # (0, 0) put in front
    grid = np.linspace(0.0, 6e5, 4001)
    tau = ys(grid)
    assert np.all(np.diff(tau) >= 0.0)
    assert np.all(tau <= 45e3 + 1e-9)
    np.testing.assert_array_equal(ys(np.array([3e5, 4e5, 1e7])), 45e3)  # constant beyond the last point
    assert ys.saturation == 45e3
    np.testing.assert_allclose(ys(-grid), tau)
    half = YieldStress("table", table_h=h_pts, table_tau=tau_pts, scale=0.5)
    np.testing.assert_allclose(half(grid), 0.5 * tau)


def test_viscosity_models():
    assert float(Viscosity.newtonian(0.112)(1234.0)) == 0.112
    assert float(Viscosity.newtonian(0.112).stress(1000.0)) == pytest.approx(112.0)
    # Grobler (thesis eq. 2.6): a(pγ̇)^-k at γ̇ = 6000: (1.3e-4·6000)^-0.51 = 0.78^-0.51 = 1.135094
    assert float(GROBLER_VISCOSITY(6000.0)) == pytest.approx(1.135094, rel=1e-6)
    assert Viscosity("power_law") == GROBLER_VISCOSITY  # defaults a = 1, p = 1.3e-4, k = 0.51
    # thesis eq. 21: (1.1e-4·6000)^-0.3 = 0.66^-0.3 = 1.132757
    assert float(THESIS_VISCOSITY(6000.0)) == pytest.approx(1.132757, rel=1e-6)
    assert float(THESIS_VISCOSITY.stress(6000.0)) == pytest.approx(6000 * 1.132757, rel=1e-6)
    assert float(THESIS_VISCOSITY.stress(0.0)) == 0.0
    assert math.isinf(float(THESIS_VISCOSITY(0.0)))
    assert Viscosity.power_law(0.2, 1.0, 0.0).is_newtonian


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: YieldStress("carlson", phi=0.7), "phi"),
        (lambda: YieldStress("carlson", phi=0.0), "phi"),
        (lambda: YieldStress("carlson"), "phi"),
        (lambda: YieldStress("carlson", phi=0.3, carrier=-1.0), "carrier"),
        (lambda: YieldStress("carlson", phi=0.3, scale=0.0), "scale"),
        (lambda: YieldStress("bogus", phi=0.3), "kind"),
        (lambda: YieldStress("table", table_h=(0, 1e5), table_tau=(5e3, 4e3)), "table_tau"),
        (lambda: YieldStress("table", table_h=(0, 1e5, 1e5), table_tau=(0, 1, 2)), "table_h"),
        (lambda: YieldStress("table", table_h=(0, 1e5), table_tau=(0,)), "table_h"),
        (lambda: YieldStress("table", table_h=(-1, 1e5), table_tau=(0, 1)), "table_h"),
        (lambda: YieldStress("table", phi=0.3, table_h=(0, 1e5), table_tau=(0, 1)), "phi"),
        (lambda: MRF132.scaled_to_saturate_at(-4e4), "tau_sat"),
        (lambda: carlson_yield_stress(1e5, 0.65), "phi"),
        (lambda: Viscosity("newtonian"), "eta"),
        (lambda: Viscosity.newtonian(-0.1), "eta"),
        (lambda: Viscosity.power_law(1.0, 1e-4, 1.2), "k"),
        (lambda: Viscosity.power_law(1.0, -1e-4, 0.3), "p"),
        (lambda: Viscosity("thick"), "kind"),
        (lambda: Annulus(gap=0.0, mean_radius=0.02, length=0.05), "gap"),
        (lambda: Annulus(gap=1e-3, mean_radius=-0.02, length=0.05), "mean_radius"),
        (lambda: Annulus(gap=1e-3, mean_radius=0.02, length="x"), "length"),
        (lambda: GroblerConstants(q=-1.0), "q"),
        (lambda: pressure_drop("darcy", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA), "model"),
        (lambda: pressure_drop("bingham", -Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA), "q"),
        (lambda: pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, None), "viscosity"),
        (lambda: pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, THESIS_VISCOSITY), "viscosity"),
        (lambda: pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, c="phillips"), "c"),
        (lambda: pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, scale_C=2.0), "scale_C"),
        (lambda: pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, minor_k=1.0), "density"),
        (lambda: pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, minor_k=-1.0), "minor_k"),
        (lambda: pressure_drop("bingham", Q, ANNULUS, Z[::-1], H_ANY, UNIFORM_TAU, ETA), "z"),
        (lambda: pressure_drop("bingham", Q, ANNULUS, Z, H_ANY[:-1], UNIFORM_TAU, ETA), "h"),
        (lambda: pressure_drop("bingham", Q, ANNULUS, 2 * Z, H_ANY, UNIFORM_TAU, ETA), "z"),  # 80 mm > 50 mm
        (lambda: pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, weights=Z), "weights"),
        (lambda: bingham_gradient_exact(Q, -1.0, GAP, WIDTH, ETA), "tau_y"),
        (lambda: bingham_gradient_exact(Q, TAU, GAP, WIDTH, 0.0), "eta"),
        (lambda: field_saturation_flow("bingham", ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, fraction=1.5), "fraction"),
    ],
)
def test_value_errors_name_the_field(make, field):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        make()


# ---------------------------------------------------------------------------
# closed forms


def test_geometry_and_closed_forms():
    assert ANNULUS.width == pytest.approx(0.1, rel=1e-15)
    assert ANNULUS.hydraulic_diameter == 2e-3
    # 12ηQL/(g³w) = 12·0.1·1e-4·0.05 / (1e-9·0.1) = 6e-6 / 1e-10 = 6e4 Pa
    assert float(viscous_drop(Q, ANNULUS, ETA)) == pytest.approx(6.0e4, rel=1e-12)
    # γ̇ = 6Q/(wg²) = 6e-4 / (0.1·1e-6) = 6000 1/s
    assert float(wall_shear_rate(Q, ANNULUS)) == pytest.approx(6000.0, rel=1e-12)
    # minor loss: v = Q/(wg) = 1e-4/1e-4 = 1 m/s; K ρ v²/2 = 1.5·3050·1/2 = 2287.5 Pa
    assert float(minor_loss(Q, ANNULUS, 1.5, 3050.0)) == pytest.approx(2287.5, rel=1e-12)


def test_bingham_fixed_c_matches_hand_numbers():
    drop = pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, c=2.5)
    # viscous 6e4 Pa (above); field c·τy·span/g = 2.5·20e3·0.04/1e-3 = 2.0e6 Pa
    assert float(drop.viscous) == pytest.approx(6.0e4, rel=1e-12)
    assert float(drop.field) == pytest.approx(2.0e6, rel=1e-12)
    assert float(drop.total) == pytest.approx(2.06e6, rel=1e-12)


def test_bingham_yang_matches_hand_numbers():
    # 12Qη = 12·1e-4·0.1 = 1.2e-4; 0.4wg²τy = 0.4·0.1·1e-6·2e4 = 8e-4
    # c = 2.07 + 1.2e-4/(1.2e-4 + 8e-4) = 2.07 + 0.130434783 = 2.200434783
    c = 2.07 + 1.2e-4 / 9.2e-4
    assert float(yang_coefficient(Q, TAU, ANNULUS, ETA)) == pytest.approx(c, rel=1e-12)
    drop = pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA)  # c = "yang" by default
    # field = c·20e3·0.04/1e-3 = c·8e5 = 1.760348e6 Pa
    assert float(drop.field) == pytest.approx(c * 8e5, rel=1e-12)
    assert float(drop.field) == pytest.approx(1.760348e6, rel=1e-6)
    assert float(drop.total) == pytest.approx(6e4 + 1.760348e6, rel=1e-6)
    # c limits: 2.07 at rest, 3.07 with no yield stress
    assert float(yang_coefficient(0.0, TAU, ANNULUS, ETA)) == 2.07
    assert float(yang_coefficient(Q, 0.0, ANNULUS, ETA)) == pytest.approx(3.07)


def test_bingham_exact_matches_hand_numbers():
    # Gn = 12ηQ/(wg³) = 1.2e-4/(0.1·1e-9) = 1.2e6 Pa/m; G0 = 2τy/g = 4e7 Pa/m; a = Gn/G0 = 0.03.
    # δ = G0/G solves δ³ − (3 + 2a)δ + 2 = δ³ − 3.06δ + 2 = 0 on (0, 1]:
    delta = brentq(lambda d: d**3 - 3.06 * d + 2.0, 1e-6, 1.0, xtol=1e-15)
    g_expected = 4e7 / delta
    assert float(bingham_gradient_exact(Q, TAU, GAP, WIDTH, ETA)) == pytest.approx(g_expected, rel=1e-12)
    drop = pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, c="exact")
    # total = G·span + Gn·(L − span) = G·0.04 + 1.2e6·0.01
    assert float(drop.total) == pytest.approx(g_expected * 0.04 + 1.2e6 * 0.01, rel=1e-12)
    assert float(drop.viscous) == pytest.approx(6.0e4, rel=1e-12)


def test_exact_gradient_satisfies_the_flow_equation_and_broadcasts():
    q = np.array([[0.0], [1e-7], [1e-5], [3e-4], [1e-2]])
    tau = np.array([0.0, 1.0, 5e3, 4e4])
    g_exact = bingham_gradient_exact(q, tau, GAP, WIDTH, ETA)
    assert g_exact.shape == (5, 4)
    for i, qi in enumerate(q[:, 0]):
        for j, tj in enumerate(tau):
            gi = g_exact[i, j]
            if tj == 0.0:
                assert gi == pytest.approx(12 * ETA * qi / (WIDTH * GAP**3), rel=1e-14, abs=0.0)
                continue
            delta = 2 * tj / (GAP * gi)
            assert 0.0 < delta <= 1.0
            flow = WIDTH * GAP**3 * gi / (12 * ETA) * (1 - 1.5 * delta + 0.5 * delta**3)
            assert flow == pytest.approx(qi, rel=1e-9, abs=1e-18)


def test_exact_gradient_low_and_high_flow_limits():
    g0 = 2 * TAU / GAP
    assert float(bingham_gradient_exact(0.0, TAU, GAP, WIDTH, ETA)) == pytest.approx(g0, rel=1e-15)
    # near rest G/G0 − 1 → sqrt(2a/3): with a = 1e-10 that is 8.165e-6, resolved to 1e-4 of itself
    a = 1e-10
    q = a * g0 * WIDTH * GAP**3 / (12 * ETA)
    excess = float(bingham_gradient_exact(q, TAU, GAP, WIDTH, ETA)) / g0 - 1.0
    assert excess == pytest.approx(math.sqrt(2 * a / 3), rel=1e-4)
    for qq in (1e-9, 1e-12, 1e-15):
        assert float(bingham_gradient_exact(qq, TAU, GAP, WIDTH, ETA)) / g0 == pytest.approx(1.0, abs=1e-3)
    # high flow: G − Gn → 3τy/g (c → 3)
    q = 1e6 * g0 * WIDTH * GAP**3 / (12 * ETA)
    g_newton = 12 * ETA * q / (WIDTH * GAP**3)
    c_high = (float(bingham_gradient_exact(q, TAU, GAP, WIDTH, ETA)) - g_newton) * GAP / TAU
    assert c_high == pytest.approx(3.0, abs=2e-3)


@pytest.mark.parametrize(("R", "c_exact"), list(zip(C_TABLE_R, C_TABLE_EXACT, strict=True)))
def test_exact_solution_reproduces_c_table(R, c_exact):
    assert _exact_c(R) == pytest.approx(c_exact, abs=0.002)


@pytest.mark.parametrize(("R", "c_yang", "error"), list(zip(C_TABLE_R, C_TABLE_YANG, C_TABLE_ERROR, strict=True)))
def test_yang_formula_within_data_error_row(R, c_yang, error):
    q = TAU * WIDTH * GAP**2 / (12 * ETA * R)
    c = float(yang_coefficient(q, TAU, ANNULUS, ETA))
    assert c == pytest.approx(c_yang, abs=0.001)
    # ΔP ∝ 1/R + c (in units of τy L/g): relative error of Yang's ΔP against the exact one
    rel = (1 / R + c) / (1 / R + _exact_c(R)) - 1
    assert abs(rel) <= 0.022
    assert rel == pytest.approx(error, abs=0.0006)  # the row is rounded to 0.1 %


# ---------------------------------------------------------------------------
# models


@pytest.mark.parametrize("c", ["yang", "exact", 2.5, None])
def test_field_off_bingham_is_newtonian(c):
    q = np.array([0.0, 1e-6, 1e-4, 2e-3])
    drop = pressure_drop("bingham", q, ANNULUS, Z, np.zeros(Z.size), MRF132, ETA, c=c)
    expected = 12 * ETA * q * ANNULUS.length / (GAP**3 * ANNULUS.width)
    np.testing.assert_array_equal(drop.field, 0.0)
    np.testing.assert_allclose(drop.viscous, expected, rtol=1e-15)
    np.testing.assert_allclose(drop.total, expected, rtol=1e-15)


def test_field_off_with_newtonian_viscosity_every_model_is_phillips():
    q = np.array([1e-6, 1e-4, 2e-3])
    expected = 12 * ETA * q * ANNULUS.length / (GAP**3 * ANNULUS.width)
    for model in ("grobler", "shear_thinning"):
        drop = pressure_drop(model, q, ANNULUS, Z, np.zeros(Z.size), MRF132, Viscosity.newtonian(ETA))
        np.testing.assert_allclose(drop.viscous, expected, rtol=1e-12)
        np.testing.assert_array_equal(drop.field, 0.0)


def test_models_with_their_own_law_ignore_a_plastic_viscosity():
    for model in ("grobler", "shear_thinning"):
        own = pressure_drop(model, Q, ANNULUS, Z, H_ANY, UNIFORM_TAU)
        plastic = pressure_drop(model, Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, 0.112)
        assert float(plastic.total) == float(own.total)


def test_grobler_matches_hand_numbers():
    drop = pressure_drop("grobler", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU)
    # γ̇ = 6000 1/s; η = 1·(1.3e-4·6000)^-0.51 = 0.78^-0.51 = exp(0.51·0.2484614) = exp(0.1267153) = 1.1350938 Pa·s
    eta = 0.78**-0.51
    assert eta == pytest.approx(1.1350938, rel=1e-7)
    # viscous = 12ηQL/(g³w) = η·12·1e-4·0.05/(1e-9·0.1) = η·6e5 = 681056.3 Pa
    assert float(drop.viscous) == pytest.approx(eta * 6e5, rel=1e-12)
    assert float(drop.viscous) == pytest.approx(681056.3, rel=1e-6)
    # field = c·τy·span/g·½(2 − e^(−qγ̇)) = 2·20e3·0.04/1e-3·½(2 − e^-6) = 1.6e6·0.99876062 = 1.598017e6 Pa
    factor = 0.5 * (2 - math.exp(-6.0))
    assert float(drop.field) == pytest.approx(1.6e6 * factor, rel=1e-12)
    assert float(drop.field) == pytest.approx(1.598017e6, rel=1e-6)
    # at rest the factor is ½: c/(2g)·∫τy = 2/(2·1e-3)·20e3·0.04 = 8e5 Pa
    assert blocking_pressure("grobler", ANNULUS, Z, H_ANY, UNIFORM_TAU) == pytest.approx(8e5, rel=1e-12)
    assert GroblerConstants(a=1.0, p=1.3e-4, k=0.51, q=1e-3, c=2.0) == GROBLER
    assert GROBLER.viscosity == GROBLER_VISCOSITY


def test_shear_thinning_matches_hand_numbers():
    drop = pressure_drop("shear_thinning", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU)
    # γ̇ = 6000; η = (1.1e-4·6000)^-0.3 = 0.66^-0.3 = 1.1327571 Pa·s; τη = ηγ̇ = 6796.54 Pa
    tau_eta = 6000 * 0.66**-0.3
    assert tau_eta == pytest.approx(6796.54, rel=1e-6)
    # viscous = C·4·L·τη/D = 1·4·0.05·6796.54/2e-3 = 100·6796.54 = 679654 Pa
    assert float(drop.viscous) == pytest.approx(100 * tau_eta, rel=1e-12)
    # field = c·τy·span/g = 0.7·20e3·0.04/1e-3 = 5.6e5 Pa, independent of Q
    assert float(drop.field) == pytest.approx(5.6e5, rel=1e-12)
    half = pressure_drop("shear_thinning", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, scale_C=0.5)
    assert float(half.viscous) == pytest.approx(50 * tau_eta, rel=1e-12)
    assert float(half.field) == float(drop.field)


def test_minor_losses_add_to_viscous():
    base = pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA)
    with_k = pressure_drop("bingham", Q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, minor_k=1.5, density=3050.0)
    assert float(with_k.viscous - base.viscous) == pytest.approx(2287.5, rel=1e-12)
    assert float(with_k.field) == float(base.field)


def test_zero_flow_is_the_static_yield_pressure():
    integral = TAU * SPAN  # ∫τy dz = 800 Pa·m
    cases = {
        ("bingham", 2.5): 2.5 / GAP * integral,
        ("bingham", "yang"): 2.07 / GAP * integral,
        ("bingham", "exact"): 2.0 / GAP * integral,
        ("shear_thinning", None): 0.7 / GAP * integral,
        ("grobler", None): 1.0 / GAP * integral,
    }
    for (model, c), expected in cases.items():
        eta = ETA if model == "bingham" else None
        drop = pressure_drop(model, 0.0, ANNULUS, Z, H_ANY, UNIFORM_TAU, eta, c=c)
        assert float(drop.viscous) == 0.0
        assert float(drop.field) == pytest.approx(expected, rel=1e-12)
        assert blocking_pressure(model, ANNULUS, Z, H_ANY, UNIFORM_TAU, eta, c=c) == pytest.approx(expected)


@pytest.mark.parametrize("c", ["yang", "exact", 2.3])
def test_uniform_profile_equals_uniform_formula(c):
    h0 = 1.5e5
    z = np.array([0.0, 0.001, 0.0035, 0.01, 0.02, 0.021, 0.04])  # uneven spacing, 40 mm
    tau0 = float(MRF132(h0))
    q = np.array([0.0, 3e-5, 1e-4, 1e-3])
    drop = pressure_drop("bingham", q, ANNULUS, z, np.full(z.size, h0), MRF132, ETA, c=c)
    if c == "yang":
        expected = yang_coefficient(q, tau0, ANNULUS, ETA) * tau0 * SPAN / GAP
    elif c == "exact":
        g_newton = 12 * ETA * q / (WIDTH * GAP**3)
        expected = (bingham_gradient_exact(q, tau0, GAP, WIDTH, ETA) - g_newton) * SPAN
    else:
        expected = c * tau0 * SPAN / GAP
    np.testing.assert_allclose(drop.field, expected, rtol=1e-12)
    # midpoint weights over the full 50 mm: 5 cells of 10 mm
    zc = np.linspace(0.005, 0.045, 5)
    mid = pressure_drop("bingham", q, ANNULUS, zc, np.full(5, h0), MRF132, ETA, c=c, weights=np.full(5, 0.01))
    np.testing.assert_allclose(mid.field, expected * 0.05 / SPAN, rtol=1e-12)


def test_local_c_is_integrated_with_the_sample_weights():
    # three samples at z = 0, 10, 40 mm: trapezoid weights 5, 20, 15 mm
    z = np.array([0.0, 0.01, 0.04])
    h = np.array([1e5, 3e5, 5e4])
    w = np.array([0.005, 0.020, 0.015])
    tau = MRF132(h)
    q = 1e-4
    yang = pressure_drop("bingham", q, ANNULUS, z, h, MRF132, ETA, c="yang")
    c_local = 2.07 + 12 * q * ETA / (12 * q * ETA + 0.4 * WIDTH * GAP**2 * tau)
    assert float(yang.field) == pytest.approx(float(np.sum(w * c_local * tau)) / GAP, rel=1e-12)
    exact = pressure_drop("bingham", q, ANNULUS, z, h, MRF132, ETA, c="exact")
    g_local = np.array([float(bingham_gradient_exact(q, t, GAP, WIDTH, ETA)) for t in tau])
    g_newton = 12 * ETA * q / (WIDTH * GAP**3)
    assert float(exact.total) == pytest.approx(float(np.sum(w * g_local)) + g_newton * 0.01, rel=1e-12)
    # midpoint weights given explicitly replace the trapezoid rule
    mid = pressure_drop("bingham", q, ANNULUS, z, h, MRF132, ETA, c=2.0, weights=[0.01, 0.02, 0.01])
    assert float(mid.field) == pytest.approx(2.0 / GAP * float(np.dot([0.01, 0.02, 0.01], tau)), rel=1e-12)


def test_trapezoid_weights():
    np.testing.assert_allclose(trapezoid_weights([0.0, 1.0, 3.0]), [0.5, 1.5, 1.0])
    zz = np.linspace(0.0, 0.04, 81)
    assert yield_integral(zz, 1e5 * np.ones(81), MRF132) == pytest.approx(float(MRF132(1e5)) * 0.04, rel=1e-12)


def test_dip_gives_less_than_its_mean_field():
    z = np.linspace(-0.025, 0.025, 501)
    h = np.where(np.abs(z) < 0.009, 2e4, 3e5)  # poles at 300 kA/m, a dip to 20 kA/m beside the spacer
    uniform = np.full(z.size, float(np.dot(trapezoid_weights(z), h)) / 0.05)
    for c in ("yang", "exact", 2.5):
        dip = pressure_drop("bingham", [0.0, 1e-4], ANNULUS, z, h, MRF132, ETA, c=c)
        mean = pressure_drop("bingham", [0.0, 1e-4], ANNULUS, z, uniform, MRF132, ETA, c=c)
        assert np.all(dip.field < 0.9 * mean.field)  # τy is concave in H: Jensen
        np.testing.assert_array_equal(dip.viscous, mean.viscous)


def test_realistic_profile_difference():
    """Dual-coil 0.51 mm valve at both coils' full current (committed lookup table).

    The poles reach ≈ 420 kA/m, the 18 mm beside the spacer only 3–20 kA/m (mean |H| 275 kA/m).
    The mean |H| nearly saturates τy, so one mean H overstates the field pressure by 40 %
    (the integral is 28.5 % below it, with the thesis' 40 kPa curve).
    """
    from mrvalve.tables.store import load_table

    table = load_table(REPO / "results" / "dual_coil_051")
    z, h = table.profile("gap", [table.axes[0][-1], table.axes[1][-1]])
    weights = trapezoid_weights(z)  # the samples crowd toward the pole edges; they span the 50 mm gap
    assert weights.sum() == pytest.approx(0.05, rel=1e-3)
    annulus = Annulus(gap=0.51e-3, mean_radius=27.265e-3, length=0.05)
    fluid = MRF132.scaled_to_saturate_at(40e3)
    h_mean = float(np.dot(weights, h)) / float(weights.sum())
    assert h_mean == pytest.approx(275e3, rel=0.05)
    profiled = blocking_pressure("bingham", annulus, z, h, fluid, 0.112, c=2.0, weights=weights)
    uniform = blocking_pressure("bingham", annulus, z, np.full(z.size, h_mean), fluid, 0.112, c=2.0, weights=weights)
    ratio = profiled / uniform - 1.0
    assert -0.33 < ratio < -0.24
    # blocking pressure 2/g·∫τy: ≈ 2/0.51e-3·26.9e3·0.05 = 52.7 bar with the profile (73.8 bar with mean H)
    assert profiled / 1e5 == pytest.approx(52.7, rel=0.05)


def test_field_part_grows_with_flow_and_reaches_its_limit():
    q = np.geomspace(1e-7, 10.0, 60)
    for c in ("yang", "exact"):
        drop = pressure_drop("bingham", q, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, c=c)
        assert np.all(np.diff(drop.field) > 0.0)
        limit = field_limit("bingham", ANNULUS, Z, H_ANY, UNIFORM_TAU, c=c)
        assert float(drop.field[-1]) == pytest.approx(limit, rel=2e-3)


def test_field_saturation_flow():
    # Grobler: ½(2 − e^(−qγ̇)) = 0.95 at γ̇ = ln 10/q = 2302.585 1/s; Q = γ̇wg²/6 = 3.83764e-5 m³/s
    q_sat = field_saturation_flow("grobler", ANNULUS, Z, H_ANY, UNIFORM_TAU)
    assert q_sat == pytest.approx(math.log(10) / 1e-3 * WIDTH * GAP**2 / 6, rel=1e-8)
    assert q_sat == pytest.approx(3.83764e-5, rel=1e-5)
    # Yang: c = 0.95·3.07 = 2.9165, so 1/(1 + 0.4R) = 0.8465, R = (1/0.8465 − 1)/0.4 = 0.453337
    r_sat = (1 / (0.95 * 3.07 - 2.07) - 1) / 0.4
    q_yang = field_saturation_flow("bingham", ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA)
    assert q_yang == pytest.approx(TAU * WIDTH * GAP**2 / (12 * ETA * r_sat), rel=1e-8)
    # exact: the effective c reaches 0.95·3 = 2.85 there
    q_exact = field_saturation_flow("bingham", ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, c="exact")
    field = pressure_drop("bingham", q_exact, ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, c="exact").field
    assert float(field) == pytest.approx(2.85 * TAU * SPAN / GAP, rel=1e-8)
    assert _exact_c(TAU * WIDTH * GAP**2 / (12 * ETA * q_exact)) == pytest.approx(2.85, rel=1e-8)
    # constant field parts are saturated from the start
    assert field_saturation_flow("bingham", ANNULUS, Z, H_ANY, UNIFORM_TAU, ETA, c=2.5) == 0.0
    assert field_saturation_flow("shear_thinning", ANNULUS, Z, H_ANY, UNIFORM_TAU) == 0.0
    assert field_saturation_flow("bingham", ANNULUS, Z, np.zeros(Z.size), MRF132, ETA) == 0.0
