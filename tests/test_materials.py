"""Tests of mrvalve.materials.library: B-H interpolation, reluctivity table, library, specs."""

import math
import pickle

import numpy as np
import pytest
from scipy.constants import mu_0
from scipy.integrate import trapezoid

from mrvalve.materials.library import (
    KINDS,
    MU0,
    Material,
    carlson_b_of_h,
    carlson_bh_points,
    load_library,
    material_from_spec,
)

LIBRARY = load_library()
NONLINEAR = [k for k, m in LIBRARY.items() if not m.is_linear]
STEELS = [k for k, m in LIBRARY.items() if m.kind == "steel"]

# docs/data_sources.md §2b, [CALC] table of Carlson's fits: H in kA/m, then B in T for phi 0.22/0.32/0.40
CARLSON_TABLE = [
    (0, 0.000, 0.000, 0.000),
    (20, 0.108, 0.152, 0.188),
    (40, 0.196, 0.273, 0.337),
    (60, 0.269, 0.371, 0.456),
    (80, 0.330, 0.451, 0.552),
    (100, 0.383, 0.519, 0.632),
    (150, 0.489, 0.647, 0.779),
    (200, 0.573, 0.743, 0.885),
    (250, 0.647, 0.823, 0.969),
    (300, 0.715, 0.894, 1.043),
    (400, 0.845, 1.026, 1.176),
    (500, 0.972, 1.153, 1.304),
    (700, 1.223, 1.405, 1.556),
    (1000, 1.600, 1.782, 1.933),
]

EXPECTED_IDS = {
    "steel_1010", "steel_1018", "steel_1020", "en3a", "en24", "steel_castings", "pure_iron",
    "armco", "en1a", "mrf_132dg", "mrf_122eg", "mrf_140cg", "mrhccs4_b", "aluminium",
    "copper", "stainless_304", "brass", "air",
}


def _table_top_h(m: Material) -> float:
    b2, _ = m.nu_table
    return float(m.h_of_b(math.sqrt(b2[-1])))


def test_mu0_is_codata():
    assert mu_0 == MU0
    assert abs(MU0 / (4e-7 * math.pi) - 1) < 1e-9


@pytest.mark.parametrize("key", NONLINEAR)
def test_curve_passes_through_every_point(key):
    m = LIBRARY[key]
    h, b = np.array(m.bh_points).T
    np.testing.assert_allclose(m.b_of_h(h), b, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("key", NONLINEAR)
def test_curve_monotone(key):
    m = LIBRARY[key]
    h_last = m.bh_points[-1][0]
    h = np.concatenate([np.linspace(0, h_last, 20001), np.geomspace(h_last, 100 * h_last, 500)[1:]])
    assert np.all(np.diff(m.b_of_h(h)) > 0)


@pytest.mark.parametrize("key", NONLINEAR)
def test_slope_mu0_beyond_last_point(key):
    m = LIBRARY[key]
    h_last, b_last = m.bh_points[-1]
    h1, h2 = 3 * h_last, 50 * h_last
    b1, b2 = m.b_of_h([h1, h2])
    assert (b2 - b1) / (h2 - h1) == pytest.approx(MU0, rel=1e-9)
    assert b2 == pytest.approx(b_last + MU0 * (h2 - h_last), rel=1e-12)
    # slope is continuous where the curve meets the extension
    eps = 1e-6 * h_last
    left = (m.b_of_h(h_last) - m.b_of_h(h_last - eps)) / eps
    assert left == pytest.approx(MU0, rel=1e-3)


@pytest.mark.parametrize("key", NONLINEAR)
def test_curve_is_odd(key):
    m = LIBRARY[key]
    h = np.array([10.0, 1e3, 1e5, 1e7])
    np.testing.assert_array_equal(m.b_of_h(-h), -m.b_of_h(h))
    b = np.array([0.1, 1.0, 2.5])
    np.testing.assert_array_equal(m.h_of_b(-b), -m.h_of_b(b))


@pytest.mark.parametrize("key", NONLINEAR)
def test_round_trip_over_table_range(key):
    m = LIBRARY[key]
    h1 = m.bh_points[1][0]
    h = np.geomspace(h1 / 1000, _table_top_h(m), 5000)
    back = m.h_of_b(m.b_of_h(h))
    assert np.max(np.abs(back / h - 1)) < 0.005


@pytest.mark.parametrize("key", NONLINEAR)
def test_h_of_b_increasing(key):
    m = LIBRARY[key]
    b = np.linspace(0, 20.0, 200001)
    assert np.all(np.diff(m.h_of_b(b)) > 0)


@pytest.mark.parametrize("key", NONLINEAR)
def test_energy_derivative_is_half_nu(key):
    m = LIBRARY[key]
    rng = np.random.default_rng(1)
    b2 = np.concatenate([rng.uniform(1e-4, 9.0, 300), [0.5, 2.0, 4.0, 6.25]])
    step = 1e-6 * b2
    fd = (m.energy_density(b2 + step) - m.energy_density(b2 - step)) / (2 * step)
    nu, _ = m.reluctivity(b2)
    np.testing.assert_allclose(fd, 0.5 * nu, rtol=1e-5)


@pytest.mark.parametrize("key", ["steel_1018", "pure_iron", "mrf_132dg"])
def test_energy_equals_integral_of_h_db(key):
    m = LIBRARY[key]
    for b in (0.3, 1.2, 1.9, 2.6):
        # independent route: W = B H - co-energy, co-energy = integral of the PCHIP B(H) dH
        h = float(m.h_of_b(b))
        x = np.linspace(0.0, h, 400001)
        w = b * h - trapezoid(m.b_of_h(x), x)
        assert float(m.energy_density(b * b)) == pytest.approx(w, rel=5e-5)


@pytest.mark.parametrize("key", NONLINEAR)
def test_dnu_db2_matches_finite_differences(key):
    m = LIBRARY[key]
    knots, _ = m.nu_table
    idx = np.linspace(0, len(knots) - 2, 200).astype(int)
    mid = 0.5 * (knots[idx] + knots[idx + 1])
    step = 0.1 * (knots[idx + 1] - knots[idx])
    nu_p, _ = m.reluctivity(mid + step)
    nu_m, _ = m.reluctivity(mid - step)
    _, dnu = m.reluctivity(mid)
    fd = (nu_p - nu_m) / (2 * step)
    np.testing.assert_allclose(fd, dnu, rtol=1e-5, atol=1e-6 * np.max(np.abs(dnu)))


def test_reluctivity_table_rules():
    m = LIBRARY["steel_1018"]
    knots, nu_knots = m.nu_table
    assert len(knots) > 2000
    assert knots[0] == 0.0
    # at a knot: value of the knot, slope of the right-hand segment
    k = 1200
    nu, dnu = m.reluctivity(knots[k])
    assert float(nu) == pytest.approx(nu_knots[k], rel=1e-14)
    right = (nu_knots[k + 1] - nu_knots[k]) / (knots[k + 1] - knots[k])
    assert float(dnu) == pytest.approx(right, rel=1e-9)
    # constant beyond the last knot
    nu, dnu = m.reluctivity([knots[-1] * 2, knots[-1] * 10])
    np.testing.assert_allclose(nu, nu_knots[-1])
    np.testing.assert_array_equal(dnu, 0.0)
    # nu(0) from the initial slope of the curve
    h1, b1 = m.bh_points[1]
    nu0, _ = m.reluctivity(0.0)
    assert 0.5 * h1 / b1 < float(nu0) < 2 * h1 / b1


def test_vectorised_shapes():
    m = LIBRARY["steel_1010"]
    b2 = np.linspace(0, 5, 12).reshape(3, 4)
    nu, dnu = m.reluctivity(b2)
    assert nu.shape == dnu.shape == m.energy_density(b2).shape == (3, 4)
    assert m.b_of_h(np.ones((2, 5))).shape == (2, 5)
    assert isinstance(m.mu_r_secant(1.0), np.ndarray)


def test_linear_material_exact():
    m = Material("lin", "steel", 1e6, "test", mu_r=1000.0)
    nu_expected = 1.0 / (MU0 * 1000.0)
    b2 = np.array([0.0, 0.25, 4.0])
    nu, dnu = m.reluctivity(b2)
    np.testing.assert_array_equal(nu, nu_expected)
    np.testing.assert_array_equal(dnu, 0.0)
    np.testing.assert_allclose(m.energy_density(b2), 0.5 * nu_expected * b2, rtol=1e-15)
    assert float(m.b_of_h(1000.0)) == pytest.approx(MU0 * 1000.0 * 1000.0, rel=1e-15)
    assert float(m.h_of_b(1.0)) == pytest.approx(nu_expected, rel=1e-15)
    np.testing.assert_allclose(m.mu_r_secant(b2), 1000.0, rtol=1e-14)
    np.testing.assert_allclose(m.mu_r_differential(b2), 1000.0, rtol=1e-14)
    assert m.is_linear and m.is_magnetic


def test_permeabilities_consistent():
    m = LIBRARY["steel_1018"]
    b = np.array([0.5, 1.5, 2.0])
    h = m.h_of_b(b)
    np.testing.assert_allclose(m.mu_r_secant(b), b / (MU0 * h), rtol=1e-12)
    db = 1e-5
    mu_d_fd = 2 * db / (m.h_of_b(b + db) - m.h_of_b(b - db)) / MU0
    np.testing.assert_allclose(m.mu_r_differential(b), mu_d_fd, rtol=2e-2)
    # smooth curve slope: matches the PCHIP derivative at the data points
    h_pts, b_pts = np.array(m.bh_points).T
    eps = 1e-4 * h_pts[2:-1]
    fd = (m.b_of_h(h_pts[2:-1] + eps) - m.b_of_h(h_pts[2:-1] - eps)) / (2 * eps) / MU0
    np.testing.assert_allclose(m.mu_r_differential(b_pts[2:-1]), fd, rtol=1e-3)
    # past the last point the slope is exactly mu0
    np.testing.assert_array_equal(m.mu_r_differential([2.5, 5.0, 30.0]), 1.0)


@pytest.mark.parametrize("col, key", [(1, "mrf_122eg"), (2, "mrf_132dg"), (3, "mrf_140cg")])
def test_carlson_reproduces_data_table(col, key):
    m = LIBRARY[key]
    phi = m.extra("phi")
    h = np.array([row[0] for row in CARLSON_TABLE]) * 1e3
    b_tab = np.array([row[col] for row in CARLSON_TABLE])
    np.testing.assert_allclose(m.b_of_h(h), b_tab, atol=0.002)
    np.testing.assert_allclose(carlson_b_of_h(h, phi), b_tab, atol=0.002)


def test_carlson_spline_matches_formula():
    m = LIBRARY["mrf_132dg"]
    h = np.linspace(0, 2e6, 50001)
    np.testing.assert_allclose(m.b_of_h(h), carlson_b_of_h(h, 0.32), atol=1e-5)


def test_carlson_near_mrf132dg_datasheet():
    m = LIBRARY["mrf_132dg"]
    for h_ka, b_sheet in ((46, 0.319), (80, 0.472)):
        assert abs(float(m.b_of_h(h_ka * 1e3)) / b_sheet - 1) < 0.15


@pytest.mark.parametrize("key, mu_i", [("mrf_122eg", 4.8), ("mrf_132dg", 6.8), ("mrf_140cg", 8.4)])
def test_fluid_initial_mu_r(key, mu_i):
    m = LIBRARY[key]
    phi = m.extra("phi")
    exact = 1 + 10.97 * 1.91 * phi**1.133
    assert float(m.mu_r_secant(0.0)) == pytest.approx(exact, rel=2e-3)
    assert float(m.mu_r_secant(0.0)) == pytest.approx(mu_i, abs=0.05)
    assert float(m.mu_r_differential(0.0)) == pytest.approx(exact, rel=2e-3)


def test_carlson_points_shape_and_validation():
    pts = carlson_bh_points(0.32)
    assert pts[0] == (0.0, 0.0)
    assert pts[-1][0] == pytest.approx(2e6)
    assert len(pts) > 100
    with pytest.raises(ValueError, match="carlson.phi"):
        carlson_bh_points(1.2)


def test_library_ids():
    assert set(LIBRARY) == EXPECTED_IDS


@pytest.mark.parametrize("key", sorted(EXPECTED_IDS))
def test_library_entry_complete(key):
    m = LIBRARY[key]
    assert m.name == key
    assert m.kind in KINDS
    assert isinstance(m.source, str) and len(m.source) > 20
    assert isinstance(m.conductivity, float) and m.conductivity >= 0.0
    nu0, _ = m.reluctivity(0.0)
    assert np.isfinite(nu0) and nu0 > 0
    assert float(m.mu_r_secant(0.0)) >= 1.0 - 1e-12


def test_library_values():
    lib = LIBRARY
    assert lib["en3a"].bh_points == lib["steel_1018"].bh_points
    assert lib["en24"].conductivity == pytest.approx(4.03e6)
    assert lib["steel_1018"].conductivity == pytest.approx(6.29e6)
    assert lib["copper"].conductivity == pytest.approx(58e6)
    assert lib["stainless_304"].conductivity == pytest.approx(1.39e6)
    assert lib["air"].conductivity == 0.0 and lib["air"].kind == "air"
    assert lib["mrf_132dg"].extra("phi") == 0.32
    assert lib["mrhccs4_b"].extra("phi") == 0.32
    assert lib["mrf_132dg"].extra("viscosity_pa_s") == pytest.approx(0.112)
    assert lib["mrf_132dg"].extra("carrier_constant") == 1.0
    assert "proxy" in lib["mrhccs4_b"].source.lower()
    assert all(lib[k].is_magnetic for k in STEELS)
    assert not lib["mrf_132dg"].is_magnetic
    # docs/data_sources.md §1a: secant mu_r at the first tabulated point of 1010 is 2119
    h1, b1 = lib["steel_1010"].bh_points[1]
    assert b1 / (MU0 * h1) == pytest.approx(2119, rel=1e-3)


def test_ingot_iron_initial_slope_floor():
    m = LIBRARY["armco"]
    h1, b1 = m.bh_points[1]
    # PCHIP's end formula gives slope 0 here; the floor is half the first secant slope
    assert float(m.mu_r_secant(0.0)) == pytest.approx(0.5 * b1 / h1 / MU0, rel=1e-9)


def test_spec_forms():
    bh = material_from_spec("a", {"bh": [[100, 0.5], [1000, 1.5], [1e5, 1.9]]})
    assert bh.kind == "steel" and bh.bh_points[0] == (0.0, 0.0) and len(bh.bh_points) == 4
    lin = material_from_spec("b", {"mu_r": 1.0, "conductivity": "1e6"})
    assert lin.kind == "nonmagnetic" and lin.conductivity == 1e6
    fluid = material_from_spec("c", {"carlson": {"phi": 0.25}})
    assert fluid.kind == "fluid" and fluid.extra("phi") == 0.25
    like = material_from_spec("d", {"like": "steel_1018", "conductivity": 5e6})
    assert like.bh_points == LIBRARY["steel_1018"].bh_points and like.conductivity == 5e6
    assert like.name == "d" and "steel_1018" in like.source
    relabel = material_from_spec("e", {"like": "mrf_132dg", "carlson": {"phi": 0.3}})
    assert relabel.extra("phi") == 0.3 and relabel.extra("viscosity_pa_s") == 0.112
    own = material_from_spec("f", {"like": "x"}, base={"x": lin})
    assert own.mu_r == 1.0


@pytest.mark.parametrize(
    "spec, key",
    [
        ({"bh": [[0, 0], [100, 0.5], [200, 0.4]]}, "bh[2]: B must increase"),
        ({"bh": [[100, 0.5], [100, 0.6]]}, "bh[1]: H must increase"),
        ({"bh": [[100, 0.5], [1e6, 0.6]]}, "bh[1]: slope"),
        ({"bh": [[0, 0.1], [100, 0.5]]}, "bh[0]"),
        ({"bh": [[100, 0.5], [200]]}, "bh[1]"),
        ({"bh": [[100, 0.5], [200, "x"]]}, "bh[1]"),
        ({"bh": [[0, 0]]}, "bh"),
        ({"bh": "steel"}, "bh"),
        ({"mu_r": -1}, "mu_r"),
        ({"mu_r": "abc"}, "mu_r"),
        ({"mu_r": True}, "mu_r"),
        ({"carlson": {"phi": 1.5}}, "carlson.phi"),
        ({"carlson": {"psi": 0.3}}, "carlson.psi"),
        ({"carlson": 0.3}, "carlson"),
        ({"like": "unobtainium"}, "like"),
        ({"mu_r": 1, "colour": "red"}, "colour"),
        ({"mu_r": 1, "kind": "plastic"}, "kind"),
        ({"mu_r": 1, "conductivity": -3}, "conductivity"),
        ({"mu_r": 1, "viscosity_pa_s": 0}, "viscosity_pa_s"),
        ({"mu_r": 1, "bh": [[1, 1]]}, "bh/mu_r"),
        ({"kind": "steel"}, "bh"),
    ],
)
def test_bad_specs_name_the_key(spec, key):
    with pytest.raises(ValueError) as err:
        material_from_spec("m", spec)
    assert str(err.value).startswith(key)


def test_direct_construction_validates():
    with pytest.raises(ValueError, match="exactly one"):
        Material("x", "steel", 0.0, "s")
    with pytest.raises(ValueError, match=r"bh\[2\]"):
        Material("x", "steel", 0.0, "s", bh_points=((0, 0), (10, 0.1), (5, 0.2)))


def test_frozen_hashable_picklable():
    m = LIBRARY["steel_1018"]
    with pytest.raises(AttributeError):
        m.conductivity = 1.0
    clone = pickle.loads(pickle.dumps(m))
    assert clone == m and hash(clone) == hash(m)
    np.testing.assert_array_equal(clone.reluctivity([1.0, 4.0])[0], m.reluctivity([1.0, 4.0])[0])
    assert "_table" not in repr(m)
