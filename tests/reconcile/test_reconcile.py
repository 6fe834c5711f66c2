"""Reconciliation on data with a hidden effect: it must name the effect, shrink the gap to the noise, and not
invent one when nothing is hidden.

The data are synthetic rig tests (synthetic.campaign) from the model with the
effect switched on at a random plausible strength, with Gaussian noise of
0.5 % of each signal's range; the workflow gets the baseline config.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import shipped
import yaml
from typer.testing import CliRunner

from mrvalve.cli import app
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.evaluation.spec import eval_spec
from mrvalve.reconcile.effects import EFFECTS, base_of, saturating_bh
from mrvalve.reconcile.fit import reconcile_settings, run_reconcile
from mrvalve.reconcile.records import write_measurement
from mrvalve.reconcile.synthetic import (
    HIDDEN_EFFECT_CASES,
    NULL_CASES,
    PLAUSIBLE,
    STATIC,
    STEPS,
    campaign,
    case_design,
    draw_strength,
    synthesise,
)

ORIGINAL = str(shipped.CONFIGS / "original_single_coil.yaml")
DUAL = str(shipped.CONFIGS / "dual_coil_051.yaml")
NOISE = 0.005
AT_NOISE = 1.45  # final robust gap (σ): σ itself is estimated from the data, within about ±20 % on 11-point sweeps


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("reconcile_tables")


def run_case(design, hidden_ids, kinds, cache, seed, noise=NOISE):
    rng = np.random.default_rng(seed)
    hidden = {e: draw_strength(e, rng) for e in hidden_ids}
    data = synthesise(design, campaign(design, kinds), hidden, noise, rng, cache)
    return hidden, run_reconcile(design, data, reconcile_settings(design), cache_dir=cache)


def named(rec) -> set[str]:
    return set(rec.final.effects)


SAME_CURVE = {"pressure_sensor": "chain_formation"}  # a lag of the ΔP reading is a chain lag at constant flow


def family(effect_id: str) -> str:
    name = EFFECTS[effect_id].family_id if effect_id in EFFECTS else effect_id
    return SAME_CURVE.get(name, name)


def assert_found(hidden, rec):
    """The hidden effects' families are named (or reported indistinguishable from the named ones)."""
    found = named(rec)
    equivalent = {family(a) for r in rec.rounds for a in r.alternatives}
    assert {family(h) for h in hidden} <= {family(f) for f in found} | equivalent, (hidden, rec.verdict)
    assert len(found) == len(hidden), rec.verdict
    assert rec.final.gap <= AT_NOISE, rec.verdict
    assert rec.final.gap < rec.baseline.gap


def test_every_effect_has_a_hidden_effect_case():
    assert set(HIDDEN_EFFECT_CASES) == set(EFFECTS) == set(PLAUSIBLE)


@pytest.mark.slow
@pytest.mark.campaign
@pytest.mark.parametrize("effect_id", list(HIDDEN_EFFECT_CASES))
def test_a_hidden_effect_is_named_and_the_gap_shrinks_to_the_noise(effect_id, cache):
    which, kinds = HIDDEN_EFFECT_CASES[effect_id]
    hidden, rec = run_case(case_design(which), [effect_id], kinds, cache,
                           seed=sorted(HIDDEN_EFFECT_CASES).index(effect_id))
    assert_found(hidden, rec)
    if effect_id in named(rec):
        for name, true in hidden[effect_id].items():
            lo, hi = rec.final.intervals[f"{effect_id}.{name}"]
            value = rec.final.values[f"{effect_id}.{name}"]
            slack = max(hi - lo, 0.02 * abs(true))  # a 95 % interval, doubled, or 2 %
            assert lo - slack <= true <= hi + slack, (name, true, value, (lo, hi))


@pytest.mark.slow
@pytest.mark.campaign
@pytest.mark.parametrize("pair, which, kinds", [
    (("minor_losses", "yield_stress_scale"), ORIGINAL, STATIC),
    (("eddy_currents", "chain_formation"), ORIGINAL, STEPS),
    (("coil_heating", "friction_offset"), DUAL, ("dp_flow", "current_step")),
])
def test_two_hidden_effects_are_both_named(pair, which, kinds, cache):
    hidden, rec = run_case(case_design(which), list(pair), kinds, cache, seed=7)
    assert_found(hidden, rec)


def test_the_off_state_can_be_recorded_in_a_file_of_its_own():
    design = case_design(ORIGINAL)
    together = campaign(design, STATIC, flows=12)
    apart = campaign(design, STATIC, flows=12, off_state_file=True)
    assert [m.path for m in together] == ["dp_flow.csv"]
    off, on = apart
    assert off.path == "dp_flow_off.csv" and not np.any(off.currents) and len(off.flow) == 12
    assert np.all(np.any(on.currents, axis=1)) and len(on.flow) == len(together[0].flow) - 12


@pytest.mark.slow
@pytest.mark.campaign
def test_shear_thinning_and_minor_losses_are_named_together_when_the_off_state_is_read_apart(cache):
    """The pair whose off-state changes cancel: on 12-point sweeps at 1 % noise with the off state in a file
    of its own (σ 1 % of its own range), both are named in at least 3 of 4 seeds (the pair batch: 9/10)."""
    design = case_design(ORIGINAL)
    pair = ("shear_thinning", "minor_losses")
    both = 0
    for seed in range(4):
        rng = np.random.default_rng(400 + seed)
        hidden = {e: draw_strength(e, rng) for e in pair}
        data = synthesise(design, campaign(design, STATIC, flows=12, off_state_file=True), hidden, 0.01, rng, cache)
        rec = run_reconcile(design, data, reconcile_settings(design), cache_dir=cache)
        both += {family(e) for e in named(rec)} == set(pair)
        print(f"seed {seed}: hidden {hidden}; {rec.verdict}")
    print(f"shear_thinning + minor_losses, off state apart: both named in {both}/4")
    assert both >= 3


@pytest.mark.slow
@pytest.mark.campaign
@pytest.mark.parametrize("which, kinds", NULL_CASES)
def test_no_hidden_effect_names_none(which, kinds, cache):
    _, rec = run_case(case_design(which), [], kinds, cache, seed=11 + NULL_CASES.index((which, kinds)))
    assert not rec.final.effects, rec.verdict
    assert "no effect" in rec.verdict
    assert rec.baseline.gap <= AT_NOISE


@pytest.mark.slow
def test_single_coil_heating_and_source_resistance_are_reported_indistinguishable(cache):
    design = load_design(ORIGINAL)
    hidden, rec = run_case(design, ["coil_heating"], ("current_step",), cache, seed=3)
    chosen = rec.rounds[0].chosen
    assert {chosen, *rec.rounds[0].alternatives} >= {"coil_heating", "source_resistance"}
    assert "indistinguishable" in rec.verdict


def test_effects_write_config_keys_the_evaluator_reads():
    design = load_design(DUAL)
    values = {
        "shear_thinning": {"onset_per_s": 2e4, "index": 0.3}, "minor_losses": {"K": 2.0},
        "yield_stress_scale": {"scale": 0.5}, "flow_field_loss": {"Q_c_lps": 0.3},
        "eddy_currents": {"sigma_MS_m": 4.0}, "coil_heating": {"dT_K": 50.0},
        "source_resistance": {"R_s_ohm": 2.0}, "fluid_compressibility": {"C_ml_per_bar": 0.1},
        "chain_formation": {"tau_ms": 5.0}, "friction_offset": {"dp0_bar": -1.0},
    }
    raw, base = design.raw, base_of(design)
    for effect_id, v in values.items():
        raw = EFFECTS[effect_id].configured(raw, v, base)
    updated = design_from_dict(raw)
    spec = eval_spec(updated)
    base = eval_spec(design)
    assert spec.fluid.thinning.onset == 2e4 and spec.fluid.thinning.k == 0.3
    assert spec.hydraulics.minor_loss_k == 2.0
    assert spec.fluid.yield_stress.saturation == pytest.approx(0.5 * base.fluid.yield_stress.saturation)
    assert spec.hydraulics.field_loss_flow == pytest.approx(0.3e-3)
    assert spec.response == type(spec.response)("transient", 4e6)
    for old, new in zip(design.geometry.coils, updated.geometry.coils, strict=True):
        assert new.resistance == pytest.approx(old.resistance * (1 + 0.00393 * 50), rel=2e-3)
        assert new.source_resistance == 2.0
    assert spec.hydraulics.compliance == pytest.approx(0.1e-11)
    assert spec.fluid.chain_time == pytest.approx(5e-3)
    assert spec.hydraulics.offset == pytest.approx(-1e5)


def test_core_saturation_curve_keeps_the_initial_slope_and_saturates():
    bh = np.array(saturating_bh(1500.0, 1.5))
    mu0 = 4e-7 * np.pi
    assert bh[1, 1] / bh[1, 0] == pytest.approx(mu0 * 1500, rel=1e-3)
    assert bh[-1, 1] - mu0 * bh[-1, 0] == pytest.approx(1.5, rel=2e-3)
    linear = case_design("linear")
    raw = EFFECTS["core_saturation"].configured(linear.raw, {"J_sat_T": 1.5}, base_of(linear))
    steel = design_from_dict(raw).materials["steel_linear"]
    assert not steel.is_linear and steel.kind == "steel"
    assert "core_saturation" in reconcile_settings(load_design(ORIGINAL)).candidates
    assert EFFECTS["core_saturation"].applies(base_of(load_design(ORIGINAL)).valve)  # EN24 already saturates


@pytest.mark.slow  # 5-25 s: in the slow tier, so the edit loop stays short
def test_cli_writes_the_updated_config_report_json_and_plots(tmp_path, cache):
    design = load_design(ORIGINAL)
    rng = np.random.default_rng(5)
    hidden = {"minor_losses": {"K": 6.0}}
    data = synthesise(design, campaign(design, STATIC + ("field",)), hidden, NOISE, rng, cache)
    files = [write_measurement(m, tmp_path / m.label, ["coil"]) for m in data]
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["reconcile", ORIGINAL, *map(str, files), "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert [e["id"] for e in info["effects"]] == ["minor_losses"]
    effect = info["effects"][0]
    assert effect["gap_after"] < effect["gap_before"]
    lo, hi = effect["parameters"]["K"]["ci95"]
    assert lo <= effect["parameters"]["K"]["value"] <= hi
    assert abs(effect["parameters"]["K"]["value"] - 6.0) < 0.5
    updated = load_design(out / "original_single_coil_reconciled.yaml")
    assert eval_spec(updated).hydraulics.minor_loss_k == pytest.approx(effect["parameters"]["K"]["value"])
    assert updated.raw["reconciled"]["effects"][0]["id"] == "minor_losses"
    assert (out / "report.md").read_text().startswith("# Reconciliation of original_single_coil")
    assert (out / "plots" / "gaps.png").stat().st_size > 1000
    assert (out / "plots" / "fit_dp_flow.png").stat().st_size > 1000
    # the updated config reconciles to nothing more
    again = CliRunner().invoke(app, ["reconcile", str(out / "original_single_coil_reconciled.yaml"), *map(str, files),
                                     "--json", "--out", str(tmp_path / "again"), "--no-plot"])
    assert again.exit_code == 0, again.output
    assert json.loads(again.stdout)["effects"] == []


def test_cli_bad_data_and_bad_settings_fail_with_the_place(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("flow_lps,dp_bar,I_coil\n0.1,2.0,0\n0.2,x,0\n0.3,5,0\n")
    result = CliRunner().invoke(app, ["reconcile", ORIGINAL, str(bad)])
    assert result.exit_code == 2
    assert "bad.csv:3" in result.output and "dp_bar" in result.output
    good = tmp_path / "good.csv"
    good.write_text("flow_lps,dp_bar\n0.1,2.0\n0.2,3\n0.3,5\n")
    result = CliRunner().invoke(app, ["reconcile", ORIGINAL, str(good), "--effects", "magic"])
    assert result.exit_code == 2 and "unknown effect 'magic'" in result.output
    raw = copy.deepcopy(yaml.safe_load(Path(ORIGINAL).read_text()))
    raw["reconcile"] = {"free": {"fluid.viscosityy": [0.05, 0.3]}}
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    result = CliRunner().invoke(app, ["reconcile", str(cfg), str(good)])
    assert result.exit_code == 2 and "reconcile.free.fluid.viscosityy" in result.output


@pytest.mark.slow  # 5-25 s: in the slow tier, so the edit loop stays short
def test_free_baseline_parameter_is_fitted_with_every_model(cache):
    raw = yaml.safe_load(Path(ORIGINAL).read_text())
    raw.setdefault("fluid", {})["viscosity"] = 0.09
    truth = design_from_dict(copy.deepcopy(raw), "truth.yaml")
    rng = np.random.default_rng(2)
    data = synthesise(truth, campaign(truth, STATIC), {}, NOISE, rng, cache)
    raw["fluid"]["viscosity"] = 0.15  # the user's guess is off
    raw["reconcile"] = {"free": {"fluid.viscosity": [0.03, 0.5]}}
    design = design_from_dict(raw, "guess.yaml")
    rec = run_reconcile(design, data, reconcile_settings(design), cache_dir=cache)
    assert not rec.final.effects, rec.verdict
    assert rec.baseline.values["fluid.viscosity"] == pytest.approx(0.09, rel=0.03)
    assert rec.baseline.gap <= AT_NOISE
