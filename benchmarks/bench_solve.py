"""Accuracy against solver time: the fe and fd backends (and FEMM's engine where installed) on the study valves.

Run: python benchmarks/bench_solve.py [--quick] [--femm]
For each valve (the shipped dual_coil_051 and original_single_coil, and configs/study/*.yaml) the
reference is the fe backend on the default mesh split twice into four (16× the triangles),
Richardson-extrapolated with the observed order (tests/magnetics/test_fe_convergence.py does the
same and asserts it). Each solver setting is timed over one cold nonlinear solve at the
operating currents (best of 3, BLAS on one thread; meshing or gridding apart, as `prepare`),
and its error is the largest relative error of the gap mean |H|, each active segment's mean and
each coil's λ. With --femm, FEMM's engine (mrvalve's femm backend, meshing and post-processing
included) is run too. Writes benchmarks/results/solve_accuracy.json and docs/solver_accuracy.png.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from mrvalve import load_design, with_currents
from mrvalve.base.threads import one_thread
from mrvalve.magnetics.estimate import nested_solutions
from mrvalve.magnetics.fd import prepare
from mrvalve.magnetics.fe import prepare_fe

ROOT = Path(__file__).resolve().parents[1]
VALVES = [ROOT / "configs" / "dual_coil_051.yaml", ROOT / "configs" / "original_single_coil.yaml",
          *sorted((ROOT / "configs" / "study").glob("*.yaml"))]
FE_FACTORS = (0.6, 0.8, 1.0, 1.4, 2.0)
FD_FACTORS = (1.0, 2.0, 4.0)


def figures(solution) -> np.ndarray:
    """Gap mean |H|, each active segment's mean, each coil's λ."""
    p = solution.probes[0]
    return np.array([p.mean_h, *(s.mean_h for s in p.segments), *solution.flux_linkage])


def reference(design, currents) -> np.ndarray:
    """fe on the default mesh split twice, Richardson-extrapolated per figure with its observed order in [1, 4]."""
    model = prepare_fe(design.geometry, design.materials, design.settings)
    q0, q1, q2 = (figures(s) for s in nested_solutions(model, currents))
    with np.errstate(divide="ignore", invalid="ignore"):
        order = np.clip(np.nan_to_num(np.log2(np.abs(q0 - q1) / np.abs(q1 - q2)), nan=2.0), 1.0, 4.0)
    return q2 + (q2 - q1) / (2.0**order - 1.0)


def timed(model, currents, repeats: int) -> tuple[float, object]:
    best, solution = float("inf"), None
    with one_thread():
        for _ in range(repeats):
            t0 = time.perf_counter()
            solution = model.solve(currents)
            best = min(best, time.perf_counter() - t0)
    return best, solution


def run_valve(path: Path, quick: bool, femm: bool) -> dict:
    design = load_design(str(path))
    currents = with_currents(design, {})
    ref = reference(design, currents)
    rows = []
    repeats = 1 if quick else 3
    for f in FE_FACTORS if not quick else (1.0,):
        settings = replace(design.settings, mesh=design.settings.mesh.refined(f))
        t0 = time.perf_counter()
        model = prepare_fe(design.geometry, design.materials, settings)
        t_prep = time.perf_counter() - t0
        t, sol = timed(model, currents, repeats)
        rows.append(_row("fe", f, len(model.mesh.triangles), sol, t, t_prep, ref))
    for f in FD_FACTORS if not quick else (1.0,):
        settings = replace(design.settings, grid=design.settings.grid.refined(f))
        t0 = time.perf_counter()
        model = prepare(design.geometry, design.materials, settings)
        t_prep = time.perf_counter() - t0
        t, sol = timed(model, currents, repeats if f < 4 else 1)
        rows.append(_row("fd", f, model.grid.cells, sol, t, t_prep, ref))
    if femm:
        rows.append(_femm_row(design, currents, ref))
    return {"valve": design.name, "reference": ref.tolist(), "rows": rows}


def _row(backend: str, factor: float, elements: int, sol, t: float, t_prep: float, ref: np.ndarray) -> dict:
    err = figures(sol) / ref - 1.0
    return {"backend": backend, "refine": factor, "elements": int(elements), "unknowns": sol.solver.unknowns,
            "newton": sol.solver.iterations, "solve_s": t, "prepare_s": t_prep,
            "max_error": float(np.max(np.abs(err))), "errors": err.tolist()}


def _femm_row(design, currents, ref: np.ndarray) -> dict:
    from mrvalve.magnetics.femm import find_femm, solve_femm

    install = find_femm()
    times, sol = [], None
    for _ in range(3):
        t0 = time.perf_counter()
        sol = solve_femm(design.geometry, design.materials, currents, grid=design.settings.grid, install=install)
        times.append(time.perf_counter() - t0)
    err = figures(sol) / ref - 1.0
    return {"backend": "femm", "refine": 1.0, "elements": 0, "unknowns": sol.solver.unknowns, "newton": 0,
            "solve_s": float(np.median(times)), "prepare_s": 0.0, "max_error": float(np.max(np.abs(err))),
            "errors": err.tolist()}


def plot(results: list[dict], path: Path) -> None:
    from mrvalve.plots.figure import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5))
    markers = {"fe": "o-", "fd": "s--", "femm": "*"}
    for k, res in enumerate(results):
        colour = f"C{k}"
        for backend in ("fe", "fd", "femm"):
            rows = [r for r in res["rows"] if r["backend"] == backend]
            if rows:
                ax.loglog([r["solve_s"] for r in rows], [100 * r["max_error"] for r in rows], markers[backend],
                          color=colour, label=f"{res['valve']} ({backend})" if backend != "fd" else None,
                          markersize=9 if backend == "femm" else 5, alpha=0.85 if backend == "fe" else 0.6)
    ax.axhline(0.3, color="k", linewidth=0.8, linestyle=":")
    ax.text(ax.get_xlim()[0], 0.32, " 0.3 %", fontsize=8)
    ax.set_xlabel("one cold nonlinear solve (s, one core)")
    ax.set_ylabel("largest error: gap mean |H|, active means, λ (%)")
    ax.set_title("error against solver time: fe (solid, 0.6-2x) and fd (dashed, 1, 2, 4x)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv: list[str]) -> None:
    quick, femm = "--quick" in argv, "--femm" in argv
    results = []
    for path in VALVES:
        res = run_valve(path, quick, femm)
        results.append(res)
        print(f"{res['valve']}:", flush=True)
        print("  backend refine  elements  unknowns  Newton  solve (s)  prepare (s)  largest error")
        for r in res["rows"]:
            print(f"  {r['backend']:>7} {r['refine']:>6.2f}  {r['elements']:>8}  {r['unknowns']:>8}  {r['newton']:>6}"
                  f"  {r['solve_s']:>9.3f}  {r['prepare_s']:>11.3f}  {100 * r['max_error']:>11.3f} %", flush=True)
    if not quick:
        out = ROOT / "benchmarks" / "results" / "solve_accuracy.json"
        out.write_text(json.dumps(results, indent=1) + "\n", encoding="utf-8")
        plot(results, ROOT / "docs" / "solver_accuracy.png")
        print(f"written: {out.relative_to(ROOT)}, docs/solver_accuracy.png")


if __name__ == "__main__":
    main(sys.argv[1:])
