"""Time to build the 11 × 11 dual-coil lookup table on the built-in solvers (fe, the default, and fd), warm vs cold.

Run: python benchmarks/bench_tables.py [CONFIG]
Warm: each point starts from its neighbour's solution and reuses its factorisation
as the preconditioner (serpentine order). Cold: every point from zero.
Meshing or gridding is timed apart ("set-up").
"""

from __future__ import annotations

import sys
import time

from mrvalve import build_table, load_design
from mrvalve.design.solve import point_solver


def main(config: str = "configs/dual_coil_051.yaml") -> None:
    design = load_design(config)
    for backend in ("fe", "fd"):
        t0 = time.perf_counter()
        solve = point_solver(design, backend)
        t_prep = time.perf_counter() - t0
        times = {}
        for warm in (True, False):
            t0 = time.perf_counter()
            table = build_table(design, solve, warm=warm)
            times[warm] = time.perf_counter() - t0
        n = 1
        for axis in table.axes:
            n *= len(axis)
        dims = " × ".join(str(len(a)) for a in table.axes)
        print(f"{design.name}, {backend}: {dims} table ({n} solves), set-up {t_prep:.2f} s")
        print(f"  warm starts: {times[True]:6.2f} s  ({times[True] / n * 1e3:.0f} ms per point)")
        print(f"  cold starts: {times[False]:6.2f} s  ({times[False] / n * 1e3:.0f} ms per point)")
        print(f"  speed-up from warm starts: {times[False] / times[True]:.2f}×", flush=True)


if __name__ == "__main__":
    main(*sys.argv[1:])
