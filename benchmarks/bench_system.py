"""Speed of the system level: the strut's characterisation and the quarter car on a road.

Run: python benchmarks/bench_system.py [--repeats 3]
On configs/system/mr4s4.yaml with its committed table (results/dual_coil_120),
BLAS on one thread, it prints the best of `repeats` wall times of:
- building the strut's valve map (the evaluator's ΔP(q, I) inverted) for all 14 settings;
- the 14-setting characterisation of thesis §6.4–6.5 (4 velocities, ±40 mm, 3 cycles);
- a 20 s quarter-car run on an ISO 8608 class D road at 50 km/h, 1 kHz output, per setting
  (soft_0, hard_0, lock) and under skyhook with a 10 ms delay (map, valve lag and run included);
- inside an optimiser evaluation of configs/optimise/ride_comfort.yaml (on the table of its own
  current grid, built first and not timed): the evaluator alone, and the system figures (`system_columns`: valve
  map, the 20 s soft_0 ride, the lock figures) that the ride objective adds.
Targets (issue 13): a 20 s run ≤ 2 s on one core, the characterisation ≤ 10 s.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

import mrvalve
from mrvalve.case import case_of
from mrvalve.system.figures import system_columns
from mrvalve.system.quarter_car import ride_for
from mrvalve.system.roads import iso8608_road
from mrvalve.system.settings import SETTING_NAMES, named_setting
from mrvalve.system.spec import system_spec
from mrvalve.system.strut import characterise, strut_valve_map

ROOT = Path(__file__).resolve().parents[1]


def best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    design = mrvalve.load_design(ROOT / "configs" / "system" / "mr4s4.yaml")
    table = mrvalve.load_table(ROOT / "results" / "dual_coil_120")
    system, evaluation = system_spec(design), mrvalve.eval_spec(design)
    spec = system.strut
    settings = [named_setting(design, spec, n) for n in SETTING_NAMES]
    road = iso8608_road("D", speed=50 / 3.6, duration=20.0, seed=1)
    cases = {
        "valve map, 14 settings": lambda: strut_valve_map(design, table, spec, settings, evaluation),
        "characterisation, 14 settings × 4 speeds": lambda: characterise(design, table, spec, settings, evaluation),
        "20 s class D ride, soft_0": lambda: ride_for(design, table, system, evaluation, road, "soft_0"),
        "20 s class D ride, hard_0": lambda: ride_for(design, table, system, evaluation, road, "hard_0"),
        "20 s class D ride, lock": lambda: ride_for(design, table, system, evaluation, road, "lock"),
        "20 s class D ride, skyhook 5000 N·s/m, 10 ms delay": lambda: ride_for(design, table, system, evaluation,
                                                                                road, "soft_0", 5000.0, 0.010),
    }
    ride_design = mrvalve.load_design(ROOT / "configs" / "optimise" / "ride_comfort.yaml")
    ride_table = mrvalve.build_table(ride_design, mrvalve.point_solver(ride_design))  # its own grid
    cases["ride optimiser: the evaluator, one design"] = lambda: mrvalve.evaluate(ride_design, ride_table)
    ride_case = case_of(ride_design)
    cases["ride optimiser: its system figures, one design"] = lambda: system_columns(
        ride_design, ride_table, ride_case.evaluation, ride_case.system, ride_case.ride)
    print(f"| case | wall (best of {args.repeats}, one core) |\n|---|---:|")
    with threadpool_limits(limits=1):
        for name, fn in cases.items():
            print(f"| {name} | {best(fn, args.repeats):.2f} s |", flush=True)


if __name__ == "__main__":
    main()
