"""The thesis' ride argument (§7.2–7.3) on the shipped strut: passive settings and skyhook, thesis valve and 10 %.

Run: python benchmarks/ride_study.py [--road D] [--speed 50] [--duration 20] [--seed 1]
On configs/system/mr4s4.yaml with its committed table, over an ISO 8608 road
(the stand-in for the thesis' measured Belgian paving), it prints the Wb RMS
(BS 6841, m/s²) of the sprung mass for the passive settings soft_0, soft_100,
medium_0, hard_0 and lock, and for skyhook on soft_0 at three gains with no
delay and with 10 / 30 ms delay; once with the valve as designed and once
with its ΔP scaled to 10 % (`strut.valve_dp_scale: 0.1`, the thesis' Figs.
7.11 and 7.16). Then soft_0's Wb RMS and largest travel against the valve's
ΔP scale. Each figure carries its estimated integration error (the difference
to a run at ten times the tolerance, `ride_with_error`); a case whose runs do
not converge (a chaotic one) prints "n.c.". The README's ride tables are this
script's output.
"""

from __future__ import annotations

import argparse
import copy
from pathlib import Path

import mrvalve
from mrvalve.case import case_of
from mrvalve.system.quarter_car import ride_case, ride_with_error
from mrvalve.system.roads import iso8608_road

ROOT = Path(__file__).resolve().parents[1]
PASSIVE = ("soft_0", "soft_100", "medium_0", "hard_0", "lock")
GAINS = (2000.0, 5000.0, 20000.0)  # N·s/m
DELAYS = (0.0, 0.010, 0.030)  # s
SCALES = (1.0, 0.8, 0.6, 0.4, 0.2, 0.1)  # of the valve's ΔP, for soft_0


def scaled(design, scale: float):
    """The design with its strut's valve ΔP scaled (the thesis' 10 % valve)."""
    raw = copy.deepcopy(design.raw)
    raw.setdefault("strut", {})["valve_dp_scale"] = scale
    return mrvalve.design_from_dict(raw, source=design.source)


def figures(design, table, road, setting: str, gain: float | None = None, delay: float = 0.0):
    """(figures, errors) of one case, with the integration error estimate."""
    case = case_of(design, system=True, ride=False)
    law, vehicle, control = ride_case(design, table, case.system, case.evaluation, setting, gain, delay)
    _, f, e = ride_with_error(law, vehicle, road, control)
    return f, e


def cell(result, name: str = "wb_rms", scale: float = 1.0, digits: int = 3) -> str:
    f, e = result
    if not e.converged:
        return f"n.c. ({getattr(f, name) * scale:.{digits}f}?)"
    return f"{getattr(f, name) * scale:.{digits}f} ±{100 * e.relative[name]:.1g} %"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--road", default="D")
    parser.add_argument("--speed", type=float, default=50.0, help="km/h")
    parser.add_argument("--duration", type=float, default=20.0, help="s")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    base = mrvalve.load_design(ROOT / "configs" / "system" / "mr4s4.yaml")
    table = mrvalve.load_table(ROOT / "results" / "dual_coil_120")
    road = iso8608_road(args.road, speed=args.speed / 3.6, duration=args.duration, seed=args.seed)
    print(f"Wb RMS (m/s²), {road.name}, {args.duration:g} s\n")
    header = [*PASSIVE, *(f"skyhook {g:g}" for g in GAINS), *(f"skyhook {GAINS[1]:g}, {d * 1e3:g} ms"
                                                             for d in DELAYS[1:])]
    print("| valve | " + " | ".join(header) + " |\n|---|" + "---:|" * len(header))
    for label, scale in (("as designed", 1.0), ("ΔP × 0.1", 0.1)):
        design = scaled(base, scale)
        row = [figures(design, table, road, s) for s in PASSIVE]
        row += [figures(design, table, road, "soft_0", g) for g in GAINS]
        row += [figures(design, table, road, "soft_0", GAINS[1], d) for d in DELAYS[1:]]
        print(f"| {label} | " + " | ".join(cell(v) for v in row) + " |", flush=True)
    print("\nsoft_0 against the valve's ΔP scale\n\n| ΔP scale | Wb RMS (m/s²) | travel max (mm) | stop contacts |"
          "\n|---:|---:|---:|---:|")
    for scale in SCALES:
        result = figures(scaled(base, scale), table, road, "soft_0")
        print(f"| {scale:g} | {cell(result)} | {cell(result, 'travel_max', 1e3, 0)} | {result[0].stop_contacts} |",
              flush=True)


if __name__ == "__main__":
    main()
