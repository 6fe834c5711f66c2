"""The README's "How close to the thesis" figures, recomputed on the fd and the fe backend.

Run: python benchmarks/thesis_compare.py [--out FILE]
For the shipped valves (configs/original_single_coil.yaml, dual_coil_051.yaml, dual_coil_120.yaml)
this computes every mrvalve figure of the README's three thesis tables (and the saturation,
incremental-inductance and 1.21 mm-valve figures of the text beside them):

- field figures from cold solves of each backend's `point_solver` at the currents the README names
  (Table 3.3's 1.095 A and 2.213 A for the original valve; each coil's 12 V steady current, both, and
  the large coil at 6 V for the dual-coil valves). "Over the poles" is the mean of the gap probe's
  active segments, as the evaluator's `gap_h_active` and tests/magnetics/test_valves.py take it;
  L/R is the secant λ/I over R + R_source;
- evaluator figures from `evaluate(design, build_table(design, point_solver(design, backend)))`:
  blocking ΔP from `ev.state(name).blocking_dp` (the config's blocking flow), the off-state ratio from
  `ev.state("off").dp.total` of the two dual-coil valves at one flow (tests/evaluation/test_evaluate.py),
  and the t63 / t95 of the one-coil supply steps from `ev.step(name).times` ("current", "field").

It prints one markdown table per README table: figure | thesis | fd | fe | moved (fe against fd, %).
The fd column is formatted at the README's printed precision and checked against the README's
figures as they stood when the default backend was fd (README_FD below, commit d7d5e45); a mismatch
is flagged in the cell and listed at the end. Progress goes to stderr, the markdown to stdout (and to
--out). BLAS runs on one thread throughout, so the output is the same on every run.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mrvalve import build_table, evaluate, load_design, point_solver
from mrvalve.base.threads import one_thread
from mrvalve.evaluation.gap import gap_annulus, model_options
from mrvalve.evaluation.spec import eval_spec
from mrvalve.hydraulics.annulus import pressure_drop

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
VALVES = ("original_single_coil", "dual_coil_051", "dual_coil_120")
BACKENDS = ("fd", "fe")
KAPM = 1e3
MS = 1e-3
BAR = 1e5
TABLE_3_3_CURRENTS = (1.095, 2.213)  # A, the thesis' "6 V" and "12 V" rows (charged batteries)
OFF_RATIO_FLOW = 0.2e-3  # m³/s; the off-state ΔP is viscous, so the ratio is the same at every flow

# The README's mrvalve figures as computed on the fd backend (numbers only; units in the rows below).
README_FD = {
    "R": "6.33",
    "L_6V": "1.270",
    "L_12V": "0.747",
    "L_ratio": "0.588",
    "LR_orig": "200.7 / 118.0",
    "H_line": "127 / 167",
    "H_poles": "154 / 195",
    "P_12V": "30.98",
    "B95": "2.03",
    "L_inc": "0.17",
    "H_small": "80",
    "LR_small": "21.4",
    "LR_large": "80",
    "H_large6": "159",
    "H_both": "420",
    "H_ratio": "0.19",
    "H_both_120": "198",
    "dp_120_all": "19.5",
    "dp_051_large": "51.8",
    "off_ratio": "13",
    "t_orig_current": "132.5 / 196.7",
    "t_orig_field": "98.6 / 159.1",
    "t_small": "22.8 / 58.5",
    "t_large": "91 / 180",
}

T0 = time.perf_counter()


def log(message: str) -> None:
    print(f"[{time.perf_counter() - T0:6.1f} s] {message}", file=sys.stderr, flush=True)


# -- figures ---------------------------------------------------------------------------------------


def pole_mean(solution, probe: str) -> float:
    """Mean |H| over the probe's active segments (the poles), A/m."""
    return float(np.mean([s.mean_h for s in solution.probe(probe).segments]))


def coil_index(design, name: str) -> int:
    return [c.name for c in design.geometry.coils].index(name)


def l_over_r(design, solution, name: str) -> float:
    """Secant λ/I over the coil's circuit resistance (s)."""
    k = coil_index(design, name)
    coil = design.geometry.coils[k]
    return float(solution.inductance_secant[k] / (coil.resistance + coil.source_resistance))


def currents_of(design, **amps: float) -> list[float]:
    return [float(amps.get(c.name, 0.0)) for c in design.geometry.coils]


def solver_note(solution) -> str:
    info = solution.solver
    if info.elements:
        return f"{info.elements} P2 triangles"
    return f"grid {info.grid_shape[0]}×{info.grid_shape[1]} nodes"


def field_figures(designs: dict, backend: str) -> tuple[dict[str, tuple[float, ...]], dict[str, str]]:
    """The README's field-solve figures on `backend` (display units), and each valve's discretisation."""
    out: dict[str, tuple[float, ...]] = {}
    notes: dict[str, str] = {}

    d = designs["original_single_coil"]
    probe = d.geometry.probes[0].name
    coil = d.geometry.coils[0]
    solve = point_solver(d, backend)
    low, high = (solve(currents_of(d, **{coil.name: i}), None) for i in TABLE_3_3_CURRENTS)
    notes[d.name] = solver_note(high)
    core = next(s for s in high.saturation if s.region == "core")
    out["R"] = (coil.resistance,)
    out["L_6V"] = (float(low.inductance_secant[0]),)
    out["L_12V"] = (float(high.inductance_secant[0]),)
    out["L_ratio"] = (out["L_12V"][0] / out["L_6V"][0],)
    out["LR_orig"] = (l_over_r(d, low, coil.name) / MS, l_over_r(d, high, coil.name) / MS)
    out["H_line"] = (low.probe(probe).mean_h / KAPM, high.probe(probe).mean_h / KAPM)
    out["H_poles"] = (pole_mean(low, probe) / KAPM, pole_mean(high, probe) / KAPM)
    out["P_12V"] = (TABLE_3_3_CURRENTS[1] ** 2 * coil.resistance,)
    out["B95"] = (core.b_p95,)
    out["L_inc"] = (float(high.inductance_incremental[0, 0]),)
    log(f"  {backend}: original valve solved ({notes[d.name]})")

    for valve in ("dual_coil_051", "dual_coil_120"):
        d = designs[valve]
        probe = d.geometry.probes[0].name
        small, large = d.geometry.coils
        solve = point_solver(d, backend)
        both = solve(currents_of(d, small=small.steady_current, large=large.steady_current), None)
        notes[d.name] = solver_note(both)
        if valve == "dual_coil_120":
            out["H_both_120"] = (pole_mean(both, probe) / KAPM,)
        else:
            s_only = solve(currents_of(d, small=small.steady_current), None)
            l_only = solve(currents_of(d, large=large.steady_current), None)
            l_6v = solve(currents_of(d, large=6.0 / (large.resistance + large.source_resistance)), None)
            out["H_small"] = (pole_mean(s_only, probe) / KAPM,)
            out["LR_small"] = (l_over_r(d, s_only, "small") / MS,)
            out["LR_large"] = (l_over_r(d, l_only, "large") / MS,)
            out["H_large6"] = (pole_mean(l_6v, probe) / KAPM,)
            out["H_both"] = (pole_mean(both, probe) / KAPM,)
            out["H_ratio"] = (out["H_small"][0] / out["H_both"][0],)
        log(f"  {backend}: {valve} solved ({notes[d.name]})")
    return out, notes


def evaluations(designs: dict, backend: str) -> dict:
    """Each valve's evaluation from a table built on `backend`."""
    out = {}
    for valve in VALVES:
        d = designs[valve]
        t0 = time.perf_counter()
        table = build_table(d, point_solver(d, backend), backend=backend)
        t_table = time.perf_counter() - t0
        out[valve] = evaluate(d, table)
        n = math.prod(len(a) for a in table.axes)
        t_eval = time.perf_counter() - t0 - t_table
        log(f"  {backend}: {valve} table of {n} points {t_table:.1f} s, evaluated {t_eval:.1f} s")
    return out


def evaluator_figures(ev: dict) -> dict[str, tuple[float, ...]]:
    orig, dual, wide = ev["original_single_coil"], ev["dual_coil_051"], ev["dual_coil_120"]
    off = dual.state("off"), wide.state("off")
    ratio = (np.interp(OFF_RATIO_FLOW, off[0].flows, off[0].dp.total)
             / np.interp(OFF_RATIO_FLOW, off[1].flows, off[1].dp.total))
    coil = orig.steps[0].name

    def times(step, signal):
        return tuple(t / MS for t in step.times[signal])

    return {
        "dp_120_all": (wide.state("all").blocking_dp / BAR,),
        "dp_051_large": (dual.state("large").blocking_dp / BAR,),
        "off_ratio": (float(ratio),),
        "t_orig_current": times(orig.step(coil), "current"),
        "t_orig_field": times(orig.step(coil), "field"),
        "t_small": times(dual.step("small"), "current"),
        "t_large": times(dual.step("large"), "current"),
    }


def blocking_quadrature(designs: dict, backend: str) -> dict[str, tuple[float, float, float]]:
    """Blocking ΔP (bar) of the two blocking rows from a direct solve's profile: the evaluator's trapezoid rule
    over the samples, the profile's own weights (each sample's share of the probe), and the span the
    trapezoid rule covers (mm)."""
    out = {}
    for key, valve, state in (("dp_120_all", "dual_coil_120", ("small", "large")), ("dp_051_large", "dual_coil_051",
                                                                                    ("large",))):
        d = designs[valve]
        spec = eval_spec(d)
        annulus = gap_annulus(d, spec.hydraulics.extra_length)
        probe = d.geometry.probes[0].name
        amps = currents_of(d, **{c.name: c.steady_current for c in d.geometry.coils if c.name in state})
        p = point_solver(d, backend)(amps, None).probe(probe)
        hyd, fluid = spec.hydraulics, spec.fluid

        def drop(weights, p=p, hyd=hyd, fluid=fluid, annulus=annulus, spec=spec):
            return float(pressure_drop(hyd.model, np.atleast_1d(hyd.blocking_flow), annulus, p.z, p.h,
                                       fluid.yield_stress, fluid.viscosity_law, weights=weights,
                                       field_loss_flow=hyd.field_loss_flow, field_loss_form=hyd.field_loss_form,
                                       field_loss_exponent=hyd.field_loss_exponent, offset=hyd.offset,
                                       **model_options(spec)).total[0])

        out[key] = (drop(None) / BAR, drop(p.weight) / BAR, (p.z[-1] - p.z[0]) * 1e3)
    return out


# -- markdown --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Row:
    key: str
    figure: str
    thesis: str
    unit: str
    fmt: str  # a format spec (".3f") or "sN": N significant figures


def fmt_value(x: float, fmt: str) -> str:
    if not math.isfinite(x):
        return "—"
    if fmt.startswith("s"):
        digits = int(fmt[1:]) - 1 - math.floor(math.log10(abs(x))) if x else 0
        return f"{round(x, digits):.{max(digits, 0)}f}"
    return format(x, fmt)


def minus(text: str) -> str:
    return text.replace("-", "−")


def moved(fd: tuple[float, ...], fe: tuple[float, ...]) -> str:
    parts = []
    for a, b in zip(fd, fe, strict=True):
        m = 100.0 * (b / a - 1.0)
        s = f"{m:+.2f}"
        parts.append("0.00" if s in ("+0.00", "-0.00") else minus(s))
    return " / ".join(parts) + " %"


def render(title: str, rows: list[Row], values: dict[str, dict[str, tuple[float, ...]]],
           mismatches: list[str], thesis_header: str = "thesis") -> list[str]:
    lines = [f"### {title}", "", f"| figure | {thesis_header} | fd | fe | moved |", "|---|---|---|---|---|"]
    for row in rows:
        text = {b: " / ".join(fmt_value(x, row.fmt) for x in values[b][row.key]) for b in BACKENDS}
        unit = "" if not row.unit else row.unit if row.unit == "×" else f" {row.unit}"
        fd_cell = f"{text['fd']}{unit}"
        readme = README_FD.get(row.key)
        if readme is not None and text["fd"] != readme:
            fd_cell += f" ⚠ README: {readme}{unit}"
            mismatches.append(f"{title}: {row.figure}: fd gives {text['fd']}{unit}, README {readme}{unit}")
        lines.append(f"| {row.figure} | {row.thesis} | {fd_cell} | {text['fe']}{unit} | "
                     f"{moved(values['fd'][row.key], values['fe'][row.key])} |")
    return lines + [""]


ORIGINAL_ROWS = [
    Row("R", "R", "6.3 Ω measured, 6.13 Ω FEMM", "Ω", ".2f"),
    Row("L_6V", "secant L at 1.095 A (\"6 V\")", "1.439 H", "H", ".3f"),
    Row("L_12V", "secant L at 2.213 A (\"12 V\")", "0.826 H", "H", ".3f"),
    Row("L_ratio", "L(2.213 A)/L(1.095 A)", "0.574", "", ".3f"),
    Row("LR_orig", "L/R at 6 V / 12 V", "234.7 / 134.7 ms (FEMM); 218.5 / 142.5 ms measured", "ms", ".1f"),
    Row("H_line", "gap H, 6 V / 12 V, mean along the gap centre line", "126 / 138.15 kA/m (\"gap centre\")",
        "kA/m", ".0f"),
    Row("H_poles", "gap H, 6 V / 12 V, mean over the poles", "(the same row)", "kA/m", ".0f"),
    Row("P_12V", "power at 12 V (2.213 A)", "30.85 W", "W", ".2f"),
    Row("B95", "core 95th-percentile \\|B\\| at 12 V (EN24)", "saturated", "T", ".2f"),
    Row("L_inc", "incremental L at 12 V", "—", "H", ".2f"),
]
DUAL_ROWS = [
    Row("H_small", "small coil alone", "87 kA/m", "kA/m", ".0f"),
    Row("LR_small", "small coil L/R", "< 26 ms (23 ms)", "ms", ".1f"),
    Row("LR_large", "large coil L/R", "60 ms", "ms", ".0f"),
    Row("H_large6", "large coil alone at 6 V", "250 kA/m", "kA/m", ".0f"),
    Row("H_both", "both coils", "360 kA/m", "kA/m", ".0f"),
    Row("H_ratio", "small coil alone / both", "0.24 (87/360)", "", ".2f"),
    Row("H_both_120", "1.21 mm valve (dual_coil_120), both coils", "—", "kA/m", ".0f"),
]
EVALUATOR_ROWS = [
    Row("dp_120_all", "blocking ΔP, 1.2 mm valve, both coils (0.005 L/s)", "28.7 bar (5 mm/s strut speed)", "bar",
        ".1f"),
    Row("dp_051_large", "blocking ΔP, 0.51 mm valve, large coil alone (0.005 L/s)", "70 bar", "bar", ".1f"),
    Row("off_ratio", "off-state ΔP, 0.51 mm vs 1.2 mm valve, same flow", "\"above the 4S4 high-damping curve\" vs "
        "\"near the low curve\"", "×", ".0f"),
    Row("t_orig_current", "original valve at 12 V: current t63 / t95 (lumped λ(i))", "142.5 / 228 ms measured", "ms",
        ".1f"),
    Row("t_orig_field", "original valve at 12 V: gap field t63 / t95", "110 / 192.5 ms measured (Hall probe outside "
        "the gap)", "ms", ".1f"),
    Row("t_small", "small coil, 0.51 mm valve: current t63 / t95", "≈ 4 / 28–35 ms measured", "ms", ".1f"),
    Row("t_large", "large coil: current t63 / t95", "≈ 17 / ≈ 420 ms measured", "ms", "s2"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="also write the markdown here")
    args = parser.parse_args()

    designs = {v: load_design(str(CONFIGS / f"{v}.yaml")) for v in VALVES}
    values: dict[str, dict[str, tuple[float, ...]]] = {}
    notes: dict[str, dict[str, str]] = {}
    quadrature: dict[str, dict] = {}
    with one_thread():
        for backend in BACKENDS:
            log(f"{backend}: field solves")
            values[backend], notes[backend] = field_figures(designs, backend)
            log(f"{backend}: lookup tables and evaluations")
            values[backend] |= evaluator_figures(evaluations(designs, backend))
            quadrature[backend] = blocking_quadrature(designs, backend)
    wall = time.perf_counter() - T0

    mismatches: list[str] = []
    lines = ["## mrvalve against the thesis: fd and fe backends", "",
             "fd: the README's figures (its backend then); fe: the new default. moved: fe against fd.", ""]
    lines += [f"- {v}: fd {notes['fd'][v]}, fe {notes['fe'][v]}" for v in VALVES] + [""]
    lines += render("Original valve (original_single_coil.yaml, thesis Table 3.3)", ORIGINAL_ROWS, values,
                    mismatches)
    lines += render("Dual-coil valve (dual_coil_051.yaml, 12 V supplies, fields averaged over the poles)", DUAL_ROWS,
                    values, mismatches, "thesis (FEMM)")
    lines += render("Evaluator against the thesis' measurements", EVALUATOR_ROWS, values, mismatches)

    lines += ["Notes:", ""]
    lines.append("- The original valve's \"12 V\" field figures are at Table 3.3's 2.213 A; its supply (13.94 V over "
                 f"{designs['original_single_coil'].geometry.coils[0].resistance:.3f} Ω) gives "
                 f"{designs['original_single_coil'].geometry.coils[0].steady_current:.4f} A, at which the evaluator's "
                 "state and step run.")
    t95 = values["fd"]["t_large"][1]
    lines.append(f"- The large coil's t95 is {t95:.1f} ms on fd: the README's \"180\" holds at two significant "
                 f"figures (the precision used in that row), {t95:.0f} at whole milliseconds.")
    for key, label in (("dp_120_all", "1.2 mm valve, both coils"), ("dp_051_large", "0.51 mm valve, large coil")):
        (fd_trap, fd_w, fd_span), (fe_trap, fe_w, fe_span) = quadrature["fd"][key], quadrature["fe"][key]
        lines.append(
            f"- Blocking ΔP, {label}: the evaluator integrates the table's |H| profile by the trapezoid rule, which "
            f"on fd's cell-centred samples covers {fd_span:.2f} mm of the 50 mm gap (fe's profile {fe_span:.2f} mm). "
            f"With each sample's own weight, fd gives {fd_w:.2f} bar (trapezoid {fd_trap:.2f}) and fe "
            f"{fe_w:.2f} bar (trapezoid {fe_trap:.2f}): {minus(f'{100 * (fe_w / fd_w - 1):+.2f}')} % against the "
            f"{minus(f'{100 * (fe_trap / fd_trap - 1):+.2f}')} % of the table row, so most of the move is fd's "
            "quadrature, not the field.")
    lines.append("")
    if mismatches:
        lines += ["fd does not reproduce these README figures to their printed precision:", ""]
        lines += [f"- {m}" for m in mismatches] + [""]
    else:
        lines += ["fd reproduces every README figure above to its printed precision.", ""]

    text = "\n".join(lines).rstrip() + "\n"
    print(text, end="")
    if args.out:
        args.out.write_text(text, encoding="utf-8")
        log(f"written to {args.out}")
    log(f"done: computed in {wall:.1f} s")


if __name__ == "__main__":
    main()
