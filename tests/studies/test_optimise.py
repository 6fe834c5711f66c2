"""The optimiser: the thesis' design argument (§4.2), reproducibility, variables, the Pareto set and config errors.

The thesis argues for two coils. The fast control coil must reach 95 % of
its current within 30 ms, and all coils together must give the ≈ 220 kA/m
blocking field. The shipped config adds ≤ 40 W and a 50 mm outer radius.

With a supply of fixed voltage the time constant is τ = L/R ≈ k·(NI)²/P,
where k is the inductance per turn² of the magnetic circuit. A coil with
enough ampere-turns for the blocking field, within the power limit, is
therefore too slow. A coil fast enough gives too little field. Two coils
separate the jobs.

The poles start at the thesis' 16 mm. They are the active length that makes
the blocking ΔP, which neither requirement guards. With 8 mm poles a single
coil meets all four requirements, but at half the blocking ΔP.

The tables are coarse (4 currents per coil, 0 A on the grid) and the grid is
h_max 2 mm. That moves t95 and the field by < 1 %, against the default
settings.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest
import shipped
import yaml
from fresh import in_fresh_process, optimisation_with_calls

from mrvalve.base.errors import ConfigError
from mrvalve.design.parser import load_design
from mrvalve.plots.optimise import write_optimisation_figures
from mrvalve.studies.optimise import (
    coils_for,
    de_settings,
    dominates,
    load_study,
    run_optimisation,
    summary_text,
    table_currents,
)
from mrvalve.studies.point import evaluate_point

DUAL = shipped.DUAL
WIRES = [0.2, 0.25, 0.315, 0.4]
THESIS_OPTIMISE = {
    "variables": {
        "geometry.pole_length": {"min": 16, "max": 24},
        "geometry.window_depth": {"min": 5, "max": 10},
        "coils[{k}].turns": {"min": 50, "max": 400, "integer": True},
        "coils[{k}].wire.diameter_mm": {"choices": WIRES},
    },
    "objectives": {"score": "max"},
}


def write_config(folder: Path, optimise: dict | None = None, **sections) -> Path:
    """The dual-coil valve with its thesis requirements, a coarse grid, and an optimise section."""
    raw = yaml.safe_load(DUAL.read_text(encoding="utf-8"))
    raw["solver"] = {"h_max": 2.0}
    raw["tables"] = {"currents": {"small": {"min": -0.15, "max": 0.6, "steps": 4},
                                  "large": {"min": -0.3, "max": 1.2, "steps": 4}}}
    raw.update(sections)
    raw["optimise"] = THESIS_OPTIMISE if optimise is None else optimise
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "valve.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def thesis_config(tmp_path_factory) -> Path:
    return write_config(tmp_path_factory.mktemp("thesis"))


@pytest.fixture(scope="module")
def one_coil(thesis_config, tmp_path_factory):
    return run_optimisation(thesis_config, 1, tmp_path_factory.mktemp("one"), budget=40, seed=0, jobs=2)


@pytest.fixture(scope="module")
def two_coils(thesis_config, tmp_path_factory):
    return run_optimisation(thesis_config, 2, tmp_path_factory.mktemp("two"), budget=60, seed=0, jobs=2)


# -- the thesis' design argument -------------------------------------------------------------
@pytest.mark.slow
def test_one_coil_cannot_be_both_fast_and_strong(one_coil):
    r = one_coil
    assert not r.feasible and r.best.score < 0
    assert r.first_feasible_at is None
    assert r.binding is not None and r.binding_margin == pytest.approx(r.best.score)
    assert r.binding_margin < 0
    # the dual-coil requirements now apply to the single coil: its response, and its own state
    kinds = {req["kind"]: req for req in r.requirements}
    assert "small coil 95 %" in kinds["response_t95"]["description"]
    assert kinds["gap_field"]["description"].endswith("state small")
    assert kinds["power"]["description"].endswith("state small")
    report = Path(r.out_dir, "report.md").read_text(encoding="utf-8")
    assert "No feasible design exists within the bounds" in report
    assert "No feasible design exists within the bounds" in summary_text(r) and "FAIL" in summary_text(r)
    assert r.binding.split(" (")[0].replace("|", "\\|") in report


@pytest.mark.slow
def test_two_coils_separate_the_jobs(two_coils):
    r = two_coils
    assert r.feasible and r.best.score >= 0
    f = r.best.figures
    assert f["step_small.current_t95_ms"] <= 30.0  # the shipped 200-turn coil needs ≈ 58 ms
    assert r.best_params["coils[0].turns"] < 200
    assert f["all.gap_H_kApm"] >= 220.0
    assert f["small.gap_H_kApm"] < 220.0  # the fast coil alone is too weak to block
    assert f["all.power_W"] <= 40.0
    assert r.history[-1][1] == pytest.approx(r.best.score)
    assert all(b >= a for (_, a), (_, b) in zip(r.history, r.history[1:], strict=False))


@pytest.mark.slow
def test_best_yaml_is_a_complete_config_that_reproduces_the_score(two_coils):
    path = Path(two_coils.files["best"])
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# Best design of `mrvalve optimise")
    raw = yaml.safe_load(text)
    assert "optimise" not in raw
    design = load_design(path)
    assert [c.name for c in design.geometry.coils] == ["small", "large"]
    again = evaluate_point(raw, {}, Path(two_coils.out_dir) / "cache")
    assert again.table_cached
    assert again.score == pytest.approx(two_coils.best.score, abs=1e-12)


@pytest.mark.slow
def test_run_files(two_coils):
    out = Path(two_coils.out_dir)
    assert set(two_coils.files) == {"best", "report", "report_json", "history"}
    drawn = write_optimisation_figures(two_coils, out)  # the figures are the caller's (mrvalve optimise)
    assert set(drawn.files) == {"best", "report", "report_json", "history", "convergence"}
    for name in ("best.yaml", "report.md", "report.json", "history.csv", "convergence.png"):
        assert (out / name).stat().st_size > 0, name
    rows = list(csv.DictReader((out / "history.csv").open(encoding="utf-8")))
    assert len(rows) == two_coils.n_evaluations
    data = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert data["feasible"] is True and data["n_evaluations"] == two_coils.n_evaluations
    assert len(data["history"]) == two_coils.n_evaluations
    assert (out / "cache" / "tables").is_dir()


# -- the search ----------------------------------------------------------------------------------
@pytest.mark.slow
def test_same_seed_gives_the_same_run_with_one_and_two_jobs_bit_for_bit(one_coil, thesis_config, tmp_path):
    again, calls = in_fresh_process(optimisation_with_calls, thesis_config, 1, tmp_path, budget=40, seed=0, jobs=1)
    assert [e.params for e in again.evaluations] == [e.params for e in one_coil.evaluations]
    assert again.history == one_coil.history  # every evaluation pins BLAS to one thread, here as in the workers
    assert again.best_params == one_coil.best_params
    first = Path(one_coil.out_dir)
    for name in ("history.csv", "best.yaml"):
        assert (tmp_path / name).read_bytes() == (first / name).read_bytes(), name
    assert calls[0] == (0, de_settings(40, 4)[2])
    assert calls[-1] == (again.n_evaluations, again.n_evaluations)
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)


@pytest.mark.slow
def test_integer_turns_stay_integer_and_wires_come_from_the_list(one_coil, two_coils):
    for run in (one_coil, two_coils):
        for e in run.evaluations:
            for key, value in e.params.items():
                if key.endswith(".turns"):
                    assert type(value) is int and 50 <= value <= 400
                elif key.endswith(".diameter_mm"):
                    assert value in WIRES
                else:
                    assert isinstance(value, float)
    assert set(two_coils.best_params) == {"geometry.pole_length", "geometry.window_depth", "coils[0].turns",
                                          "coils[1].turns", "coils[0].wire.diameter_mm",
                                          "coils[1].wire.diameter_mm"}


@pytest.mark.slow
def test_pareto_set_is_mutually_non_dominated(tmp_path):
    """Two objectives on one coil: fast against strong. The objectives name the dual-coil columns;
    with --coils 1, ``all.`` becomes the coil's own state."""
    config = write_config(tmp_path, {**THESIS_OPTIMISE, "objectives": {"step_small.current_t95_ms": "min",
                                                                       "all.gap_H_kApm": "max"}},
                          requirements=[{"kind": "gap_field", "state": "all", "min_kApm": 100},
                                        {"kind": "power", "state": "all", "max_W": 40}])
    r = run_optimisation(config, 1, tmp_path / "out", budget=24, seed=1, jobs=2)
    assert r.method == "nsga2" and r.n_evaluations >= 24
    assert r.pareto
    columns = ["step_small.current_t95_ms", "small.gap_H_kApm"]
    assert all(set(m.objectives) == set(columns) and m.result.feasible for m in r.pareto)
    vectors = [(m.objectives[columns[0]], -m.objectives[columns[1]]) for m in r.pareto]
    assert not any(dominates(a, b) for a in vectors for b in vectors)
    feasible = [(e.figures[columns[0]], -e.figures[columns[1]]) for e in r.evaluations if e.feasible]
    assert all(not any(dominates(f, v) for f in feasible) for v in vectors)  # nothing evaluated beats them
    write_optimisation_figures(r, tmp_path / "out")
    assert (tmp_path / "out" / "pareto.png").stat().st_size > 0
    assert "## Pareto set" in (tmp_path / "out" / "report.md").read_text(encoding="utf-8")


def test_de_budget():
    assert de_settings(60, 6) == (1, 9, 60)
    multiplier, maxiter, planned = de_settings(2000, 6)
    assert multiplier * 6 * (maxiter + 1) == planned <= 2000 and maxiter >= 9
    with pytest.raises(ConfigError) as exc:
        de_settings(3, 6)
    assert exc.value.key == "--budget"


# -- --coils N and the table grid ----------------------------------------------------------------
def dual_raw() -> dict:
    return yaml.safe_load(DUAL.read_text(encoding="utf-8"))


def test_one_coil_takes_over_the_requirements_of_both():
    raw, coil_map, state_map = coils_for(dual_raw(), 1)
    assert [c["name"] for c in raw["coils"]] == ["small"]
    assert coil_map == {"small": "small", "large": "small"}
    reqs = {r["kind"]: r for r in raw["requirements"]}
    assert reqs["response_t95"]["coil"] == "small"
    assert reqs["gap_field"]["state"] == "small" and reqs["power"]["state"] == "small"
    assert state_map["all"] == "small"


def test_more_coils_replicate_the_last_one_and_templates_replace_them():
    raw = dual_raw()
    raw["tables"] = {"currents": {"small": {"max": 0.6, "steps": 4}, "large": {"max": 1.2, "steps": 5}}}
    three, coil_map, _ = coils_for(raw, 3)
    assert [c["name"] for c in three["coils"]] == ["small", "large", "coil3"]
    assert three["coils"][2]["turns"] == raw["coils"][1]["turns"]
    assert three["tables"]["currents"]["coil3"] == raw["tables"]["currents"]["large"]
    assert {r.get("state") for r in three["requirements"]} >= {"all"}
    same, _, _ = coils_for(raw, 2)
    assert same == raw
    template = {"name": "only", "turns": 100, "wire": {"diameter_mm": 0.315}, "supply": {"voltage": 12}}
    single, coil_map, _ = coils_for(raw, 1, [template])
    assert [c["name"] for c in single["coils"]] == ["only"]
    assert next(r for r in single["requirements"] if r["kind"] == "response_t95")["coil"] == "only"
    assert set(single["tables"]["currents"]) == {"only"}


def test_table_axes_span_each_designs_currents():
    raw = dual_raw()
    raw["coils"][0]["turns"] = 60  # a fast, strong control coil drives the large one backwards
    from mrvalve.design.parser import design_from_dict

    design = design_from_dict(raw)
    axes = table_currents(raw, design)
    for coil in design.geometry.coils:
        axis = axes[coil.name]
        assert 0.0 in axis and axis[-1] == coil.operating_current and len(axis) == 11
    small, large = design.geometry.coils
    reverse_turns = small.windings[0].turns * small.operating_current
    assert -axes["large"][0] * large.windings[0].turns >= reverse_turns
    one, _, _ = coils_for(raw, 1)
    assert min(table_currents(one, design_from_dict(one))["small"]) == 0.0


# -- config errors -------------------------------------------------------------------------------
BAD = [
    ({"variables": {"geometry.pole_length": {"min": 20, "max": 10}}}, "optimise.variables.geometry.pole_length.max"),
    ({"variables": {"geometry.pole_length": {"min": 8, "max": 24, "step": 1}}},
     "optimise.variables.geometry.pole_length.step"),
    ({"variables": {"geometry.pole_lenght": {"min": 8, "max": 24}}}, "optimise.variables.geometry.pole_lenght"),
    ({"variables": {"coils[2].turns": {"min": 50, "max": 400}}}, "optimise.variables.coils[2].turns"),
    ({"variables": {"coils[{k}].wire.diameter_mm": {"choices": []}}},
     "optimise.variables.coils[{k}].wire.diameter_mm.choices"),
    ({"variables": {"coils[{n}].turns": {"min": 50, "max": 400}}}, "optimise.variables.coils[{n}].turns"),
    ({"variables": {"geometry.gap": {"min": 0.4, "max": 1.2, "integer": "yes"}}},
     "optimise.variables.geometry.gap.integer"),
    ({"variables": {}}, "optimise.variables"),
    ({"variables": {"geometry.gap": {"min": 0.4, "max": 1.2}}, "objectives": {"score": "min"}},
     "optimise.objectives.score"),
    ({"variables": {"geometry.gap": {"min": 0.4, "max": 1.2}}, "objectives": {"score": "maximise"}},
     "optimise.objectives.score"),
    ({"variabels": {}}, "optimise.variabels"),
]


@pytest.mark.parametrize(("optimise", "key"), BAD, ids=[key for _, key in BAD])
def test_bad_optimise_section_names_the_key(tmp_path, optimise, key):
    config = write_config(tmp_path, optimise)
    with pytest.raises(ConfigError) as exc:
        run_optimisation(config, 2, tmp_path / "out", budget=10)
    assert exc.value.key == key
    assert str(exc.value).startswith(f"{config}:")  # file and line


def test_missing_section_and_bad_coil_count(tmp_path):
    path = tmp_path / "plain.yaml"
    path.write_text(DUAL.read_text(encoding="utf-8"), encoding="utf-8")
    with pytest.raises(ConfigError) as exc:
        load_study(path, 2, tmp_path)
    assert exc.value.key == "optimise"
    with pytest.raises(ConfigError) as exc:
        load_study(write_config(tmp_path), 0, tmp_path)
    assert exc.value.key == "--coils"


@pytest.mark.parametrize(("option", "kwargs"), [
    ("--jobs", {"jobs": 0}), ("--jobs", {"jobs": -2}), ("--jobs", {"jobs": 1.5}), ("--budget", {"budget": 0}),
    ("--budget", {"budget": -5}), ("--coils", {"coils": 0}), ("--coils", {"coils": -1}), ("--seed", {"seed": -1}),
    ("--seed", {"seed": 1.5}),
])
def test_bad_run_settings_are_one_clear_error(tmp_path, option, kwargs):
    config = write_config(tmp_path)
    args = {"coils": 2, "budget": 12, **kwargs}
    with pytest.raises(ConfigError) as exc:
        run_optimisation(config, args.pop("coils"), tmp_path / "out", **args)
    assert exc.value.key == option and "whole number" in str(exc.value)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("sections", "key"), [
    ({"tables": {"currents": {}, "step": 4}}, "tables.step"),
    ({"hydraulics": {"model": "bingham", "c": "nonsense"}}, "hydraulics.c"),
    ({"requirements": [{"kind": "gap_field", "state": "nope", "min_kApm": 220}]}, "requirements[0].state"),
])
def test_a_setting_wrong_for_every_design_fails_before_the_search(tmp_path, sections, key):
    config = write_config(tmp_path, **sections)
    with pytest.raises(ConfigError) as exc:
        run_optimisation(config, 2, tmp_path / "out", budget=12)
    assert exc.value.key == key
    assert str(exc.value).startswith(f"{config}:") and exc.value.where.split(":")[-1].isdigit()


def test_an_objective_that_is_no_figure_is_named(tmp_path):
    config = write_config(tmp_path, {**THESIS_OPTIMISE, "objectives": {"small.nonsense": "min",
                                                                       "score": "max"}})
    with pytest.raises(ConfigError) as exc:
        run_optimisation(config, 1, tmp_path / "out", budget=8)
    assert exc.value.key == "optimise.objectives.small.nonsense"
    assert "is not a figure" in str(exc.value)


def test_a_wire_size_variable_replaces_the_gauge_and_template_parameters_may_be_added(tmp_path):
    optimise = {"variables": {"coils[{k}].wire.diameter_mm": {"choices": WIRES},
                              "geometry.core_overhang": {"min": 0, "max": 5}}}
    config = write_config(tmp_path, optimise, coils=[
        {"name": "small", "turns": 80, "wire": {"diameter_mm": 0.2}, "supply": {"voltage": 12}},
        {"name": "large", "turns": 300, "wire": {"awg": 26}, "supply": {"voltage": 12}}])
    study = load_study(config, 2, tmp_path / "cache")
    assert study.raw["coils"][1]["wire"] == {}
    assert [v.key for v in study.spec.variables] == ["coils[0].wire.diameter_mm", "coils[1].wire.diameter_mm",
                                                     "geometry.core_overhang"]
    assert study.start() is None  # the large coil's size is not among the choices, so no start point
