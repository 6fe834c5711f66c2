"""Wall time of one nonlinear solve of the dual-coil valve, and how it grows with the grid.

Run: python benchmarks/bench_solve.py [CONFIG]
Prints, per grid (default, 2× and 4× the cells in each direction): nodes,
unknowns, Newton iterations, best-of-5 solve time, and the gap mean |H|
against the finest grid (the discretisation error estimate).
"""

from __future__ import annotations

import sys
import time

from mrvalve import load_design, with_currents
from mrvalve.magnetics.fd import prepare
from mrvalve.magnetics.settings import SolverSettings


def best_time(model, currents, repeats: int = 5):
    best, sol = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = model.solve(currents)
        best = min(best, time.perf_counter() - t0)
    return best, sol


def main(config: str = "configs/dual_coil_051.yaml") -> None:
    design = load_design(config)
    currents = with_currents(design, {})
    rows = []
    for factor in (1, 2, 4):
        settings = SolverSettings(grid=design.settings.grid.refined(factor), newton=design.settings.newton)
        t0 = time.perf_counter()
        model = prepare(design.geometry, design.materials, settings)
        t_prep = time.perf_counter() - t0
        t_solve, sol = best_time(model, currents, 5 if factor < 4 else 2)
        seg = sum(s.mean_h for s in sol.probe("gap").segments) / len(sol.probe("gap").segments)
        rows.append((factor, sol.solver.grid_shape, sol.solver.unknowns, sol.solver.iterations, t_prep, t_solve,
                     sol.probe("gap").mean_h, seg))
    ref_mean, ref_seg = rows[-1][6], rows[-1][7]
    print(f"{design.name}: one nonlinear solve at the operating currents {currents} A")
    print("refine  nodes (nz×nr)  unknowns  Newton  prepare (s)  solve (s)  gap mean |H| (kA/m)  vs 4×"
          "   active mean vs 4×")
    for f, shape, n, it, tp, ts, mean, seg in rows:
        print(f"{f:>5}×  {shape[0]:>5}×{shape[1]:<6}  {n:>8}  {it:>6}  {tp:>11.3f}  {ts:>9.3f}  {mean / 1e3:>19.2f}"
              f"  {mean / ref_mean - 1:+.2%}  {seg / ref_seg - 1:+.2%}")


if __name__ == "__main__":
    main(*sys.argv[1:])
