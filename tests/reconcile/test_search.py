"""How the search screens candidates: a fit stuck at the bound where its effect vanishes, or one worse than the
model it was added to, is never "the best"; a candidate on top of named effects is screened with them refitted.

The data are small synthetic ΔP–flow campaigns (synthetic.campaign) of the original valve.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import shipped

from mrvalve.reconcile.fit import reconcile_settings, run_reconcile
from mrvalve.reconcile.report import report_text, summary
from mrvalve.reconcile.synthetic import campaign, case_design, synthesise

ORIGINAL = str(shipped.CONFIGS / "original_single_coil.yaml")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("search_tables")


def test_a_candidate_stuck_at_its_no_effect_bound_is_never_the_best(cache):
    """The off-state falls 10 % short at the highest flow: minor losses could only add to it, so their fit ends
    at K = 0, where they change nothing. That is no screening result: it is marked, not ranked, and the
    verdict does not call it the best candidate."""
    design = case_design(ORIGINAL)
    rng = np.random.default_rng(0)
    (flow,) = synthesise(design, campaign(design, ("dp_flow",)), {}, 0.0, rng, cache)
    q = flow.flow / flow.flow.max()
    y = flow.values * (1.0 - 0.1 * q**2) + rng.normal(0.0, 0.005 * np.ptp(flow.values), len(q))
    rec = run_reconcile(design, (replace(flow, dp=y),), reconcile_settings(design, candidates=["minor_losses"]),
                    cache_dir=cache)
    (c,) = rec.rounds[0].candidates
    assert rec.outcome == "unexplained", rec.verdict
    assert c.off.startswith("stuck at the bound") and not c.ranked
    assert rec.final.values == {} and c.fit.values["minor_losses.K"] < 1e-6
    assert "best candidate" not in rec.verdict and "none of the 1 candidates improves" in rec.verdict
    info = summary(rec)
    assert info["rounds"][0]["candidates"][0]["off"] == c.off
    assert "stuck at the bound" in report_text(info)


@pytest.mark.slow  # 5-25 s: in the slow tier, so the edit loop stays short
def test_the_second_effect_is_screened_with_the_first_refitted(cache):
    """Minor losses (K 2.35) and a field loss with flow at 1 % noise: the field loss is named first and takes up
    part of the minor losses; screened with the field loss held, minor losses got K ≈ 0.9 and were not
    significant. Refitted together, both are named and K is recovered."""
    design = case_design(ORIGINAL)
    rng = np.random.default_rng(0)
    hidden = {"minor_losses": {"K": 2.35}, "flow_field_loss": {"Q_c_lps": 0.25}}
    data = synthesise(design, campaign(design, ("dp_flow",)), hidden, 0.01, rng, cache)
    settings = reconcile_settings(design, candidates=["minor_losses", "flow_field_loss", "friction_offset"])
    rec = run_reconcile(design, data, settings, cache_dir=cache)
    assert set(rec.named_families()) == {"minor_losses", "flow_field_loss"}, rec.verdict
    assert rec.outcome == "explained", rec.verdict
    assert rec.final.values["minor_losses.K"] == pytest.approx(2.35, abs=0.4)
    (field_loss,) = (e for e in rec.final.effects if e != "minor_losses")
    assert rec.final.values[f"{field_loss}.Q_c_lps"] == pytest.approx(0.25, rel=0.2)
