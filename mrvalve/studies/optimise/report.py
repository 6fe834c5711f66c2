"""The files of an optimisation run: best.yaml, report.md, report.json and history.csv.

The figures (convergence.png, pareto.png) are `mrvalve.plots.optimise`.

Figures are in config units: mm, ms, kA/m, bar, W. Margins are relative
(+0.05 = 5 % headroom).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import yaml

from ...evaluation.figures import parse_column
from ...io.csvtable import write_rows
from ...io.store import atomic_write_text
from .result import CONVERGED_WITHIN, METHOD_NAMES, OptimisationResult
from .study import Study, best_config


def write_outputs(result: OptimisationResult, study: Study, out_dir: str | Path) -> OptimisationResult:
    """Write the run's files into `out_dir`; returns the result with their paths in `files`."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "best": _write(out / "best.yaml", best_yaml(result, study)),
        "report": _write(out / "report.md", report_markdown(result, study)),
        "report_json": _write(out / "report.json", json.dumps(report_data(result, study), indent=1,
                                                              default=_json_default, allow_nan=False)),
        "history": _write_history(out / "history.csv", result, study),
    }
    return dataclasses.replace(result, files={k: str(v) for k, v in files.items()})


def _write(path: Path, text: str) -> Path:
    return atomic_write_text(path, text)


def _json_default(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "item"):
        return value.item()
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def verdict(result: OptimisationResult) -> str:
    """One sentence: feasible or not, and which requirement binds."""
    if result.best.error is not None:
        return f"No design within the bounds could be built or evaluated: {result.best.error}"
    where = f"{result.binding} binds with margin {result.binding_margin:+.1%}" if result.binding else ""
    if result.feasible:
        return f"Feasible design found (score {result.best.score:+.3f}); {where}."
    return (f"No feasible design exists within the bounds after {result.n_evaluations} evaluations "
            f"(best score {result.best.score:+.3f}); {where}.")


def summary_text(result: OptimisationResult) -> str:
    """What `mrvalve optimise` prints: the verdict, the best design, its requirements and the files."""
    lines = [verdict(result), ""]
    lines += [f"  {key} = {value}" for key, value in result.best_params.items()]
    objectives = objective_lines(result)
    if objectives:
        lines += [""] + [f"  {line}" for line in objectives]
    if result.requirements:
        lines.append("")
        for r in result.requirements:
            flag = "pass" if r["passed"] else "FAIL"
            lines.append(f"  {flag} {r['description'][:56]:<56} {r['value']:9.4g} {r['bound']:9.4g} {r['unit']:<5}"
                         f" {r['margin']:+7.1%}")
    lines.append("")
    lines.append(f"{result.n_evaluations} evaluations in {result.wall_time:.1f} s; best score within "
                 f"{CONVERGED_WITHIN:g} of its final value after {result.converged_at or '–'}")
    if result.scored:
        lines.append(scoring_line(result))
    lines += [f"  {name}: {path}" for name, path in result.files.items()]
    return "\n".join(lines)


def scoring_line(result: OptimisationResult) -> str:
    """How the designs were scored, and how the best one's score held up in its full evaluation."""
    text = ("designs scored on what their requirements read (their states, steps and table nodes); history.csv "
            "holds those figures")
    if result.search_score is None or not (math.isfinite(result.best.score) and math.isfinite(result.search_score)):
        return text
    return (f"{text}; the best design's full evaluation scores {result.best.score:+.6f} "
            f"({result.best.score - result.search_score:+.1e} from the search's)")


def objective_lines(result: OptimisationResult) -> list[str]:
    """`column (sense) = value unit` of each objective figure at the best design (the score aside)."""
    out = []
    for o in result.objectives:
        value = result.best.figures.get(o.column)
        if o.column == "score" or not isinstance(value, int | float):
            continue
        out.append(f"objective {o.column} ({o.sense}) = {value:.4g} {parse_column(o.column).unit}".rstrip())
    return out


# -- best.yaml ----------------------------------------------------------------------------------
def best_yaml(result: OptimisationResult, study: Study) -> str:
    """A complete config of the best design, which `solve` and `evaluate` accept as is."""
    raw = best_config(study, result.best_params)
    raw["name"] = f"{study.name}_optimised"
    settings = ", ".join(f"{k} = {v}" for k, v in result.best_params.items())
    header = [
        f"# Best design of `mrvalve optimise {Path(study.source).name} --coils {study.coils}` "
        f"(seed {result.seed}, {result.n_evaluations} evaluations, {METHOD_NAMES[result.method]}).",
        f"# {verdict(result)}",
        f"# Optimised: {settings}",
        "# tables.currents spans each coil's steady current as the optimiser evaluated it; raise the",
        "# steps for a finer table. The optimise section is removed.",
    ]
    return "\n".join(header) + "\n" + yaml.safe_dump(raw, sort_keys=False, allow_unicode=True, width=110)


# -- report -------------------------------------------------------------------------------------
def report_data(result: OptimisationResult, study: Study) -> dict[str, Any]:
    """report.json: the run, the best design with its requirements, the history and the Pareto set."""
    return {
        "config": study.source,
        "coils": study.coils,
        "method": result.method,
        "seed": result.seed,
        "budget": result.budget,
        "n_evaluations": result.n_evaluations,
        "wall_time_s": result.wall_time,
        "converged_at": result.converged_at,
        "first_feasible_at": result.first_feasible_at,
        "feasible": result.feasible,
        "verdict": verdict(result),
        "variables": [dataclasses.asdict(v) for v in study.spec.variables],
        "objectives": [{"column": o.column, "sense": o.sense} for o in study.spec.objectives],
        "best": {"params": result.best_params, "score": _finite(result.best.score), "error": result.best.error,
                 "figures": {k: _finite(v) for k, v in result.best.figures.items()}},
        "scored": result.scored,
        "search_score": _finite(result.search_score),
        "binding": result.binding,
        "binding_margin": _finite(result.binding_margin),
        "requirements": [{k: (_finite(v) if isinstance(v, float) else v) for k, v in r.items()}
                         for r in result.requirements],
        "history": [{"evaluation": k, "best_score": _finite(s)} for k, s in result.history],
        "pareto": [{"evaluation": m.evaluation, "params": m.params, "objectives": m.objectives,
                    "score": _finite(m.result.score)} for m in result.pareto],
    }


def report_markdown(result: OptimisationResult, study: Study) -> str:
    """report.md: what a designer reads first."""
    lines = [
        f"# Optimisation of {study.name} with {study.coils} coil{'s' if study.coils > 1 else ''}", "",
        f"- config: `{study.source}`",
        f"- method: {METHOD_NAMES[result.method]}, seed {result.seed}, budget {result.budget} evaluations",
        f"- evaluations: {result.n_evaluations} in {result.wall_time:.1f} s; best score within "
        f"{CONVERGED_WITHIN:g} of its final value after {result.converged_at or '–'}; first feasible design at "
        f"{result.first_feasible_at or '–'}",
        f"- objectives: {', '.join(f'{o.column} ({o.sense})' for o in study.spec.objectives)}",
        *([f"- {scoring_line(result)}"] if result.scored else []),
        "", f"**{verdict(result)}**", "",
    ]
    lines += [f"- {line}" for line in objective_lines(result)] + ([""] if objective_lines(result) else [])
    lines += ["## Best design", "", "| variable | value | bounds |", "|---|---|---|"]
    for v in study.spec.variables:
        bounds = "choices " + ", ".join(map(str, v.choices)) if v.choices else f"{v.low:g} … {v.high:g}"
        lines.append(f"| `{v.key}` | {result.best_params.get(v.key)} | {bounds}{' (integer)' if v.integer else ''} |")
    lines += ["", "## Requirements of the best design", ""] + _requirements_table(result)
    lines += ["", "## Convergence", "", "| evaluation | best score so far |", "|---|---|"]
    lines += [f"| {k} | {s:+.4f} |" for k, s in _improvements(result)]
    if study.spec.multi:
        lines += ["", "## Pareto set", ""] + _pareto_table(result, study)
    return "\n".join(lines) + "\n"


def _requirements_table(result: OptimisationResult) -> list[str]:
    if not result.requirements:
        return [f"(none evaluated{': ' + result.best.error if result.best.error else ''})"]
    out = ["| | requirement | value | bound | unit | margin |", "|---|---|---|---|---|---|"]
    for r in result.requirements:
        flag = "pass" if r["passed"] else "**FAIL**"
        text = r["description"].replace("|", "\\|")
        out.append(f"| {flag} | {text} (`{r['key']}`) | {r['value']:.4g} | {r['bound']:.4g} | "
                   f"{r['unit']} | {r['margin']:+.1%} |")
    return out


def _improvements(result: OptimisationResult) -> list[tuple[int, float]]:
    out, last = [], -math.inf
    for k, s in result.history:
        if s > last:
            out.append((k, s))
            last = s
    return out


def _pareto_table(result: OptimisationResult, study: Study) -> list[str]:
    if not result.pareto:
        return ["No feasible design was found, so there is no Pareto set."]
    cols = [o.column for o in study.spec.objectives]
    keys = [v.key for v in study.spec.variables]
    out = ["| evaluation | " + " | ".join(cols) + " | score | " + " | ".join(f"`{k}`" for k in keys) + " |",
           "|---" * (len(cols) + len(keys) + 2) + "|"]
    for m in sorted(result.pareto, key=lambda m: m.objectives[cols[0]]):
        out.append(f"| {m.evaluation} | " + " | ".join(f"{m.objectives[c]:.4g}" for c in cols)
                   + f" | {m.result.score:+.3f} | " + " | ".join(str(m.params[k]) for k in keys) + " |")
    return out


# -- history.csv --------------------------------------------------------------------------------
def _write_history(path: Path, result: OptimisationResult, study: Study) -> Path:
    """One row per evaluation: parameters, score, best so far, objectives, requirement values and margins."""
    keys = [v.key for v in study.spec.variables]
    objective_cols = [o.column for o in study.spec.objectives if o.column != "score"]
    req_cols = sorted({k for r in result.evaluations for k in r.figures if parse_column(k).scope == "requirement"},
                      key=lambda k: (int(parse_column(k).where), k))
    header = ["evaluation", *keys, "feasible", "score", "best_score", *objective_cols, *req_cols, "error"]

    rows = []
    for (k, best), r in zip(result.history, result.evaluations, strict=True):
        row = [k, *(r.params.get(key) for key in keys), r.feasible, _cell(r.score), _cell(best)]
        row += [_cell(r.figures.get(c)) for c in objective_cols + req_cols]
        rows.append(row + [r.error or ""])
    return write_rows(path, header, rows)


def _cell(x: float | None) -> str:
    return "" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.6g}"
