"""Time to build the 11 × 11 dual-coil lookup table on the built-in solver, warm vs cold.

Run: python benchmarks/bench_tables.py [CONFIG]
Warm: each point starts from its neighbour's ψ and reuses its factorisation
as the preconditioner (serpentine order). Cold: every point from zero.
"""

from __future__ import annotations

import sys
import time

from mrvalve import build_table, load_design
from mrvalve.magnetics.fd import prepare


def main(config: str = "configs/dual_coil_051.yaml") -> None:
    design = load_design(config)
    t0 = time.perf_counter()
    model = prepare(design.geometry, design.materials, design.settings)
    t_prep = time.perf_counter() - t0
    times = {}
    for warm in (True, False):
        t0 = time.perf_counter()
        table = build_table(design, model.solve, warm=warm)
        times[warm] = time.perf_counter() - t0
    n = 1
    for axis in table.axes:
        n *= len(axis)
    dims = " × ".join(str(len(a)) for a in table.axes)
    print(f"{design.name}: {dims} table ({n} solves), grid set-up {t_prep:.2f} s")
    print(f"  warm starts: {times[True]:6.2f} s  ({times[True] / n * 1e3:.0f} ms per point)")
    print(f"  cold starts: {times[False]:6.2f} s  ({times[False] / n * 1e3:.0f} ms per point)")
    print(f"  speed-up from warm starts: {times[False] / times[True]:.2f}×")


if __name__ == "__main__":
    main(*sys.argv[1:])
