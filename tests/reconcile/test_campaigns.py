"""Seeded campaigns (slow tier) behind the README's rates: noise-only controls on 12-point sweeps and the
coverage of 95 % intervals. Each prints its measured rate.

The controls and the independent-form cases come from tests/hidden_forms.py (the baseline curves with
noise of other kinds or effects by other code than the library's); the rest from synthetic.py.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from joblib import Parallel, delayed

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import bench_reconcile as bench  # noqa: E402
import hidden_forms as hf  # noqa: E402

CONTROL_SEEDS = 20
COVERAGE_SEEDS = 10
JOBS = 2  # forked workers (they inherit this file's import path); the campaigns are minutes of CPU each


def _each(function, runs):
    return Parallel(n_jobs=JOBS, backend="multiprocessing")(delayed(function)(*r) for r in runs)


@pytest.mark.slow
@pytest.mark.campaign
@pytest.mark.parametrize("noise", ["white", "student_t", "ar1"])
def test_no_control_on_12_point_sweeps_is_named_or_unexplained(noise):
    """Noise only (σ 0.5 % of the range) on 12-point sweeps at three currents: in ≥ 95 % of seeds nothing is
    named and the verdict is not "unexplained"."""
    case = next(c for c in hf.CASES if c.name == f"sweep/noise@{noise}")
    rows = _each(bench.run_case, [(case, 0.005, seed) for seed in range(CONTROL_SEEDS)])
    bad = [r for r in rows if r["named"] or r["outcome"] == "unexplained"]
    print(f"\n{case.name}: {len(rows) - len(bad)}/{len(rows)} quiet; "
          + "; ".join(f"seed {r['seed']}: {r['verdict']}" for r in bad))
    assert len(bad) <= 0.05 * len(rows), [r["verdict"] for r in bad]


@pytest.mark.slow
@pytest.mark.campaign
def test_95_percent_intervals_cover_the_truth_in_90_percent_of_cases():
    """`bench_reconcile.py --coverage` at 1 % noise, 10 seeds (its table is in the README): of the named
    effects' parameters, ≥ 90 % lie within their 95 % intervals."""
    runs = [("library", e, s) for e in bench.COVERAGE_EFFECTS for s in range(COVERAGE_SEEDS)]
    runs += [("forms", e, s) for e in bench.COVERAGE_FORMS for s in range(COVERAGE_SEEDS)]
    rows = [r for part in _each(bench.coverage_case, [(source, e, 0.01, s) for source, e, s in runs]) for r in part]
    print("\n" + bench.coverage_tables(rows))
    named = [r for r in rows if r["covered"] is not None]
    assert len(named) >= 0.9 * len(rows)
    assert sum(r["covered"] for r in named) >= 0.9 * len(named)
