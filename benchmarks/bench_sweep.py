"""Throughput of a 100-point sweep of the dual-coil valve with 1 and 2 local jobs.

Run: python benchmarks/bench_sweep.py [--jobs 1 2] [--out DIR]

The sweep is 25 geometries (gap 0.45 … 0.65 mm × core radius 25 … 29 mm)
× 4 fluid/hydraulics variants (yield stress saturating at 35 or 45 kPa ×
blocking flow 0.005 or 0.01 L/s): 100 rows, 25 distinct lookup tables.
To keep the run within a few minutes on a 2-core machine, the tables use a
reduced 6 × 6 current grid (−0.2 … 0.7 A × −0.35 … 1.45 A, which covers every
geometry's 12 V currents) instead of the default 11 × 11.

A third run, the 25 geometries with one variant each (25 rows, 25 tables),
shows how the cost grows with rows once the geometries are fixed. The
per-point times in the point files split the cost into building a table and
evaluating a row.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import yaml

from mrvalve.studies.sweep import SweepResult, run_sweep

DUAL = Path(__file__).parent.parent / "configs" / "dual_coil_051.yaml"
GEOMETRY = {"geometry.gap": [0.45, 0.5, 0.55, 0.6, 0.65], "geometry.core_radius": [25, 26, 27, 28, 29]}
VARIANTS = {"fluid.yield_stress.saturate_at": [35000, 45000], "hydraulics.blocking_flow_lps": [0.005, 0.01]}
REDUCED_GRID = {"currents": {"small": {"min": -0.2, "max": 0.7, "steps": 6},
                             "large": {"min": -0.35, "max": 1.45, "steps": 6}}}


def bench_config(folder: Path, variants: bool = True) -> Path:
    """The dual-coil config with the reduced table grid and the benchmark's sweep section."""
    raw = yaml.safe_load(DUAL.read_text(encoding="utf-8"))
    raw["tables"] = REDUCED_GRID
    parameters = {**GEOMETRY, **(VARIANTS if variants else {})}
    raw["sweep"] = {"mode": "grid", "parameters": parameters, "best": 5}
    path = folder / ("bench_sweep.yaml" if variants else "bench_sweep_geometries.yaml")
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding="utf-8")
    return path


def point_seconds(out: Path, key: str = "seconds") -> tuple[list[float], list[float]]:
    """Per-point times (s; `key` "seconds" for wall, "cpu_seconds" for CPU) of the points that built
    their table and of those that reused one."""
    built, reused = [], []
    for path in (out / "points").glob("*.json"):
        record = json.loads(path.read_text(encoding="utf-8"))
        if record["magnetics_hash"]:
            (reused if record["table_cached"] else built).append(record[key])
    return built, reused


def report(label: str, result: SweepResult) -> dict[str, float]:
    built, reused = point_seconds(result.out_dir)
    wall, cpu = sum(built + reused), sum(sum(point_seconds(result.out_dir, "cpu_seconds"), []))
    rate = 60.0 * result.n_points / result.wall_time
    t_eval = statistics.mean(reused) if reused else float("nan")
    t_table = statistics.mean(built) - t_eval if built and reused else float("nan")
    print(f"{label}: {result.n_points} points in {result.wall_time:6.1f} s = {rate:5.1f} designs/min; "
          f"tables built {result.tables_built}, reused {result.tables_reused}; "
          f"{result.n_feasible} feasible, {result.n_failed} failed")
    if built and reused:
        print(f"    per point: table {t_table:.2f} s + evaluation {t_eval:.2f} s "
              f"(a point that builds its table: {statistics.mean(built):.2f} s)")
    print(f"    CPU / wall time of the points: {cpu / wall:.0%} (below ~95 %: other work shared the cores)")
    return {"wall": result.wall_time, "t_table": t_table, "t_eval": t_eval}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--out", type=Path, default=None, help="keep the sweeps here (default: a temp folder)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        config = bench_config(folder)
        stamp = time.strftime("%H%M%S")
        figures = {}
        for jobs in args.jobs:
            result = run_sweep(config, folder / f"sweep_{stamp}_jobs{jobs}", jobs=jobs)
            figures[jobs] = report(f"100 points, jobs={jobs}", result)
        single = run_sweep(bench_config(folder, variants=False), folder / f"sweep_{stamp}_geometries",
                           jobs=args.jobs[0])
        base = report(f" 25 points (one per geometry), jobs={args.jobs[0]}", single)
        _scaling(figures[args.jobs[0]], base, args.jobs)
        if len(args.jobs) > 1:
            a, b = args.jobs[:2]
            print(f"speed-up jobs={b} over jobs={a}: {figures[a]['wall'] / figures[b]['wall']:.2f}×")


def _scaling(full: dict[str, float], single: dict[str, float], jobs: list[int]) -> None:
    """Rows ×4 at fixed geometries, and what 100 distinct geometries would cost by the per-point split."""
    print(f"rows ×4 with the same 25 geometries (jobs={jobs[0]}): time ×{full['wall'] / single['wall']:.2f}")
    if full["t_table"] == full["t_table"]:  # not NaN
        done = 25 * full["t_table"] + 100 * full["t_eval"]  # the work of this sweep, s
        distinct = 100 * (full["t_table"] + full["t_eval"])  # 100 rows, 100 tables
        print(f"100 distinct geometries would take about {full['wall'] * distinct / done:.0f} s at jobs={jobs[0]} "
              f"(×{distinct / done:.2f} the work); this sweep took {full['wall']:.0f} s")


if __name__ == "__main__":
    main()
