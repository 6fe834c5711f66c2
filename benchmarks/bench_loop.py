"""The design loop's speed: the thesis optimisations and the README sweep, reference path against fast path.

Run: python benchmarks/bench_loop.py [--cases coils2 coils1 transient sweep] [--jobs 2] [--seed 0]
                                     [--budget 400] [--no-reference] [--out DIR]

- ``coils2`` / ``coils1``: ``mrvalve optimise configs/optimise/dual_coil_thesis.yaml --coils N`` with the
  given seed, budget and jobs. The reference path evaluates every figure of every design on its whole
  table grid (``--all-figures``: what every evaluation cost before the fast path); the fast path
  evaluates what the score reads and confirms the best design with a full evaluation.
- ``transient``: the same two-coil search on ``configs/optimise/dual_coil_transient.yaml``, where the
  small coil's gap-field t95 from the eddy-current response is required (fast path only: the reference,
  the full transient solver for every design, takes hours).
- ``sweep``: ``benchmarks/bench_sweep.py``'s 100-point sweep (25 geometries × 4 fluid variants, 6 × 6
  current grid) with the given jobs; a sweep writes every figure, so it has one path.

It prints one markdown row per run: case, path, evaluations, best score, confirmed score, wall time.
The README's "before" figures are this script's rows on the previous release.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bench_sweep import bench_config

from mrvalve.studies.optimise import OptimisationResult, run_optimisation
from mrvalve.studies.sweep import run_sweep

CONFIGS = Path(__file__).parent.parent / "configs" / "optimise"
OPTIMISATIONS = {"coils2": ("dual_coil_thesis.yaml", 2), "coils1": ("dual_coil_thesis.yaml", 1),
                 "transient": ("dual_coil_transient.yaml", 2)}
HEADER = ("| case | path | evaluations | best score | full evaluation of the best | wall |\n"
          "|---|---|---|---|---|---|")


def optimisation_row(case: str, path: str, result: OptimisationResult, wall: float) -> str:
    verdict = "" if result.feasible else " (infeasible)"
    return (f"| {case} | {path} | {result.n_evaluations} | {result.search_score:+.4f} | "
            f"{result.best.score:+.4f}{verdict} | {wall:.0f} s |")


def run_case(case: str, reference: bool, args: argparse.Namespace, folder: Path) -> str:
    config, coils = OPTIMISATIONS[case]
    start = time.perf_counter()
    result = run_optimisation(CONFIGS / config, coils, folder / f"{case}_{'reference' if reference else 'fast'}",
                              budget=args.budget, seed=args.seed, jobs=args.jobs, all_figures=reference)
    row = optimisation_row(case, "reference (all figures)" if reference else "fast", result,
                           time.perf_counter() - start)
    print(row, flush=True)
    return row


def sweep_row(args: argparse.Namespace, folder: Path) -> str:
    start = time.perf_counter()
    result = run_sweep(bench_config(folder), folder / "sweep", jobs=args.jobs)
    wall = time.perf_counter() - start
    row = (f"| sweep, 100 points | jobs {args.jobs} | {result.n_points} | {60 * result.n_points / wall:.0f} "
           f"designs/min | tables built {result.tables_built} / reused {result.tables_reused} | {wall:.0f} s |")
    print(row, flush=True)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", default=["coils2", "coils1", "transient", "sweep"],
                        choices=[*OPTIMISATIONS, "sweep"])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--budget", type=int, default=400)
    parser.add_argument("--no-reference", action="store_true", help="skip the reference (all-figures) runs")
    parser.add_argument("--out", type=Path, default=None, help="keep the runs here (default: a temp folder)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        rows = []
        for case in args.cases:
            if case == "sweep":
                rows.append(sweep_row(args, folder))
                continue
            paths = [False] if args.no_reference or case == "transient" else [True, False]
            rows += [run_case(case, reference, args, folder) for reference in paths]
        print(f"\nseed {args.seed}, budget {args.budget}, jobs {args.jobs}\n\n{HEADER}\n" + "\n".join(rows))


if __name__ == "__main__":
    main()
