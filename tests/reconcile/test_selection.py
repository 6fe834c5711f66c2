"""Model selection beyond one effect at a time (reconcile/selection.py), on a stand-in fitter whose BIC per model
is given: backward elimination, forms chosen again, other explanations the data cannot tell apart, and the linear
pre-screen of pairs. The whole path on real data is in test_outcomes.py (two effects named together) and in the
pair batch of benchmarks/bench_reconcile.py."""

from __future__ import annotations

import numpy as np

from mrvalve.reconcile.results import Candidate, DatasetFit, ModelFit, Round
from mrvalve.reconcile.selection import _changes, _reached, equivalents, pruned, reformed

SIGNIFICANCE = 10.0


class StandIn:
    """A fitter whose fitted models have the BIC of `bic[frozenset(effects)]` (missing: 1000)."""

    def __init__(self, bic: dict[frozenset, float], distance: dict[frozenset, float] | None = None):
        self.bic, self.distance, self.fitted = bic, distance or {}, []

    def over(self) -> bool:
        return False

    def expensive(self, effects) -> bool:
        return False

    def fit(self, effects, start=None, held=frozenset(), local=False) -> ModelFit:
        self.fitted.append(tuple(effects))
        return model(effects, self.bic.get(frozenset(effects), 1000.0))

    def separation(self, a: ModelFit, b: ModelFit) -> float:
        return self.distance[frozenset(b.effects)]


def model(effects, bic: float) -> ModelFit:
    return ModelFit(tuple(effects), {}, {}, {}, (), bic, len(effects))


def test_an_effect_the_others_made_unnecessary_is_dropped():
    fitter = StandIn({frozenset("ABC"): 100.0, frozenset("AB"): 105.0, frozenset("AC"): 130.0,
                      frozenset("BC"): 140.0, frozenset("A"): 150.0, frozenset("B"): 160.0})
    final, dropped = pruned(fitter, model("ABC", 100.0), SIGNIFICANCE)
    assert final.effects == ("A", "B")
    assert len(dropped) == 1 and dropped[0].startswith("C (given the others it lowers the BIC by 5.0")


def test_effects_each_needed_given_the_others_are_kept():
    fitter = StandIn({frozenset("AB"): 100.0, frozenset("A"): 130.0, frozenset("B"): 111.0})
    final, dropped = pruned(fitter, model("AB", 100.0), SIGNIFICANCE)
    assert final.effects == ("A", "B") and dropped == ()


def test_a_family_form_is_chosen_again_in_the_complete_model():
    named = ("yield_stress_scale", "shear_thinning_thesis", "friction_offset")
    better = ("yield_stress_scale", "shear_thinning", "friction_offset")
    fitter = StandIn({frozenset(named): 100.0, frozenset(better): 95.0})
    final, swaps = reformed(fitter, model(named, 100.0))
    assert final.effects == better and swaps == ("shear_thinning_thesis → shear_thinning",)
    tried = {e[1] for e in fitter.fitted}
    assert {"shear_thinning_power_law", "shear_thinning_carreau", "shear_thinning_cross"} <= tried


def test_a_worse_form_is_not_swapped_in():
    named = ("yield_stress_scale", "shear_thinning")
    final, swaps = reformed(StandIn({frozenset(named): 100.0}), model(named, 100.0))
    assert final.effects == named and swaps == ()


def candidate(effects, bic: float, partner: str = "") -> Candidate:
    return Candidate(effects[-2] if partner else effects[-1], model(effects, bic), 200.0 - bic, partner=partner)


def test_other_explanations_within_the_tie_separation_are_listed_and_nested_ones_are_not():
    final = model(("flow_field_loss",), 150.0)
    pair = ("shear_thinning_power_law", "minor_losses")
    nested = ("flow_field_loss", "minor_losses")
    singles = (candidate(("flow_field_loss",), 150.0), candidate(("yield_stress_scale",), 160.0))
    rounds = [Round(model((), 200.0), singles, "flow_field_loss", (),
                    pairs=(candidate(pair, 152.0, partner="minor_losses"),)),
              Round(final, (candidate(nested, 149.0),), None, ())]
    distance = {frozenset(pair): 2.0, frozenset(nested): 0.5, frozenset(("yield_stress_scale",)): 5.0,
                frozenset(("flow_field_loss",)): 0.0}
    assert equivalents(StandIn({}, distance), final, rounds, 2 * 1.96) == (pair,)


def test_the_pre_screen_sees_what_a_pair_explains_and_neither_alone_does():
    x = np.linspace(0.0, 1.0, 40)
    a, b = x**2, -x  # two changes that cancel in part
    residual = 0.6 * a + 0.4 * b  # needs both
    joint = _reached(np.column_stack([a, b]), residual)
    assert np.isclose(joint, float(np.sum(residual**2)), rtol=1e-6)
    assert max(_reached(a[:, None], residual), _reached(b[:, None], residual)) < 0.5 * joint
    assert _reached(np.zeros((40, 1)), residual) == 0.0


def test_the_pre_screen_does_not_let_near_parallel_changes_cancel_to_a_third_shape():
    """A yield-stress scale and a pressure-sensor gain change the on-state alike; unbounded least squares weighs
    them ±50 and 'explains' a residual of another shape that no fit of the two reaches."""
    x = np.linspace(0.0, 1.0, 40)
    a, b = x, 1.02 * x + 0.01 * x**2
    residual = 0.5 * (x**2 - x)  # the curvature of their difference, 10× their own size
    coef, *_ = np.linalg.lstsq(np.column_stack([a, b]), residual, rcond=None)
    unbounded = float(np.sum((np.column_stack([a, b]) @ coef) ** 2))
    assert unbounded > 0.5 * float(np.sum(residual**2))  # what the pre-screen of the last release saw
    assert _reached(np.column_stack([a, b]), residual) < 0.05 * unbounded


def test_the_pre_screen_weighs_points_as_the_fit_does():
    """The fit's Huber loss counts a large residual linearly: one outlier of 50 σ is worth 2·2.5·50 − 2.5², not 50²."""
    residual = np.zeros(30)
    residual[3] = 50.0
    spike = np.zeros(30)
    spike[3] = 50.0
    assert np.isclose(_reached(spike[:, None], residual), 2 * 2.5 * 50 - 2.5**2, rtol=1e-6)


class Offsetting(StandIn):
    """One measurement of 5 points whose prediction is the offset (bar) of a friction_offset model."""

    sigma = [1.0]

    def touched(self, effects):
        return [0]

    def predict(self, effects, values, which):
        return {0: np.full(5, values.get("friction_offset.dp0_bar", 0.0))}


def test_a_switched_off_offset_is_probed_off_the_middle_of_its_range():
    """The middle of an offset's ±20 bar range is zero, which changes nothing; the pre-screen also takes the
    changes at the quarters (a miss of the pair minor losses + offset before)."""
    current = ModelFit((), {}, {}, {}, (DatasetFit("dp.csv", "dp_flow", np.zeros(5), None, ()),), 100.0, 0)
    off = Candidate("friction_offset", model(("friction_offset",), 103.0), -3.0)  # not ranked
    change = _changes(Offsetting({}), current, off)
    assert change.shape == (5, 3)
    assert np.allclose(np.sort(change[0]), [-10.0, 0.0, 10.0])  # the middle and a quarter of the range either side
