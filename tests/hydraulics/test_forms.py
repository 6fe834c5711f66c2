"""The alternative forms of the reconciliation corrections: each law against its closed form or limits, and
their config keys (errors name file:line)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import shipped
import yaml

from mrvalve.base.errors import ConfigError
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.evaluation.spec import eval_spec
from mrvalve.hydraulics.annulus import Annulus, field_loss_factor, pressure_drop, wall_shear_rate
from mrvalve.hydraulics.dynamics import chain_lag, first_order_lag, pressure_build_up
from mrvalve.hydraulics.rheology import THESIS_VISCOSITY, Viscosity, YieldStress

ANNULUS = Annulus(gap=0.9e-3, mean_radius=15.45e-3, length=50e-3)
Z = np.linspace(0.0, 20e-3, 41)
H = np.full_like(Z, 150e3)
TAU = YieldStress(kind="carlson", phi=0.32)
Q = np.linspace(0.0, 0.5e-3, 11)
ETA0 = 0.112
RATES = np.geomspace(1e-2, 1e9, 23)


# -- shear thinning ---------------------------------------------------------------------------
def test_carreau_is_newtonian_far_below_onset_and_a_power_law_far_above():
    law = Viscosity.carreau(ETA0, onset=1e4, k=0.4)
    assert law(1.0) == pytest.approx(ETA0, rel=1e-8)  # (1 + 1e-8)^−0.2
    high = np.array([1e8, 1e9])
    assert np.allclose(law(high), ETA0 * (high / 1e4) ** -0.4, rtol=1e-7)  # relative error ≈ 0.2·(γ̇c/γ̇)²
    assert law(1e4) == pytest.approx(ETA0 * 2**-0.2, rel=1e-14)


def test_plateau_power_law_is_eta0_below_onset_and_the_pure_power_law_above():
    law = Viscosity.plateau(ETA0, onset=5e3, k=0.3)
    low, high = RATES[RATES <= 5e3], RATES[RATES > 5e3]
    assert np.all(law(low) == ETA0)
    assert np.allclose(law(high), ETA0 * (high / 5e3) ** -0.3, rtol=1e-14)
    stress = law.stress(RATES)  # continuous at the onset and increasing
    assert np.all(np.diff(stress) > 0)
    assert law.stress(5e3 * (1 + 1e-9)) == pytest.approx(law.stress(5e3), rel=1e-8)


def test_cross_limits_and_its_infinite_shear_viscosity():
    law = Viscosity.cross(ETA0, onset=1e4, k=0.7, eta_inf=0.01)
    assert law(1e-3) == pytest.approx(ETA0, rel=(1e-7) ** 0.7)  # η0 − (η0 − η∞)·x^m, x = 1e-7
    assert law(1e4) == pytest.approx(0.01 + 0.5 * (ETA0 - 0.01), rel=1e-14)
    assert law(1e12) == pytest.approx(0.01, rel=1e-4)  # (η0 − η∞)·1e-5.6 / η∞ ≈ 3e-5
    pure = Viscosity.cross(ETA0, onset=1e4, k=0.7)
    high = RATES[-3:]
    assert np.allclose(pure(high), ETA0 * (high / 1e4) ** -0.7, rtol=1.1 * (1e8 / 1e4) ** -0.7)  # → a power law
    assert np.all(np.diff(pure.stress(RATES)) > 0)
    with pytest.raises(ValueError, match="^eta_inf: "):
        Viscosity.cross(ETA0, 1e4, 0.7, eta_inf=0.2)
    with pytest.raises(ValueError, match="^eta_inf: "):
        Viscosity("carreau", eta=ETA0, onset=1e4, k=0.7, eta_inf=0.01)


def test_eq21_form_is_the_thesis_law_times_its_scale():
    law = Viscosity.eq21(0.1)
    assert np.allclose(law(RATES), 0.1 * THESIS_VISCOSITY(RATES), rtol=1e-14)
    assert float(law.stress(0.0)) == 0.0
    assert law.is_plastic_law and not THESIS_VISCOSITY.is_plastic_law


@pytest.mark.parametrize("law", [Viscosity.thinning(ETA0, 2e4, 0.3), Viscosity.plateau(ETA0, 5e3, 0.3),
                                 Viscosity.carreau(ETA0, 2e4, 0.5), Viscosity.cross(ETA0, 2e4, 0.8, 0.01),
                                 Viscosity.eq21(0.1)])
@pytest.mark.parametrize("c", ["yang", "exact"])
def test_bingham_with_each_thinning_law_has_the_closed_form_viscous_part(law, c):
    drop = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, law, c=c)
    rate = wall_shear_rate(Q, ANNULUS)
    assert np.allclose(drop.viscous, 2 * ANNULUS.length / ANNULUS.gap * law(np.maximum(rate, 1e-300)) * rate,
                       rtol=1e-12)
    assert np.all(np.isfinite(drop.total))
    still = pressure_drop("bingham", 0.0, ANNULUS, Z, H, TAU, ETA0, c=c)  # Q = 0: the static yield drop
    assert float(drop.total[0]) == pytest.approx(float(still.total), rel=1e-12)


def test_a_power_law_still_needs_its_own_model():
    with pytest.raises(ValueError, match="^viscosity: "):
        pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, THESIS_VISCOSITY)


# -- field loss with flow -------------------------------------------------------------------------
def test_rational_with_exponent_one_is_the_rational_form():
    base = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, ETA0)
    rational = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, ETA0, field_loss_flow=2e-4)
    assert np.allclose(rational.field, base.field / (1 + Q / 2e-4), rtol=1e-14)
    one = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, ETA0, field_loss_flow=2e-4, field_loss_exponent=1.0)
    assert np.array_equal(one.field, rational.field)
    squared = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, ETA0, field_loss_flow=2e-4, field_loss_exponent=2.0)
    assert np.allclose(squared.field, base.field / (1 + (Q / 2e-4) ** 2), rtol=1e-14)
    assert squared.field[4] == pytest.approx(0.5 * base.field[4], rel=1e-12)  # Q = Q_c halves it for any m


def test_exponential_loss_matches_the_rational_to_first_order_at_small_flow():
    q = np.array([1e-9, 1e-8, 1e-7]) * 2e-4 / 1e-7  # Q/Q_c = 1e-5, 1e-4, 1e-3
    exp_f, rat_f = field_loss_factor(q, 2e-4, "exponential"), field_loss_factor(q, 2e-4)
    x = q / 2e-4
    assert np.allclose(exp_f, 1 - x, rtol=0, atol=0.6 * x**2)  # both 1 − x + O(x²)
    assert np.allclose(rat_f, 1 - x, rtol=0, atol=1.01 * x**2)
    assert np.all(np.abs(exp_f - rat_f) <= 0.51 * x**2)  # x²/2 apart
    drop = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, ETA0, field_loss_flow=2e-4, field_loss_form="exponential")
    base = pressure_drop("bingham", Q, ANNULUS, Z, H, TAU, ETA0)
    assert np.allclose(drop.field, base.field * np.exp(-Q / 2e-4), rtol=1e-14)


@pytest.mark.parametrize("args, field", [
    ((1e-4, "power"), "field_loss_form"),
    ((1e-4, "exponential", 2.0), "field_loss_exponent"),
    ((1e-4, "rational", 0.0), "field_loss_exponent"),
    ((0.0,), "field_loss_flow"),
])
def test_bad_field_loss_arguments_name_the_field(args, field):
    with pytest.raises(ValueError, match=f"^{field}: "):
        field_loss_factor(Q, *args)


# -- chain formation ------------------------------------------------------------------------------
T = np.concatenate([[0.0], np.geomspace(1e-6, 0.5, 500)])


def test_two_time_chain_with_no_slow_part_is_the_first_order_lag():
    u = np.where(T > 0, 1.0, 0.0)
    assert np.array_equal(chain_lag(T, u, 3e-3, 40e-3, 0.0), first_order_lag(T, u, 3e-3))
    assert np.array_equal(pressure_build_up(T, u, 0.0, 3e-3), pressure_build_up(T, u, 0.0, 3e-3, 0.0, 40e-3, 0.0))


def test_two_time_chain_step_response_in_closed_form():
    tau1, tau2, a = 2e-3, 30e-3, 0.35
    ramp_end = T[1]  # the input rises over the first interval: a ramp of length T[1], then a step
    u = np.minimum(T / ramp_end, 1.0)
    y = chain_lag(T, u, tau1, tau2, a)

    def lagged_ramp(tau):  # first-order lag of the unit ramp-step, exactly
        after = ramp_end < T
        rise = (T - tau * (1 - np.exp(-T / tau))) / ramp_end
        top = (ramp_end - tau * (1 - np.exp(-ramp_end / tau))) / ramp_end
        return np.where(after, 1 - (1 - top) * np.exp(-(T - ramp_end) / tau), rise)

    assert np.allclose(y, (1 - a) * lagged_ramp(tau1) + a * lagged_ramp(tau2), rtol=1e-9, atol=1e-12)
    late = T > 1e-3  # the ramp delays the response by T[1]/2: the step's closed form within T[1]/(2τ1)
    step = 1 - (1 - a) * np.exp(-T / tau1) - a * np.exp(-T / tau2)
    assert np.allclose(y[late], step[late], rtol=0, atol=0.5 * ramp_end / tau1)


def test_two_time_chain_ramp_is_exact():
    y = chain_lag(T, T, 2e-3, 30e-3, 0.4)
    lag = [T - tau * (1 - np.exp(-T / tau)) for tau in (2e-3, 30e-3)]
    assert np.allclose(y, 0.6 * lag[0] + 0.4 * lag[1], rtol=1e-9, atol=1e-15)
    with pytest.raises(ValueError, match="^slow_fraction: "):
        chain_lag(T, T, 2e-3, 30e-3, 1.5)


# -- config keys --------------------------------------------------------------------------------
RAW = yaml.safe_load(shipped.ORIGINAL.read_text())


def _with(**sections) -> dict:
    raw = copy.deepcopy(RAW)
    for key, value in sections.items():
        raw.setdefault(key, {}).update(value)
    return raw


def test_form_keys_reach_the_evaluator():
    eta = eval_spec(design_from_dict(RAW)).fluid.viscosity
    cases = {
        "rational": ({"onset_per_s": 2e4, "index": 0.3}, Viscosity.thinning(eta, 2e4, 0.3)),
        "power_law": ({"onset_per_s": 2e4, "index": 0.3}, Viscosity.plateau(eta, 2e4, 0.3)),
        "carreau": ({"onset_per_s": 2e4, "index": 0.5}, Viscosity.carreau(eta, 2e4, 0.5)),
        "cross": ({"onset_per_s": 2e4, "index": 0.8, "infinite_shear_ratio": 0.1},
                  Viscosity.cross(eta, 2e4, 0.8, 0.1 * eta)),
        "thesis": ({"scale": 0.09}, Viscosity.eq21(0.09)),
    }
    for form, (keys, law) in cases.items():
        spec = eval_spec(design_from_dict(_with(fluid={"shear_thinning": {"form": form, **keys}})))
        assert spec.fluid.thinning == law, form
    spec = eval_spec(design_from_dict(_with(
        hydraulics={"field_loss_flow_lps": 0.3, "field_loss_form": "rational", "field_loss_exponent": 2.0},
        fluid={"chain_time_ms": 2, "chain_slow_time_ms": 30, "chain_slow_fraction": 0.4})))
    assert (spec.hydraulics.field_loss_flow, spec.hydraulics.field_loss_form,
            spec.hydraulics.field_loss_exponent) == (pytest.approx(0.3e-3), "rational", 2.0)
    assert (spec.fluid.chain_time, spec.fluid.chain_slow_time, spec.fluid.chain_slow_fraction) == (
        pytest.approx(2e-3), pytest.approx(30e-3), 0.4)
    off = eval_spec(design_from_dict(RAW))  # all off by default
    assert (off.hydraulics.field_loss_form, off.hydraulics.field_loss_exponent) == ("rational", 1.0)
    assert (off.fluid.chain_slow_time, off.fluid.chain_slow_fraction, off.fluid.thinning) == (0.0, 0.0, None)


@pytest.mark.parametrize("sections, key, text", [
    ({"fluid": {"shear_thinning": {"form": "sisko", "onset_per_s": 1e4, "index": 0.3}}},
     "fluid.shear_thinning.form", "must be one of"),
    ({"fluid": {"shear_thinning": {"form": "carreau", "onset_per_s": 1e4, "index": 1.3}}},
     "fluid.shear_thinning.index", "below 1"),
    ({"fluid": {"shear_thinning": {"form": "cross", "onset_per_s": 1e4, "index": 0.8, "infinite_shear_ratio": 1.2}}},
     "fluid.shear_thinning.infinite_shear_ratio", "below 1"),
    ({"fluid": {"shear_thinning": {"form": "carreau", "onset_per_s": 1e4, "index": 0.3,
                                   "infinite_shear_ratio": 0.1}}},
     "fluid.shear_thinning.infinite_shear_ratio", "unknown"),
    ({"fluid": {"shear_thinning": {"form": "thesis", "scale": -0.1}}}, "fluid.shear_thinning.scale", ""),
    ({"fluid": {"shear_thinning": {"form": "thesis", "index": 0.3}}}, "fluid.shear_thinning.index", "unknown"),
    ({"hydraulics": {"field_loss_flow_lps": 0.3, "field_loss_form": "linear"}}, "hydraulics.field_loss_form",
     "must be one of"),
    ({"hydraulics": {"field_loss_flow_lps": 0.3, "field_loss_exponent": 0}}, "hydraulics.field_loss_exponent", ""),
    ({"hydraulics": {"field_loss_flow_lps": 0.3, "field_loss_form": "exponential", "field_loss_exponent": 2}},
     "hydraulics.field_loss_exponent", "rational"),
    ({"fluid": {"chain_time_ms": 2, "chain_slow_time_ms": 30, "chain_slow_fraction": 1.5}},
     "fluid.chain_slow_fraction", "[0, 1]"),
    ({"fluid": {"chain_time_ms": 2, "chain_slow_fraction": 0.3}}, "fluid.chain_slow_time_ms", "positive"),
    ({"fluid": {"chain_slow_time_ms": 30, "chain_slow_fraction": 0.3}}, "fluid.chain_time_ms", "fast lag"),
])
def test_bad_form_keys_name_the_file_and_line(tmp_path, sections, key, text):
    path = tmp_path / "valve.yaml"
    text_yaml = yaml.safe_dump(_with(**sections), sort_keys=False, allow_unicode=True)
    path.write_text(text_yaml)
    with pytest.raises(ConfigError) as err:
        eval_spec(load_design(str(path)))
    assert err.value.key == key
    assert text in str(err.value)
    leaf = key.rsplit(".", 1)[-1]
    section = key.split(".")[0]
    lines = text_yaml.splitlines()
    start = lines.index(f"{section}:")
    end = next((k for k in range(start + 1, len(lines)) if not lines[k].startswith(" ")), len(lines))
    # the key's own line, or its section's when the key is missing
    line = next((k for k in range(start, end) if lines[k].strip().startswith(f"{leaf}:")), start) + 1
    assert err.value.where == f"{path}:{line}"
