"""The search (`run_optimisation`): differential evolution for one objective, NSGA-II for several.

One objective runs scipy's differential evolution:
- integer variables and choices (as an index into the list) are integral;
- the population is evaluated through `parallel_map`, so `updating` is
  deferred;
- polishing is off: it would run L-BFGS-B one design at a time, outside the
  budget, on integral variables;
- the config's own design joins the first population when it lies within the
  bounds.

Several objectives run pymoo's NSGA-II. A repair rounds the integral
variables, and the requirement margins are the constraints.

Bounds in ``optimise.constraints`` (`spec.Constraint`) are added to every
design as further requirements (`result.with_constraints`): margins in its
``req<k>.constraint.*`` columns, its score and feasibility, so both searches
treat them as they treat the evaluator's requirements.

Both optimisers are seeded. Both evaluate a population as one batch whose
results are put back in population order. Every design is evaluated with
BLAS and OpenMP on one thread, in this process as in the workers
(`point.single_threaded`). So the same seed gives the same designs, scores,
decisions and best design, bit for bit, with any number of jobs, locally or
on a Dask cluster.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ...base.errors import ConfigError
from ...case import case_from_dict
from ...evaluation.figures import requirement_margins
from ...io.files import folder_lock
from ..parallel import check_count, check_jobs, parallel_map
from ..point import PointResult, evaluate_point, tabulate_and_evaluate
from .report import write_outputs
from .result import (
    OptimisationResult,
    ParetoMember,
    best_so_far,
    constraint_rows,
    converged,
    objective_values,
    pareto_set,
    with_constraints,
)
from .spec import Constraint, Objective, OptimiseSpec, Variable
from .study import Study, best_config, design_config, load_study

DEFAULT_BUDGET = 400  # evaluations
Progress = Callable[[int, int], None]  # progress(done, total): evaluations so far, evaluations planned
UNBUILDABLE = 1e3  # DE objective of a design that cannot be built or evaluated (scores are ≥ −100 here)
INFEASIBLE = 1e6  # offset that ranks infeasible designs behind feasible ones for a figure objective


# -- one design ----------------------------------------------------------------------------------
def evaluate_design(job: tuple[dict, dict[str, Any], str | None, tuple[Constraint, ...], bool]) -> PointResult:
    """Evaluate one design (picklable unit of work): (base config, parameters, table cache folder, constraints,
    whether only the score is needed)."""
    raw, params, cache_dir, constraints, scored = job
    return with_constraints(evaluate_point(design_config(raw, params), params, cache_dir, scored), constraints)


def score_only(spec: OptimiseSpec) -> bool:
    """Whether the search reads nothing but each design's score: one objective, the score, and no constraints.

    Then designs are evaluated on what their requirements read (`point.evaluate_point`'s `scored`).
    """
    return [o.column for o in spec.objectives] == ["score"] and not spec.constraints


class _Runner:
    """Evaluates populations through `parallel_map` and records every evaluation, in population order."""

    def __init__(self, study: Study, jobs: int, cluster: str | None, progress: Progress | None, scored: bool,
                 planned: int):
        self.study, self.jobs, self.cluster, self.scored = study, jobs, cluster, scored
        self.progress, self.planned = progress, planned
        self.results: list[PointResult] = []
        self.batches: list[int] = []
        if progress:
            progress(0, planned)

    def finish(self) -> None:
        """The last progress call, (evaluations, evaluations): the search may stop before its plan."""
        if self.progress:
            self.progress(len(self.results), len(self.results))

    def evaluate(self, population: np.ndarray) -> list[PointResult]:
        """Evaluate each row of `population` (search coordinates); identical designs are evaluated once."""
        params = [self.study.params(x) for x in np.atleast_2d(population)]
        keys = [json.dumps(p, sort_keys=True, default=str) for p in params]
        unique = list(dict.fromkeys(keys))
        items = [(self.study.raw, params[keys.index(k)], self.study.cache_dir, self.study.spec.constraints,
                  self.scored) for k in unique]
        done_by_key: dict[str, PointResult] = {}
        for done, (index, result) in enumerate(parallel_map(evaluate_design, items, self.jobs, self.cluster), 1):
            done_by_key[unique[index]] = result
            if self.progress:
                total = max(self.planned, len(self.results) + len(params))
                self.progress(min(len(self.results) + done, total), total)
        results = [done_by_key[k] for k in keys]
        batch = self.batches[-1] + 1 if self.batches else 0
        self.results.extend(results)
        self.batches.extend([batch] * len(results))
        if self.progress:
            self.progress(len(self.results), max(self.planned, len(self.results)))
        self._check_columns(results)
        return results

    def _check_columns(self, results: list[PointResult]) -> None:
        built = next((r for r in results if r.error is None), None)
        if built is None:
            return
        for obj in (*self.study.spec.objectives, *self.study.spec.constraints):
            if obj.column != "score" and obj.column not in built.figures:
                shown = ", ".join(sorted(built.figures)[:12])
                raise ConfigError(obj.key, f"{obj.column!r} is not a figure of this valve's evaluation "
                                           f"(figures: {shown}, …; see history.csv)", obj.where)


# -- single objective: differential evolution --------------------------------------------------
def de_settings(budget: int, n_variables: int) -> tuple[int, int, int]:
    """(popsize multiplier, maxiter, planned evaluations) for a total budget of evaluations.

    The population is aimed at about ten generations (at most scipy's default
    of 15 per variable, at least 5 members); the budget then sets the generations.
    """
    multiplier = max(1, min(15, budget // (10 * n_variables)))
    members = max(5, multiplier * n_variables)
    if budget < members:
        raise ConfigError("--budget", f"must allow one population of {members} evaluations, got {budget}")
    maxiter = budget // members - 1
    return multiplier, maxiter, members * (maxiter + 1)


def de_value(result: PointResult, objective: Objective) -> float:
    """What differential evolution minimises for one design.

    The score objective gives −score. That is negative for feasible designs and
    grows with the worst violation for infeasible ones, so these still rank.
    A figure objective gives ±value for feasible designs, and ``1e6 − score``
    behind them for infeasible ones. Unbuildable designs come last.
    """
    if result.error is not None:
        return UNBUILDABLE if objective.column == "score" else INFEASIBLE * 1e3
    score = max(result.score, -100.0) if math.isfinite(result.score) else -100.0
    if objective.column == "score":
        return -score
    value = result.figures.get(objective.column)
    if not result.feasible or value is None or not math.isfinite(value):
        return INFEASIBLE - score
    return value if objective.sense == "min" else -value


class _DEWorkers:
    """The map callable scipy hands the population to; evaluates it in parallel through the runner."""

    def __init__(self, runner: _Runner, objective: Objective):
        self.runner, self.objective = runner, objective

    def __call__(self, func: Any, population: Any) -> list[float]:
        results = self.runner.evaluate(np.asarray(list(population), dtype=float))
        return [de_value(r, self.objective) for r in results]


def _run_de(study: Study, budget: int, seed: int, runner_args: tuple) -> _Runner:
    from scipy.optimize import differential_evolution

    variables = study.spec.variables
    multiplier, maxiter, planned = de_settings(budget, len(variables))
    runner = _Runner(study, *runner_args, planned)
    workers = _DEWorkers(runner, study.spec.objectives[0])
    differential_evolution(
        lambda x: workers(None, [x])[0], [v.bounds for v in variables], maxiter=maxiter, popsize=multiplier,
        rng=seed, polish=False, updating="deferred", workers=workers, x0=study.start(),
        integrality=[v.integral for v in variables], init="latinhypercube",
    )
    return runner


# -- several objectives: NSGA-II ----------------------------------------------------------------
def nsga_population(budget: int) -> int:
    """NSGA-II population size for a budget: about eight generations, 8 … 100 members."""
    size = max(8, min(100, budget // 8))
    if budget < size:
        raise ConfigError("--budget", f"must allow one population of {size} evaluations, got {budget}")
    return size


def constraint_values(result: PointResult, n: int) -> list[float]:
    """pymoo's G ≤ 0 form of the requirement margins: −margin each (feasible iff all ≤ 0)."""
    if result.error is not None:
        return [UNBUILDABLE] * n
    margins = requirement_margins(result.figures)
    g = [float(np.clip(-v, -UNBUILDABLE, UNBUILDABLE)) if v is not None and not math.isnan(v) else UNBUILDABLE
         for _, v in margins]
    return (g + [0.0] * n)[:n]


def _nsga_problem(study: Study, runner: _Runner):
    from pymoo.core.problem import Problem

    objectives = study.spec.objectives
    lows, highs = zip(*(_search_interval(v) for v in study.spec.variables), strict=True)

    class ValveProblem(Problem):
        def _evaluate(self, x, out, *args, **kwargs):
            results = runner.evaluate(x)
            signs = [1.0 if o.sense == "min" else -1.0 for o in objectives]
            f = []
            for r in results:
                values = objective_values(r, objectives)
                f.append([INFEASIBLE] * len(objectives) if values is None else
                         [s * v for s, v in zip(signs, values, strict=True)])
            out["F"] = np.array(f)
            if study.n_constraints:
                out["G"] = np.array([constraint_values(r, study.n_constraints) for r in results])

    return ValveProblem(n_var=len(lows), n_obj=len(objectives), n_ieq_constr=study.n_constraints,
                        xl=np.array(lows), xu=np.array(highs))


def _search_interval(v: Variable) -> tuple[float, float]:
    """pymoo bounds: integral variables reach ±0.499 past their ends, so rounding gives each value a fair share."""
    lo, hi = v.bounds
    return (lo - 0.499, hi + 0.499) if v.integral else (lo, hi)


def _rounding_repair(mask: np.ndarray):
    from pymoo.core.repair import Repair

    class RoundIntegral(Repair):
        """Rounds the integral variables (turns, choice indices), leaving the continuous ones."""

        def _do(self, problem, x, **kwargs):
            x = np.array(x, dtype=float)
            x[:, mask] = np.round(x[:, mask])
            return x

    return RoundIntegral()


def _run_nsga(study: Study, budget: int, seed: int, runner_args: tuple) -> _Runner:
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize

    size = nsga_population(budget)
    runner = _Runner(study, *runner_args, budget)
    mask = np.array([v.integral for v in study.spec.variables])
    algorithm = NSGA2(pop_size=size, repair=_rounding_repair(mask), eliminate_duplicates=True)
    minimize(_nsga_problem(study, runner), algorithm, termination=("n_eval", budget), seed=seed, verbose=False)
    return runner


# -- the result -----------------------------------------------------------------------------------
def _best_index(runner: _Runner, spec: OptimiseSpec, pareto: tuple[ParetoMember, ...]) -> int:
    """0-based index of the best evaluation: DE's lowest objective, or the highest score (of the Pareto set)."""
    results = runner.results
    if spec.multi:
        pool = [m.evaluation - 1 for m in pareto] or range(len(results))
        return max(pool, key=lambda k: (results[k].error is None, _finite(results[k].score), -k))
    values = [de_value(r, spec.objectives[0]) for r in results]
    return int(np.argmin(values))


def _finite(x: float) -> float:
    return x if math.isfinite(x) else -1e300


def run_optimisation(
    config_path: str | Path,
    coils: int,
    out_dir: str | Path,
    budget: int | None = None,
    seed: int = 0,
    jobs: int = 1,
    cluster: str | None = None,
    progress: Progress | None = None,
    all_figures: bool = False,
) -> OptimisationResult:
    """Optimise the config's ``optimise:`` variables for `coils` independently driven coils.

    - `budget` is the total number of design evaluations (None: `DEFAULT_BUDGET`);
      the optimiser may stop earlier when its population has converged.
    - `seed` fixes the optimiser's random numbers. A seed gives the same
      run, bit for bit, whatever `jobs` (local processes, −1 = every core)
      or `cluster` (a Dask scheduler address such as ``tcp://host:8786``) are.
    - `progress(done, total)` is called with (0, planned evaluations) at the
      start, after each evaluation, and with (done, done) at the end.
    - `jobs`, `budget`, `seed` and `coils` are checked first (`parallel.check_count`);
      ``out_dir/.lock`` keeps a second run out of `out_dir` meanwhile.
    - Tables are cached under ``out_dir/cache``. With a cluster, that folder
      must be on storage the workers share.
    - The run writes best.yaml, report.md, report.json and history.csv into
      `out_dir` (`report.write_outputs`). The figures are drawn by the
      caller: `mrvalve.plots.optimise.write_optimisation_figures`.
    - A search on the score alone (`score_only`) evaluates each design on what its requirements read
      (`point.evaluate_point`'s `scored`) and confirms the best with a full evaluation; `all_figures`
      evaluates every figure of every design instead (the reference path, 2–3× slower).
    """
    budget = check_count("--budget", DEFAULT_BUDGET if budget is None else budget)
    seed = check_count("--seed", seed, 0)  # numpy's random seeds are >= 0
    check_jobs(jobs)
    check_count("--coils", coils)
    out = Path(out_dir)
    study = load_study(config_path, coils, out / "cache")
    with folder_lock(out, config_path):
        started = time.perf_counter()
        scored = score_only(study.spec) and not all_figures
        runner_args = (jobs, cluster, progress, scored)
        method = "nsga2" if study.spec.multi else "differential_evolution"
        runner = (_run_nsga if study.spec.multi else _run_de)(study, budget, seed, runner_args)
        runner.finish()
        result = _result(study, runner, method, seed, budget, time.perf_counter() - started, out)
        return write_outputs(result, study, out)


def _result(study: Study, runner: _Runner, method: str, seed: int, budget: int, wall: float,
            out: Path) -> OptimisationResult:
    pareto = pareto_set(runner.results, study.spec.objectives) if study.spec.multi else ()
    best = found = runner.results[_best_index(runner, study.spec, pareto)]
    if runner.scored and best.error is None:  # every figure of the best design, on its whole table grid
        best = evaluate_design((study.raw, best.params, study.cache_dir, study.spec.constraints, False))
    requirements = best_requirements(study, best)
    binding = min(requirements, key=lambda r: r["margin"]) if requirements else None
    history = best_so_far(runner.results)
    return OptimisationResult(
        config=study.source, coils=study.coils, method=method, seed=seed, budget=budget,
        best_params=dict(best.params), best=best, feasible=bool(best.feasible and best.error is None),
        binding=None if binding is None else f"{binding['description']} ({binding['key']})",
        binding_margin=None if binding is None else float(binding["margin"]),
        requirements=tuple(requirements), history=history, evaluations=tuple(runner.results),
        objectives=study.spec.objectives, pareto=pareto,
        n_evaluations=len(runner.results), wall_time=wall, converged_at=converged(history),
        first_feasible_at=next((k for k, r in enumerate(runner.results, 1) if r.feasible), None),
        out_dir=str(out), scored=runner.scored, search_score=found.score,
    )


def best_requirements(study: Study, best: PointResult) -> list[dict[str, Any]]:
    """The requirements table of a design (kind, key, description, value, bound, unit, margin, passed)."""
    if best.error is not None:
        return []
    case = case_from_dict(best_config(study, best.params), source=study.source)
    evaluation, _ = tabulate_and_evaluate(case, study.cache_dir)
    return [r.row() for r in evaluation.requirements] + constraint_rows(best, study.spec.constraints)
