"""Sweeps: expansion of the sweep section, real runs (local, two jobs, a Dask cluster), resume, cache, best configs.

The runs use the dual-coil valve on a 4 × 4 current grid so that a point
takes about a second. On that coarse grid the small coil's 95 % time comes
out near 50 ms, so the test config relaxes the thesis' 30 ms target to 80 ms
to have feasible and infeasible designs side by side.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import shipped
import yaml
from fresh import in_fresh_process, sweep_with_calls

from mrvalve.base.errors import ConfigError, MrvalveError
from mrvalve.design.parser import load_design
from mrvalve.evaluation.evaluate import evaluate
from mrvalve.evaluation.report import evaluation_summary
from mrvalve.io.yamlsource import parse_yaml
from mrvalve.plots.sweep import sweep_plot
from mrvalve.studies.sweep import pareto_front, run_sweep, select_best
from mrvalve.studies.sweepspec import expand, load_sweep, parse_sweep, point_id
from mrvalve.tables.store import load_table

DUAL = shipped.DUAL
SMALL_GRID = {"currents": {"small": {"min": -0.15, "max": 0.65, "steps": 4},
                           "large": {"min": -0.3, "max": 1.3, "steps": 4}}}
REFERENCE_SWEEP = {
    "mode": "grid",
    "parameters": {"geometry.gap": [0.45, 0.55], "hydraulics.blocking_flow_lps": [0.005, 0.01],
                   "coils[0].turns": [200, 5000]},  # 5000 turns do not fit the window
    "best": 2,
}


def base_raw() -> dict:
    raw = yaml.safe_load(DUAL.read_text(encoding="utf-8"))
    raw["tables"] = SMALL_GRID
    raw["requirements"][0]["max_ms"] = 80
    return raw


def write_config(folder: Path, sweep: dict, name: str = "sweep.yaml") -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump({**base_raw(), "sweep": sweep}, sort_keys=False), encoding="utf-8")
    return path


def spec_of(text: str):
    return parse_sweep(parse_yaml(text, "s.yaml"))


def assert_same_rows(a: pd.DataFrame, b: pd.DataFrame, rtol: float = 1e-9) -> None:
    assert list(a.columns) == list(b.columns)
    assert list(a["id"]) == list(b["id"])
    for column in a.columns:
        if pd.api.types.is_float_dtype(a[column]):
            np.testing.assert_allclose(a[column].to_numpy(), b[column].to_numpy(), rtol=rtol, equal_nan=True,
                                       err_msg=column)
        else:
            assert list(a[column]) == list(b[column]), column


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference")
    config = write_config(folder, REFERENCE_SWEEP)
    result, calls = in_fresh_process(sweep_with_calls, config, folder / "out", jobs=1)  # as a user's run
    return config, result, calls


# -- expansion ------------------------------------------------------------------------------------
def test_grid_is_the_full_factorial_with_the_last_parameter_fastest():
    spec = spec_of("sweep:\n  parameters:\n    geometry.gap: [0.4, 0.5]\n    coils[0].turns: [100, 200, 300]\n")
    points = expand(spec)
    assert len(points) == 6
    assert points[:3] == [{"geometry.gap": 0.4, "coils[0].turns": t} for t in (100, 200, 300)]
    assert points[3] == {"geometry.gap": 0.5, "coils[0].turns": 100}


def test_zip_advances_the_parameters_together():
    spec = spec_of("sweep:\n  mode: zip\n  parameters:\n    geometry.gap: [0.4, 0.5]\n"
                   "    coils[0].turns: [100, 200]\n")
    assert expand(spec) == [{"geometry.gap": 0.4, "coils[0].turns": 100},
                            {"geometry.gap": 0.5, "coils[0].turns": 200}]


def test_ranges_linspace_and_logspace():
    spec = spec_of(
        "sweep:\n  parameters:\n"
        "    geometry.core_radius: {start: 24, stop: 30, step: 2}\n"
        "    geometry.gap: {start: 0.4, stop: 0.6, step: 0.1}\n"
        "    geometry.pole_length: {start: 0, stop: 1, step: 0.3}\n"
        "    coils[0].turns: {min: 150, max: 250, num: 3}\n"
        "    coils[1].wire.diameter_mm: {min: 0.3, max: 0.5, num: 3, log: true}\n")
    values = {p.path: p.values for p in spec.parameters}
    assert values["geometry.core_radius"] == (24, 26, 28, 30)
    assert all(isinstance(v, int) for v in values["geometry.core_radius"])
    assert values["geometry.gap"] == (0.4, 0.5, 0.6)  # stop lands on a step despite binary rounding
    assert values["geometry.pole_length"] == (0.0, 0.3, 0.6, 0.9)  # stop does not land on a step
    assert values["coils[0].turns"] == (150, 200, 250)
    assert all(isinstance(v, int) for v in values["coils[0].turns"])
    low, mid, high = values["coils[1].wire.diameter_mm"]
    assert (low, high) == (0.3, 0.5)
    assert mid == pytest.approx(np.sqrt(0.3 * 0.5), rel=1e-10)
    assert len(expand(spec)) == 4 * 3 * 4 * 3 * 3


def test_latin_hypercube_sample_fills_every_stratum_and_is_reproducible():
    text = ("sweep:\n  parameters:\n    geometry.gap: {min: 0.4, max: 0.6, num: 3}\n"
            "    coils[0].turns: {min: 150, max: 250, num: 2}\n    coils[1].wire.awg: [24, 26, 28]\n"
            "  sample: {method: lhs, n: 20, seed: 1}\n")
    points = expand(spec_of(text))
    assert len(points) == 20
    gaps = np.array([p["geometry.gap"] for p in points])
    assert gaps.min() >= 0.4 and gaps.max() <= 0.6
    strata = np.floor((gaps - 0.4) / 0.2 * 20).astype(int)
    assert sorted(strata) == list(range(20))  # one point in each twentieth of the range
    assert all(isinstance(p["coils[0].turns"], int) and 150 <= p["coils[0].turns"] <= 250 for p in points)
    assert {p["coils[1].wire.awg"] for p in points} == {24, 26, 28}  # discrete choices, all drawn
    assert expand(spec_of(text)) == points
    assert expand(spec_of(text.replace("seed: 1", "seed: 2"))) != points


def test_random_sample_stays_in_the_box_and_log_is_log_uniform():
    text = ("sweep:\n  parameters:\n    coils[1].wire.diameter_mm: {min: 0.1, max: 1.0, num: 2, log: true}\n"
            "  sample: {method: random, n: 400, seed: 3}\n")
    d = np.array([p["coils[1].wire.diameter_mm"] for p in expand(spec_of(text))])
    assert d.min() >= 0.1 and d.max() <= 1.0
    assert 0.4 < np.mean(d < np.sqrt(0.1)) < 0.6  # half below the geometric middle


def test_point_ids_are_stable_and_ignore_key_order():
    assert point_id({"a": 1, "b": 0.5}) == point_id({"b": 0.5, "a": 1})
    assert point_id({"a": 1}) != point_id({"a": 2})
    assert len(point_id({"a": 1})) == 12


@pytest.mark.parametrize(("text", "key", "words"), [
    ("sweep:\n  mode: full\n  parameters: {geometry.gap: [1]}\n", "sweep.mode", "grid, zip"),
    ("sweep:\n  parameters:\n    geometry.gap: {start: 1, stop: 0.5, step: 0.1}\n",
     "sweep.parameters.geometry.gap.stop", "start"),
    ("sweep:\n  parameters:\n    geometry.gap: {start: 0.4, stop: 0.6, step: 0}\n",
     "sweep.parameters.geometry.gap.step", "> 0"),
    ("sweep:\n  parameters:\n    geometry.gap: {start: 0.4, stop: 0.6, steps: 0.1}\n",
     "sweep.parameters.geometry.gap.steps", "did you mean 'step'"),
    ("sweep:\n  parameters:\n    geometry.gap: {min: 0, max: 1, num: 3, log: true}\n",
     "sweep.parameters.geometry.gap.min", "log"),
    ("sweep:\n  parameters:\n    geometry.gap: {min: 0.4, max: 0.6}\n", "sweep.parameters.geometry.gap.num",
     "required"),
    ("sweep:\n  parameters:\n    geometry.gap: 0.5\n", "sweep.parameters.geometry.gap", "a list of values"),
    ("sweep:\n  parameters:\n    geometry.gap: []\n", "sweep.parameters.geometry.gap", "at least one"),
    ("sweep:\n  mode: zip\n  parameters:\n    geometry.gap: [0.4, 0.5]\n    coils[0].turns: [1, 2, 3]\n",
     "sweep.parameters.coils[0].turns", "equal lengths"),
    ("sweep:\n  mode: zip\n  parameters: {geometry.gap: [0.4]}\n  sample: {n: 3}\n", "sweep.mode", "sample"),
    ("sweep:\n  parameters: {geometry.gap: [0.4]}\n  sample: {method: sobol, n: 3}\n",
     "sweep.sample.method", "lhs, random"),
    ("sweep:\n  parameters: {geometry.gap: [0.4]}\n  sample: {n: 3, seed: -1}\n", "sweep.sample.seed", ">= 0"),
    ("sweep:\n  parameters: {}\n", "sweep.parameters", "at least one"),
    ("sweep:\n  parameters:\n    'geometry..gap': [1]\n", "sweep.parameters.geometry..gap", "key path"),
    ("sweep:\n  parameters: {geometry.gap: [1]}\n  bset: 3\n", "sweep.bset", "did you mean 'best'"),
])
def test_sweep_section_errors_name_the_key(text, key, words):
    with pytest.raises(ConfigError) as info:
        spec_of(text)
    assert info.value.key == key
    assert words in str(info.value)
    assert str(info.value).startswith("s.yaml:")


@pytest.mark.parametrize(("path", "words"), [
    ("geometry.gapp", "did you mean 'gap'"),
    ("coils[5].turns", "'[5]' does not exist"),
    ("coils[0].turns.x", "does not exist"),
    ("fluid.yield_stress.saturat_at", "did you mean 'saturate_at'"),
    ("hydraulic.model", "unknown key"),
])
def test_unknown_key_paths_fail_before_anything_runs(tmp_path, path, words):
    config = write_config(tmp_path, {"parameters": {path: [1]}})
    with pytest.raises(ConfigError) as info:
        load_sweep(config)
    assert info.value.key == f"sweep.parameters.{path}"
    assert words in str(info.value)
    assert str(info.value).startswith(f"{config}:")  # with the line


def test_a_typo_in_the_base_config_fails_with_its_line(tmp_path):
    raw = {**base_raw(), "sweep": {"parameters": {"geometry.gap": [0.5]}}}
    raw["hydraulics"]["blocking_flow"] = 0.01
    config = tmp_path / "typo.yaml"
    config.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"typo\.yaml:\d+: hydraulics\.blocking_flow: unknown key"):
        load_sweep(config)


def test_sweeping_the_gauge_replaces_the_metric_wire(tmp_path):
    plan = load_sweep(write_config(tmp_path, {"parameters": {"coils[1].wire.awg": [24, 26]}}))
    assert plan.base["coils"][1]["wire"] == {"insulation": "grade1"}
    assert "sweep" not in plan.base
    assert [p["coils[1].wire.awg"] for p in plan.points] == [24, 26]


def test_repeated_points_are_run_once(tmp_path):
    plan = load_sweep(write_config(tmp_path, {"parameters": {"geometry.gap": [0.5, 0.6, 0.5]}}))
    assert [p["geometry.gap"] for p in plan.points] == [0.5, 0.6]
    assert plan.duplicates == 1


# -- a real sweep ---------------------------------------------------------------------------------------
def test_reference_sweep_counts_and_files(reference):
    _, result, calls = reference
    out = result.out_dir
    assert (result.n_points, result.n_failed, result.n_feasible, result.n_skipped) == (8, 4, 4, 0)
    assert calls == [(k, 8) for k in range(0, 9)]  # (0, total) first, then after every point
    assert len(list((out / "points").glob("*.json"))) == 8
    csv = pd.read_csv(out / "sweep.csv", keep_default_na=False, na_values=[""])
    parquet = pd.read_parquet(out / "sweep.parquet")
    assert list(csv["id"]) == list(parquet["id"]) == list(result.rows["id"])
    assert_same_rows(parquet, result.rows, rtol=0)
    expected = [point_id({"geometry.gap": g, "hydraulics.blocking_flow_lps": q, "coils[0].turns": t})
                for g in (0.45, 0.55) for q in (0.005, 0.01) for t in (200, 5000)]
    assert list(result.rows["id"]) == expected  # expansion order
    for column in ("geometry.gap", "coils[0].turns", "all.blocking_dp_bar", "step_small.current_t95_ms",
                   "req0.response_t95.margin", "feasible", "score", "error"):
        assert column in result.rows.columns
    meta = yaml.safe_load((out / "sweep_meta.yaml").read_text(encoding="utf-8"))
    assert meta["points"]["total"] == 8 and meta["jobs"] == 1 and meta["cluster"] is None
    assert meta["tables"] == {"built": 2, "reused": 2, "cache": str(out / "cache")}
    assert len(meta["config_hash"]) == 64 and meta["wall_time_s"] > 0


def test_infeasible_point_is_recorded_with_its_reason(reference):
    rows = reference[1].rows
    bad = rows[rows["coils[0].turns"] == 5000]
    assert len(bad) == 4
    assert all("do not fit their window" in e for e in bad["error"])
    assert not bad["feasible"].any()
    assert np.isneginf(bad["score"]).all()
    assert bad["all.blocking_dp_bar"].isna().all()
    good = rows[rows["coils[0].turns"] == 200]
    assert (good["error"] == "").all() and good["all.blocking_dp_bar"].notna().all()


def test_points_differing_only_in_hydraulics_share_one_table(reference):
    result = reference[1]
    assert result.tables_built == 2  # one per gap
    assert result.tables_reused >= 1
    assert len(list((result.out_dir / "cache" / "tables").iterdir())) == 2
    rows = result.rows[result.rows["error"] == ""]
    for _, pair in rows.groupby("geometry.gap"):
        assert pair["all.gap_H_kApm"].nunique() == 1  # same magnetics
        assert pair["all.blocking_dp_bar"].nunique() == 2  # different blocking flow


def test_resume_recomputes_only_the_missing_point_and_gives_the_same_table(reference, tmp_path):
    result = reference[1]
    out = tmp_path / "out"
    shutil.copytree(result.out_dir, out)
    victim = result.rows[result.rows["feasible"]].iloc[1]["id"]
    (out / "points" / f"{victim}.json").unlink()
    (out / "sweep.csv").unlink()
    (out / "sweep.parquet").unlink()
    with pytest.raises(MrvalveError, match="--resume"):
        run_sweep(reference[0], out)
    calls = []
    again = run_sweep(reference[0], out, resume=True, progress=lambda d, t: calls.append((d, t)))
    assert (again.n_skipped, again.tables_built, again.tables_reused) == (7, 0, 1)
    assert calls == [(0, 1), (1, 1)]
    original = (result.out_dir / "sweep.csv").read_bytes()
    assert (out / "sweep.csv").read_bytes() == original
    assert_same_rows(again.rows, result.rows, rtol=0)


def test_resume_refuses_points_of_another_config(reference, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(reference[1].out_dir, out)
    raw = yaml.safe_load(reference[0].read_text(encoding="utf-8"))
    raw["hydraulics"]["response_flow_lps"] = 0.3
    other = tmp_path / "other.yaml"
    other.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    with pytest.raises(MrvalveError, match="different config"):
        run_sweep(other, out, resume=True)


def test_best_configs_load_and_evaluate_as_they_are(reference):
    result = reference[1]
    files = sorted(result.best_files)
    assert [f.name.split("_")[0] for f in files] == ["1", "2"]
    scores = []
    for path in files:
        text = path.read_text(encoding="utf-8")
        assert text.startswith("# Design ") and "Feasible" in text.splitlines()[2]
        assert "sweep" not in yaml.safe_load(text)
        design = load_design(path)
        row = result.rows[result.rows["id"] == path.stem.split("_", 1)[1]].iloc[0]
        table = load_table(result.out_dir / "cache" / "tables" / design.magnetics_hash[:20])
        data = evaluation_summary(evaluate(design, table))
        assert data["feasible"]
        assert data["score"] == pytest.approx(row["score"], rel=1e-12)
        assert design.raw["geometry"]["gap"] == row["geometry.gap"]
        scores.append(data["score"])
    assert scores[0] >= scores[1]
    assert max(result.rows["score"]) == pytest.approx(scores[0], rel=1e-12)


def best_bodies(folder: Path) -> dict[str, str]:
    """The best configs without their comment header (which holds the date)."""
    return {p.name: "".join(line for line in p.read_text(encoding="utf-8").splitlines(keepends=True)
                            if not line.startswith("#")) for p in sorted(folder.glob("*.yaml"))}


@pytest.mark.slow
def test_two_local_jobs_give_the_same_files_bit_for_bit(reference, tmp_path):
    result = run_sweep(reference[0], tmp_path / "out", jobs=2)
    assert_same_rows(result.rows, reference[1].rows, rtol=0)
    assert (tmp_path / "out" / "sweep.csv").read_bytes() == (reference[1].out_dir / "sweep.csv").read_bytes()
    assert best_bodies(tmp_path / "out" / "best") == best_bodies(reference[1].out_dir / "best") != {}
    assert (result.tables_built, result.tables_reused) == (2, 2)


def test_every_evaluation_runs_blas_on_one_thread(tmp_path, monkeypatch):
    """The sequential path pins BLAS/OpenMP as joblib's workers do, so --jobs 1 and --jobs 2 agree bit for bit."""
    from threadpoolctl import threadpool_info

    from mrvalve.studies import point

    seen = []

    def spy(design, table, *args, **kwargs):
        seen.append({i["num_threads"] for i in threadpool_info()})
        raise MrvalveError("stop here")

    monkeypatch.setattr(point, "evaluate", spy)
    monkeypatch.setattr(point, "cached_table", lambda design, cache, build, key=None: (None, False))
    result = point.evaluate_point(base_raw(), {})
    assert result.error == "stop here"
    assert seen == [{1}]


@pytest.mark.slow
def test_a_dask_cluster_gives_the_same_rows(reference, tmp_path):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        result = run_sweep(reference[0], tmp_path / "out", cluster=cluster.scheduler_address)
    assert_same_rows(result.rows, reference[1].rows)
    meta = yaml.safe_load((tmp_path / "out" / "sweep_meta.yaml").read_text(encoding="utf-8"))
    assert meta["cluster"].startswith("tcp://") and meta["jobs"] is None


def test_bad_jobs_is_a_clear_error(reference, tmp_path):
    with pytest.raises(MrvalveError, match="--jobs"):
        run_sweep(reference[0], tmp_path / "out", jobs=0)


# -- mistakes every point shares ---------------------------------------------------------------------
@pytest.mark.parametrize(("section", "value", "key"), [
    ("tables", {"currents": {"small": {"max": 0.6, "steps": 0}}}, "tables.currents.small.steps"),
    ("tables", {"currents": {"smal": {"max": 0.6, "steps": 4}}}, "tables.currents.smal"),
    ("tables", {"currnts": {}}, "tables.currnts"),
    ("hydraulics", {"model": "bingham", "c": "nonsense"}, "hydraulics.c"),
])
def test_a_setting_wrong_for_every_point_fails_before_the_sweep_starts(tmp_path, section, value, key):
    raw = {**base_raw(), section: value, "sweep": {"parameters": {"geometry.gap": [0.45, 0.55]}}}
    config = tmp_path / "wide.yaml"
    config.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        run_sweep(config, tmp_path / "out")
    assert info.value.key == key
    assert str(info.value).startswith(f"{config}:") and info.value.where.split(":")[-1].isdigit()
    assert not (tmp_path / "out" / "points").exists()


def test_a_sweep_whose_points_cannot_be_built_at_all_fails_with_the_line(tmp_path):
    raw = {**base_raw(), "sweep": {"parameters": {"geometry.gap": [0.45, 0.55]}}}
    raw["coils"][0]["turns"] = 5000  # does not fit the window, and no point changes it
    config = tmp_path / "none.yaml"
    config.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"none\.yaml:\d+: .*no design point can be built"):
        run_sweep(config, tmp_path / "out")


def test_summary_counts_what_happened_when_every_table_fails(tmp_path):
    """Each point's table grid is wrong (the swept key), so no table is built and there are no best designs."""
    config = write_config(tmp_path, {"parameters": {"tables.currents.small.max": [-1.0, -2.0]}})
    result = run_sweep(config, tmp_path / "out")
    assert (result.n_points, result.n_failed, result.n_evaluated, result.n_feasible) == (2, 2, 0, 0)
    assert (result.tables_built, result.tables_reused) == (0, 0)
    assert all("strictly increasing" in e for e in result.rows["error"])
    assert result.best_files == () and not (tmp_path / "out" / "best").exists()
    text = result.summary()
    assert "0 evaluated" in text and "lookup tables built 0, reused 0" in text
    assert "best designs in" not in text
    meta = yaml.safe_load((tmp_path / "out" / "sweep_meta.yaml").read_text(encoding="utf-8"))
    assert meta["tables"]["built"] == 0


def test_sweep_plot_writes_a_picture(reference, tmp_path):
    path = sweep_plot(reference[1], tmp_path / "tradeoff.png")
    assert path.stat().st_size > 10_000
    with pytest.raises(MrvalveError, match="no column 'nope'"):
        sweep_plot(reference[1].rows, tmp_path / "x.png", x="nope")


# -- Pareto front and the choice of best designs ---------------------------------------------------------
def hand_made() -> pd.DataFrame:
    return pd.DataFrame({
        "t95": [10.0, 20.0, 15.0, 30.0, 12.0, 10.0, 5.0, np.nan],
        "dp": [50.0, 80.0, 60.0, 80.0, 40.0, 50.0, 90.0, 99.0],
        "feasible": [True, True, True, True, True, True, False, True],
        "score": [0.1, 0.2, 0.3, 0.05, 0.0, 0.1, -0.2, 0.4],
        "error": [""] * 8,
    })


def test_pareto_front_on_a_hand_made_table():
    df = hand_made()
    front = pareto_front(df, {"t95": "min", "dp": "max"})
    # 0 and 5 tie (both kept); 2 and 1 trade off; 3 is dominated by 1, 4 by 0; 6 is infeasible; 7 has NaN
    assert list(front) == [True, True, True, False, False, True, False, False]
    buildable = pareto_front(df, {"t95": "min", "dp": "max"}, among="buildable")
    assert list(buildable) == [False, False, False, False, False, False, True, False]  # 6 dominates all
    assert list(pareto_front(df, {"dp": "max"})) == [False] * 7 + [True]  # one objective: only 7 counts
    with pytest.raises(MrvalveError, match="sense"):
        pareto_front(df, {"dp": "maximum"})
    with pytest.raises(MrvalveError, match="'power'"):
        pareto_front(df, {"power": "min"})


def test_best_designs_are_the_feasible_ones_of_highest_score_else_the_least_infeasible():
    df = hand_made()
    best, feasible = select_best(df, 3)
    assert feasible and list(best.index) == [7, 2, 1]
    nothing = df.assign(feasible=False, score=[-0.5, -0.1, -np.inf, -0.3, -0.2, -0.1, -0.9, -np.inf])
    best, feasible = select_best(nothing, 3)
    assert not feasible and list(best.index) == [1, 5, 4]  # ties keep their order; −inf never chosen
