"""Effect families: each form of shear thinning, the field loss with flow and chain formation is an effect of
its family, writes config keys the evaluator reads, and is found when hidden in synthetic rig data.

The hidden-effect tests follow tests/reconcile/test_reconcile.py: data from `synthesise` with the form hidden
at a random plausible strength and 0.5 % noise, then `reconcile` on the baseline config. They require the
named effect to be of the hidden family, its form to be the hidden one or one the report calls
indistinguishable on these data, and the gap to shrink to the noise.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shipped

from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.evaluation.spec import eval_spec
from mrvalve.hydraulics.rheology import Viscosity
from mrvalve.reconcile.effects import EFFECTS, FAMILIES, base_of
from mrvalve.reconcile.fit import INDISTINGUISHABLE, reconcile_settings, run_reconcile
from mrvalve.reconcile.forward import Forward
from mrvalve.reconcile.synthetic import HIDDEN_EFFECT_CASES, PLAUSIBLE, campaign, case_design, draw_strength, synthesise

ORIGINAL = load_design(str(shipped.ORIGINAL))
NOISE = 0.005
AT_NOISE = 1.45  # final robust gap (σ): σ itself is estimated from the data, within about ±20 % on 11-point sweeps
FLUID_FAMILIES = ("shear_thinning", "flow_field_loss", "chain_formation")
NEW_FORMS = [e for family in FLUID_FAMILIES for e in FAMILIES[family][1:]]
ORIGINAL_IDS = ("shear_thinning", "minor_losses", "yield_stress_scale", "flow_field_loss", "core_saturation",
                "eddy_currents", "coil_heating", "source_resistance", "fluid_compressibility", "chain_formation",
                "friction_offset")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("family_tables")


def test_families_hold_their_forms_and_the_original_ids_stay():
    assert set(ORIGINAL_IDS) <= set(EFFECTS)
    assert FAMILIES["shear_thinning"] == ("shear_thinning", "shear_thinning_power_law", "shear_thinning_carreau",
                                          "shear_thinning_cross", "shear_thinning_thesis")
    assert FAMILIES["flow_field_loss"] == ("flow_field_loss", "flow_field_loss_exponent",
                                           "flow_field_loss_exponential")
    assert FAMILIES["chain_formation"] == ("chain_formation", "chain_formation_two_time")
    for effect_id in ORIGINAL_IDS:
        assert EFFECTS[effect_id].family_id == effect_id
    for family, ids in FAMILIES.items():
        forms = [EFFECTS[i].form for i in ids]
        assert all(EFFECTS[i].family_id == family for i in ids)
        assert len(ids) == 1 or (all(forms) and len(set(forms)) == len(forms)), family
        assert len({EFFECTS[i].observe is None for i in ids}) == 1, family  # all on the reading, or none
        assert len({EFFECTS[i].touches for i in ids}) == 1, family  # the forms change the same measurements


def test_every_form_has_bounds_around_its_plausible_strengths():
    for effect_id in NEW_FORMS:
        e = EFFECTS[effect_id]
        params = {p.name: p for p in e.parameters}
        assert set(params) == set(PLAUSIBLE[effect_id]), effect_id
        for name, (lo, hi) in PLAUSIBLE[effect_id].items():
            p = params[name]
            assert p.lower < lo < hi < p.upper and p.lower <= p.initial <= p.upper, (effect_id, name)
            assert not p.log or p.lower > 0
        assert "Q_c" in e.meaning or "γ̇" in e.meaning or "e^(" in e.meaning, effect_id  # it states the formula


def _configured(effect_id: str, values: dict, design=ORIGINAL):
    raw = EFFECTS[effect_id].configured(design.raw, values, base_of(design))
    return eval_spec(design_from_dict(raw))


def test_forms_write_config_keys_the_evaluator_reads():
    eta = eval_spec(ORIGINAL).fluid.viscosity
    laws = {
        "shear_thinning": ({"onset_per_s": 2e4, "index": 0.3}, Viscosity.thinning(eta, 2e4, 0.3)),
        "shear_thinning_power_law": ({"onset_per_s": 8e3, "index": 0.4}, Viscosity.plateau(eta, 8e3, 0.4)),
        "shear_thinning_carreau": ({"onset_per_s": 2e4, "index": 0.5}, Viscosity.carreau(eta, 2e4, 0.5)),
        "shear_thinning_cross": ({"onset_per_s": 2e4, "index": 0.8, "infinite_shear_ratio": 0.2},
                                 Viscosity.cross(eta, 2e4, 0.8, 0.2 * eta)),
        "shear_thinning_thesis": ({"scale": 0.09}, Viscosity.eq21(0.09)),
    }
    for effect_id, (values, law) in laws.items():
        assert _configured(effect_id, values).fluid.thinning == law, effect_id
    rational = _configured("flow_field_loss", {"Q_c_lps": 0.3}).hydraulics
    exponent = _configured("flow_field_loss_exponent", {"Q_c_lps": 0.3, "m": 2.0}).hydraulics
    exponential = _configured("flow_field_loss_exponential", {"Q_c_lps": 0.3}).hydraulics
    assert (rational.field_loss_form, rational.field_loss_exponent) == ("rational", 1.0)
    assert (exponent.field_loss_form, exponent.field_loss_exponent) == ("rational", 2.0)
    assert exponential.field_loss_form == "exponential"
    assert rational.field_loss_flow == exponent.field_loss_flow == exponential.field_loss_flow == pytest.approx(3e-4)
    fluid = _configured("chain_formation_two_time", {"tau_ms": 2.0, "slow_ratio": 15.0, "slow_fraction": 0.4}).fluid
    assert (fluid.chain_time, fluid.chain_slow_time, fluid.chain_slow_fraction) == (
        pytest.approx(2e-3), pytest.approx(30e-3), 0.4)


def test_the_shipped_configs_are_unchanged_by_the_new_keys():
    spec = eval_spec(ORIGINAL)
    assert spec.fluid.thinning is None and spec.fluid.chain_slow_fraction == 0.0
    assert spec.hydraulics.field_loss_form == "rational" and spec.hydraulics.field_loss_exponent == 1.0


def test_forms_of_a_family_agree_in_their_limits_on_the_model_predictions(cache):
    """Through the whole forward model: m = 1 is the rational loss; a = 0 is the first-order chain lag."""
    templates = campaign(ORIGINAL, ("dp_flow", "dp_step"))
    forward = Forward(ORIGINAL, templates, cache)

    base = base_of(ORIGINAL)

    def predict(effect_id, values):
        return forward.predict(EFFECTS[effect_id].configured(ORIGINAL.raw, values, base))

    rational, exponent = predict("flow_field_loss", {"Q_c_lps": 0.3}), predict(
        "flow_field_loss_exponent", {"Q_c_lps": 0.3, "m": 1.0})
    first, two = predict("chain_formation", {"tau_ms": 4.0}), predict(
        "chain_formation_two_time", {"tau_ms": 4.0, "slow_ratio": 10.0, "slow_fraction": 0.0})
    for k in range(len(templates)):
        assert np.allclose(exponent[k], rational[k], rtol=1e-12, atol=0)
        assert np.allclose(two[k], first[k], rtol=1e-12, atol=0)
    slow = predict("chain_formation_two_time", {"tau_ms": 4.0, "slow_ratio": 10.0, "slow_fraction": 0.4})
    step = next(k for k, m in enumerate(templates) if m.kind == "dp_step")
    assert np.all(slow[step][1:-1] <= first[step][1:-1] + 1e-6 * np.ptp(first[step]))  # a slow part: later
    assert slow[step][-1] == pytest.approx(first[step][-1], rel=1e-4)


# -- hidden forms ---------------------------------------------------------------------------------
def _run(effect_id: str, cache):
    which, kinds = HIDDEN_EFFECT_CASES[effect_id]
    design = case_design(which)
    rng = np.random.default_rng(sorted(HIDDEN_EFFECT_CASES).index(effect_id))
    hidden = {effect_id: draw_strength(effect_id, rng)}
    data = synthesise(design, campaign(design, kinds), hidden, NOISE, rng, cache)
    return hidden, run_reconcile(design, data, reconcile_settings(design), cache_dir=cache)


def _assert_form_found(effect_id: str, rec) -> None:
    """One effect named, of the hidden family, in the hidden form or one these data cannot tell from it.

    Indistinguishable: reported so (another family within INDISTINGUISHABLE, or a form of the named family
    whose fitted curve lies so close to the named form's that noise alone often prefers either:
    `Round.form_ties`), or within INDISTINGUISHABLE of the named form's ΔBIC once the hidden
    form's extra parameters are given back their penalty (≤ ln N each): the data fit both equally well and
    the BIC rightly prefers the simpler form.
    """
    assert len(rec.final.effects) == 1, rec.verdict
    named = rec.final.effects[0]
    assert EFFECTS[named].family_id == EFFECTS[effect_id].family_id, rec.verdict
    first = rec.rounds[0]
    scores = {c.id: c.delta_bic for c in first.candidates}
    extra = len(EFFECTS[effect_id].parameters) - len(EFFECTS[first.chosen].parameters)
    n = sum(d.gap.n for d in rec.final.datasets)
    close = scores[effect_id] >= scores[first.chosen] - INDISTINGUISHABLE - max(extra, 0) * math.log(n)
    assert effect_id in (first.chosen, *first.alternatives, *first.form_ties) or close, (rec.verdict, scores)
    assert rec.final.gap <= AT_NOISE, rec.verdict
    assert rec.final.gap < rec.baseline.gap


@pytest.mark.slow
@pytest.mark.campaign
@pytest.mark.parametrize("effect_id", NEW_FORMS)
def test_a_hidden_form_is_named_in_its_family(effect_id, cache):
    hidden, rec = _run(effect_id, cache)
    _assert_form_found(effect_id, rec)
    if rec.final.effects[0] == effect_id:
        for name, true in hidden[effect_id].items():
            lo, hi = rec.final.intervals[f"{effect_id}.{name}"]
            slack = max(hi - lo, 0.02 * abs(true))  # a 95 % interval, doubled, or 2 %
            assert lo - slack <= true <= hi + slack, (name, true, rec.final.values[f"{effect_id}.{name}"], (lo, hi))
