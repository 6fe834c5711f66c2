"""The reduced eddy-current model (evaluation/eddy_reduced.py) against the transient solver it is fitted to.

Tolerances: 63 % / 95 % times of the driven coil's current and of the gap field
within 2 % of the solver's voltage step (the measured errors are in each docstring);
on a linear valve the fit does not depend on the amplitude, so one fit serves
every supply and loop resistance to round-off.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import shipped
import yaml

from mrvalve.base.errors import ConfigError
from mrvalve.design.parser import design_from_dict
from mrvalve.evaluation import eddy_reduced as er
from mrvalve.evaluation.spec import eval_spec
from mrvalve.evaluation.transient import eddy_current_model

TIMES_RTOL = 0.02
REFERENCE_STEPS = 240  # the solver's steps: its own times within 0.3 % of 480 steps'
FLUID = {"yield_stress": {"model": "carlson", "phi": 0.32}}


def _linear_valve(voltage: float = 12.0, source_resistance: float = 0.0):
    """The one-coil template valve in a linear (μr = 1000), conducting (5 MS/m) steel on a 3 mm grid."""
    raw = {
        "name": "linear",
        "materials": {"lin_steel": {"mu_r": 1000, "kind": "steel", "conductivity": 5e6},
                      "lin_fluid": {"mu_r": 5, "kind": "fluid", "viscosity_pa_s": 0.1}},
        "geometry": {
            "template": "annular_housing_coil",
            "core_radius": 20, "gap": 0.6, "pole_length": 14, "spacer_length": 16,
            "window_depth": 7, "housing_thickness": 10,
            "materials": {"core": "lin_steel", "poles": "lin_steel", "housing": "lin_steel",
                          "fluid": "lin_fluid", "spacer": "air"},
        },
        "coils": [{"name": "a", "turns": 200, "wire": {"diameter_mm": 0.2},
                   "supply": {"voltage": voltage, "source_resistance": source_resistance}}],
        "fluid": FLUID,
        "solver": {"h_max": 3.0},
    }
    return design_from_dict(raw)


def _thesis_valve(h_max_mm: float, **small):
    """The thesis' dual-coil valve (EN3A, saturating) on a coarser grid, with the small coil's data replaced."""
    raw = copy.deepcopy(yaml.safe_load((shipped.CONFIGS / "dual_coil_051.yaml").read_text()))
    raw["solver"] = {**raw.get("solver", {}), "h_max": h_max_mm}
    coil = raw["coils"][0]
    coil.update({k: v for k, v in small.items() if k != "supply"})
    coil["supply"] = {**coil["supply"], **small.get("supply", {})}
    return design_from_dict(raw)


def _compare(design, coil: str, voltage: float, store: er.FitStore):
    """(reduced times, solver times) of `coil`'s supply step: {"current", "field"} → (t63, t95) in s."""
    model = eddy_current_model(design, eval_spec(design))
    step = er.reduced_step(store, model, design, {coil: voltage}, 2.0)
    assert step is not None
    reduced = {"current": er.level_times(step.t, step.current / step.steady_current),
               "field": er.level_times(step.t, step.progress)}
    run = model.step({coil: voltage}, 2.0, idle="diode", steps=REFERENCE_STEPS)
    return reduced, {"current": run.times[f"current.{coil}"], "field": run.times["field"]}


def _assert_times_close(reduced, solver, rtol=TIMES_RTOL):
    for signal in ("current", "field"):
        np.testing.assert_allclose(reduced[signal], solver[signal], rtol=rtol, err_msg=signal)


def test_linear_valve_one_fit_serves_every_supply_and_resistance():
    """Linear steel: the key has no amplitude, the second design reuses the first's fit, and a fit made
    at the second design's own ampere-turns gives the same normalised responses and gains (to 1e-5, the
    fitting run's Newton tolerance); the second design's reduced times, on the first's fit, agree with
    the solver's within 2 % (measured within 0.6 %)."""
    store = er.FitStore()
    a, b = _linear_valve(12.0), _linear_valve(30.0, source_resistance=35.0)
    model_a = eddy_current_model(a, eval_spec(a))
    assert er.reduced_step(store, model_a, a, {"a": 12.0}, 2.0) is not None
    _assert_times_close(*_compare(b, "a", 30.0, store))  # on a's fit
    assert store.made == 1 and len(store.fits) == 1
    model = eddy_current_model(b, eval_spec(b))
    coil = b.geometry.coils[0]
    own = er.fit_eddy(model, "a", coil.turns * 30.0 / (coil.resistance + 35.0))
    kept = next(iter(store.fits.values()))
    t = np.geomspace(1e-6, 2.0, 400)
    for mine, reused in ((own.flux, kept.flux), (own.field, kept.field)):  # to the solver's Newton tolerance
        np.testing.assert_allclose(mine.step(own.taus, t), reused.step(kept.taus, t), atol=1e-5)
    assert own.flux.gain == pytest.approx(kept.flux.gain, rel=1e-5)
    assert own.field.gain == pytest.approx(kept.field.gain, rel=1e-5)


@pytest.mark.slow  # 1-7 s: in the slow tier, so the edit loop stays under 2.5 min
def test_saturating_valve_small_coil_matches_the_solver_and_reuses_at_equal_ampere_turns():
    """EN3A valve (3 mm grid): a design with twice the voltage behind a source resistance equal to the
    winding's has the same ampere-turns, so it reuses the base design's fit; its small-coil current and
    gap-field t63/t95 are within 2 % of the solver's (measured within 0.9 %; the base design's own, 1.6 %)."""
    store = er.FitStore()
    base = _thesis_valve(3.0)
    model = eddy_current_model(base, eval_spec(base))
    assert er.reduced_step(store, model, base, {"small": 12.0}, 2.0) is not None
    r = base.geometry.coils[0].resistance
    doubled = _thesis_valve(3.0, supply={"voltage": 24.0, "source_resistance": r})
    _assert_times_close(*_compare(doubled, "small", 24.0, store))  # on base's fit
    assert store.made == 1


def test_fits_are_kept_on_disk(tmp_path):
    """A second store on the same folder reads the fit instead of running the solver."""
    design = _linear_valve()
    model = eddy_current_model(design, eval_spec(design))
    first = er.FitStore(tmp_path)
    fit = first.get(model, "a", 100.0)
    second = er.FitStore(tmp_path)
    again = second.get(model, "a", 250.0)  # linear: any amplitude
    assert second.made == 0 and first.made == 1
    np.testing.assert_array_equal(again.field.residues, fit.field.residues)
    assert again.flux.gain == fit.flux.gain


def test_a_saturating_coil_whose_current_lags_the_field_is_not_reduced():
    """The thesis valve's large coil: its current rises while the field moves (deficit 0.21 > 0.1),
    so `reduced_step` hands it back to the solver (None), as it does a step of several coils."""
    design = _thesis_valve(3.0)
    model = eddy_current_model(design, eval_spec(design))
    store = er.FitStore()
    assert er.reduced_step(store, model, design, {"large": 12.0}, 2.0) is None
    assert er.reduced_step(store, model, design, {"small": 12.0, "large": 12.0}, 2.0) is None


def test_reduced_response_needs_the_transient_model():
    raw = yaml.safe_load((shipped.CONFIGS / "dual_coil_051.yaml").read_text())
    raw["response"] = {"model": "lumped", "reduced": True}
    with pytest.raises(ConfigError, match="transient"):
        eval_spec(design_from_dict(raw))
    raw["response"] = {"model": "transient", "reduced": "yes"}
    with pytest.raises(ConfigError, match="true or false"):
        eval_spec(design_from_dict(raw))
    raw["response"] = {"model": "transient", "reduced_grid_mm": 3}
    with pytest.raises(ConfigError, match="reduced: true"):
        eval_spec(design_from_dict(raw))
    raw["response"] = {"model": "transient", "reduced": True, "reduced_grid_mm": 3}
    response = eval_spec(design_from_dict(raw)).response
    assert response.reduced and response.reduced_grid == pytest.approx(3e-3)


@pytest.mark.slow
def test_the_evaluator_reduces_one_coil_steps_and_keeps_the_solver_for_the_rest():
    """`response: {model: transient, reduced: true}` on the shipped dual-coil valve and table: the small
    coil's step is reduced, its current and field t63/t95 within 2 % of the solver path's (measured
    within 1.6 %), its field-ΔP t63/t95 (the table's profiles at the current that gives the reduced
    field) within 2.5 % (measured +0.6 % / +2.0 %; +1.2 % in t95 against 480 solver steps, the
    path's 120 being 0.8 % short); the step of both coils is the solver's, the same to the bit."""
    from dataclasses import replace

    from mrvalve.evaluation.evaluate import evaluate
    from mrvalve.tables.store import load_table

    design = design_from_dict(yaml.safe_load(shipped.DUAL.read_text()), source=str(shipped.DUAL))
    table = load_table(shipped.DUAL_TABLE)
    spec = eval_spec(design)
    full_spec = replace(spec, response=replace(spec.response, model="transient"), steps=("small", "all"))
    reduced_spec = replace(full_spec, response=replace(full_spec.response, reduced=True))
    full, reduced = evaluate(design, table, full_spec), evaluate(design, table, reduced_spec)
    for signal, rtol in (("current", TIMES_RTOL), ("field", TIMES_RTOL), ("pressure", 0.025)):
        np.testing.assert_allclose(reduced.step("small").times[signal], full.step("small").times[signal],
                                   rtol=rtol, err_msg=signal)
    assert len(reduced.step("small").response.t) != len(full.step("small").response.t)  # not the solver's samples
    assert reduced.step("all").times == full.step("all").times
