"""Lookup tables: grid, warm starts, interpolation, files and the drift check."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shipped
import yaml
from typer.testing import CliRunner

from mrvalve.base.errors import MrvalveError
from mrvalve.cli import app
from mrvalve.design.parser import design_from_dict, load_design
from mrvalve.magnetics.fd import prepare
from mrvalve.tables.build import build_table, serpentine
from mrvalve.tables.grid import current_axes
from mrvalve.tables.store import compare_tables, load_table, save_table

DUAL = str(shipped.CONFIGS / "dual_coil_051.yaml")


def _small_grid_design(steps=(3, 3)):
    raw = yaml.safe_load(Path(DUAL).read_text(encoding="utf-8"))
    raw["tables"] = {"currents": {"small": {"max": 0.6, "steps": steps[0]}, "large": {"max": 1.2, "steps": steps[1]}}}
    return design_from_dict(raw)


@pytest.fixture(scope="module")
def built():
    design = _small_grid_design()
    model = prepare(design.geometry, design.materials, design.settings)
    return design, model, build_table(design, model.solve)


def test_serpentine_visits_every_point_once_through_neighbours():
    order = serpentine((3, 4, 2))
    assert sorted(order) == sorted(np.ndindex(3, 4, 2))
    steps = [np.abs(np.subtract(a, b)).sum() for a, b in zip(order[:-1], order[1:], strict=True)]
    assert max(steps) == 1


def test_table_points_equal_direct_solves_and_interpolate_linearly(built):
    design, model, table = built
    assert table.shape == (3, 3)
    direct = model.solve([0.3, 1.2])
    assert table.interpolate("gap.mean_H", [0.3, 1.2]) == pytest.approx(direct.probe("gap").mean_h, rel=1e-6)
    assert table.interpolate("large.flux_linkage", {"small": 0.3, "large": 1.2}) == pytest.approx(
        direct.flux_linkage[1], rel=1e-6)
    # halfway between grid points the value is the mean of the neighbours (multilinear)
    mid = table.interpolate("small.flux_linkage", [0.15, 0.0])
    ends = [table.interpolate("small.flux_linkage", [i, 0.0]) for i in (0.0, 0.3)]
    assert mid == pytest.approx(np.mean(ends), rel=1e-12)
    z, h = table.profile("gap", [0.3, 0.6])
    assert len(z) == h.shape[-1]


def test_interpolation_outside_the_grid_is_a_clear_error(built):
    _, _, table = built
    with pytest.raises(MrvalveError, match=r"coil 'large'.*outside the table \(0 … 1.2 A\)"):
        table.interpolate("gap.mean_H", [0.3, 1.5])
    with pytest.raises(MrvalveError, match="no quantity"):
        table.interpolate("gap.nonsense", [0.3, 0.5])


def test_warm_start_gives_the_cold_result(built):
    design, model, table = built
    cold = build_table(design, model.solve, warm=False)
    assert compare_tables(table, cold, rtol=1e-6) == []


def test_files_round_trip_and_drift_is_named(built, tmp_path):
    design, _, table = built
    save_table(table, tmp_path)
    assert {p.name for p in tmp_path.iterdir()} == {"table.csv", "profile_gap.csv", "table.json", "meta.yaml"}
    again = load_table(tmp_path)
    assert compare_tables(again, table, rtol=1e-12) == []
    header = (tmp_path / "table.csv").read_text().splitlines()[0]
    assert header.startswith("I_small_A,I_large_A,")
    meta = yaml.safe_load((tmp_path / "meta.yaml").read_text())
    assert meta["config_hash"] == design.config_hash and meta["backend"] == "fe" and "date" in meta
    assert meta["magnetics_hash"] == design.magnetics_hash

    data = json.loads((tmp_path / "table.json").read_text())
    data["quantities"]["gap.mean_H"][2][1] *= 1.01
    (tmp_path / "table.json").write_text(json.dumps(data))
    diffs = compare_tables(load_table(tmp_path), table)
    assert len(diffs) == 1
    assert diffs[0].startswith("gap.mean_H at I_small=0.6 A, I_large=0.6 A: committed")


def test_cli_check_passes_on_its_own_table_and_fails_on_drift(tmp_path):
    raw = yaml.safe_load(Path(DUAL).read_text(encoding="utf-8"))
    raw["tables"] = {"currents": {"small": [0.0, 0.5], "large": [0.0, 1.0]}}
    cfg = tmp_path / "valve.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    out = tmp_path / "tab"
    runner = CliRunner()
    assert runner.invoke(app, ["tables", str(cfg), "--out", str(out)]).exit_code == 0
    meta = yaml.safe_load((out / "meta.yaml").read_text())
    meta["date"] = "1999-01-01T00:00:00+00:00"  # the date never makes --check fail
    (out / "meta.yaml").write_text(yaml.safe_dump(meta))
    ok = runner.invoke(app, ["tables", str(cfg), "--out", str(out), "--check"])
    assert ok.exit_code == 0, ok.output
    data = json.loads((out / "table.json").read_text())
    data["quantities"]["large.L_secant"][1][1] *= 0.9
    (out / "table.json").write_text(json.dumps(data))
    bad = runner.invoke(app, ["tables", str(cfg), "--out", str(out), "--check"])
    assert bad.exit_code == 1
    assert "large.L_secant at I_small=0.5 A, I_large=1 A" in bad.output


def test_current_axes_from_config():
    design = _small_grid_design((4, 2))
    small, large = current_axes(design)
    assert np.allclose(small, [0, 0.2, 0.4, 0.6]) and np.allclose(large, [0, 1.2])
    default = current_axes(load_design(DUAL))
    top = load_design(DUAL).geometry.coils[0].steady_current
    assert len(default[0]) == 11 and default[0][-1] == pytest.approx(top) and default[0][0] == pytest.approx(-top / 4)
    assert 0.0 in default[0]  # the off state is a grid point
    raw = yaml.safe_load(Path(DUAL).read_text(encoding="utf-8"))
    raw["tables"] = {"currents": {"small": [0.0, 0.5, 0.2]}}
    with pytest.raises(MrvalveError, match=r"tables.currents.small: .*strictly increasing"):
        current_axes(design_from_dict(raw))
    raw["tables"] = {"currents": {"tiny": [0.0, 0.5]}}
    with pytest.raises(MrvalveError, match=r"tables.currents.tiny: no coil named 'tiny'"):
        current_axes(design_from_dict(raw))


@pytest.mark.slow
def test_mixed_sign_warm_started_table_converges():
    """Regression: at round-off the kinks of the tabulated ν(B²) made warm-started Newton cycle
    (relative residual stuck at 4e-7) at (−0.135, 0.726) A on this grid."""
    design = load_design(DUAL)
    model = prepare(design.geometry, design.materials, design.settings)
    axes = (np.linspace(-0.45, 0.6, 11), np.linspace(-0.45, 1.23, 11))
    table = build_table(design, model.solve, axes=axes)
    assert np.all(np.isfinite(table.quantities["gap.mean_H"]))
