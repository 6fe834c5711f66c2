"""Wall time of a 100 ms switch-on transient of the dual-coil valve at the default grid.

Run: python benchmarks/bench_transient.py [CONFIG] [DURATION_S] [STEPS]
Prints, for each coil stepped alone to its supply voltage and for all coils
together: the grid, time steps, Newton iterations, LU factorisations, the
best-of-3 wall time (setup, stepping and post-processing: gap |H| and field
ΔP at every step), and the 63 % / 95 % times the run reached.
"""

from __future__ import annotations

import sys
import time

from mrvalve import eddy_current_model, load_design
from mrvalve.magnetics.transient import DEFAULT_STEPS


def _ms(t: float) -> str:
    return f"{t * 1e3:.3g}" if t == t else "-"


def main(config: str = "configs/dual_coil_051.yaml", duration: str = "0.1", steps: str = str(DEFAULT_STEPS)) -> None:
    design = load_design(config)
    t0 = time.perf_counter()
    model = eddy_current_model(design, conductivity={})
    t_setup = time.perf_counter() - t0
    drives = [(c.name, {c.name: c.supply_voltage}) for c in design.geometry.coils if c.supply_voltage]
    if len(drives) > 1:
        drives.append(("all", {n: v for _, d in drives for n, v in d.items()}))
    print(f"{design.name}: {float(duration) * 1e3:g} ms switch-on, grid {model.fd.grid.shape[0]}×"
          f"{model.fd.grid.shape[1]} nodes ({len(model.fd.system.free)} unknowns), setup {t_setup:.3f} s")
    print("step    steps  Newton  LU  wall (s)  current t63/t95 (ms)  field t63/t95 (ms)  ΔP t63/t95 (ms)")
    for name, voltages in drives:
        best, run = float("inf"), None
        for _ in range(3):
            run = model.step(voltages, float(duration), steps=int(steps))
            best = min(best, run.wall_time)
        current = [run.times[f"current.{n}"] for n in voltages]
        slowest = max(current, key=lambda t: (t[0] == t[0], t[0]))
        print(f"{name:<7} {run.steps:>5}  {run.newton_iterations:>6}  {run.factorisations:>2}  {best:>8.2f}"
              f"  {_ms(slowest[0]):>9} / {_ms(slowest[1]):<9}  {_ms(run.times['field'][0]):>8} / "
              f"{_ms(run.times['field'][1]):<8} {_ms(run.times['pressure'][0]):>6} / {_ms(run.times['pressure'][1])}")


if __name__ == "__main__":
    main(*sys.argv[1:])
