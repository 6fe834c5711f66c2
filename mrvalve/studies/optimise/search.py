"""The optimiser (`mrvalve optimise CONFIG --coils N`): search a template's design variables under the requirements.

The config's ``optimise:`` section names the variables by key path, with
bounds in config units (mm for lengths) or a list of choices, and the
objectives:

```yaml
optimise:
  variables:
    geometry.pole_length: {min: 16, max: 24}
    coils[{k}].turns: {min: 50, max: 800, integer: true}             # {k}: one variable per coil k < N
    coils[{k}].wire.diameter_mm: {choices: [0.2, 0.25, 0.315, 0.4]}   # discrete
  objectives: {score: max}          # or several figure columns: a Pareto set (NSGA-II)
  coil_templates: [...]             # optional: the coil dicts to build N coils from
```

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

Both optimisers are seeded. Both evaluate a population as one batch whose
results are put back in population order. So the same seed gives the same
designs, decisions and best design with any number of jobs, locally or on a
Dask cluster. Between ``jobs=1`` and more jobs the scores agree only to about
1e-8, not bit for bit. Joblib's worker processes run BLAS on one thread, this
process on all of them, and the stiff step response turns that round-off into
differences of the order of its tolerance.

`--coils N` and the config's coils (`coils_for`)
-----------------------------------------------
- N equal to the config's coil count keeps the coils as they are.
- Otherwise coil k of the new valve is a copy of ``optimise.coil_templates[k]``,
  or of the config's ``coils[k]`` when no templates are given. Past the end of
  that list it copies the last entry and is named ``coil<k+1>``. So N = 1 keeps
  the first coil, and N = 3 on the dual-coil valve adds ``coil3``, a copy of
  ``large``. The template places the coils in its window; copies that do not
  fit make unbuildable designs.
- Config coil j stands for new coil min(j, N − 1): a dropped coil hands its
  jobs to the last coil kept. The requirements follow:
  - ``response_*`` requirements name the stand-in;
  - with the default states, a state named after a coil becomes its
    stand-in's. State ``all`` stays ``all`` for N ≥ 2. For N = 1 it becomes
    the coil's own state, since the evaluator's states for one coil are
    ``off`` and the coil's name. So with one coil, the fast coil's response
    requirement and the blocking field of all coils both apply to that coil;
  - requirement ``state:`` values and the prefixes of objective columns
    (``all.…``, ``step_large.…``) are renamed the same way;
  - configured ``states:`` keep their names; their ``currents``/``on`` entries
    for dropped coils go to the stand-in unless it has its own.
- ``tables.currents`` entries follow their coils.

The table grid of each design
-----------------------------
A design's coil currents change with its turns and wire. So each coil's table
axis is re-spanned to that design's steady current I, as
``[-r·I, 0, …, I]``:
- the number of points comes from the config's ``tables.currents`` entry (11
  when absent);
- 0 A is always a grid point, so the off state is exact;
- the reverse reach r is 0 for one coil, since nothing drives it backwards.
  For several coils it is the larger of the configured ``-min/max`` (default
  ¼) and 1.1·Σ_{k≠j} N_k I_k / (N_j I_j). When all coils switch on together,
  transformer action drives a reverse current through the slower coil, and
  with tight coupling its ampere-turns can approach those of the others.

The same grid is written into best.yaml, so ``mrvalve evaluate best.yaml``
reproduces the optimiser's figures.
"""

from __future__ import annotations

import copy
import json
import math
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import ConfigError, MrvalveError
from ...geometry.templates import TEMPLATES
from ...io import keypath
from ...io.config import design_from_dict
from ...io.yamlsource import Section, load_yaml
from ..parallel import parallel_map
from ..point import PointResult, evaluate_point, with_params

DEFAULT_BUDGET = 400  # evaluations
DEFAULT_TABLE_STEPS = 11
UNBUILDABLE = 1e3  # DE objective of a design that cannot be built or evaluated (scores are ≥ −100 here)
INFEASIBLE = 1e6  # offset that ranks infeasible designs behind feasible ones for a figure objective
CONVERGED_WITHIN = 0.01  # margin: "converged" once the best score is this close to the final best
_REQ_MARGIN = re.compile(r"req(\d+)\..+\.margin$")


# -- the optimise section -------------------------------------------------------------------
@dataclass(frozen=True)
class Variable:
    """One design variable: a config key path with bounds (config units) or a list of choices."""

    key: str  # config key path, e.g. coils[0].turns
    low: float = 0.0
    high: float = 0.0
    integer: bool = False
    choices: tuple[Any, ...] = ()

    @property
    def integral(self) -> bool:
        """Whether the optimiser treats it as an integer (turns, or an index into the choices)."""
        return self.integer or bool(self.choices)

    @property
    def bounds(self) -> tuple[float, float]:
        """The search interval: (min, max), or (0, number of choices − 1) for an index."""
        return (0.0, float(len(self.choices) - 1)) if self.choices else (self.low, self.high)

    def value(self, x: float) -> Any:
        """The config value at search coordinate x (choices by nearest index, integers rounded)."""
        lo, hi = self.bounds
        x = float(np.clip(x, lo, hi))
        if self.choices:
            return self.choices[int(round(x))]
        if self.integer:
            return int(round(x))
        return float(f"{x:.6g}")

    def coordinate(self, value: Any) -> float | None:
        """The search coordinate of a config value, or None when it lies outside the bounds/choices."""
        if self.choices:
            return float(self.choices.index(value)) if value in self.choices else None
        if isinstance(value, bool) or not isinstance(value, int | float) or not self.low <= value <= self.high:
            return None
        return float(value)


@dataclass(frozen=True)
class Objective:
    """An objective column as configured, its column name for this coil count, min or max."""

    column: str  # figure column (or "score") after the --coils renaming
    sense: str  # min | max
    key: str  # config key path, for messages
    where: str  # file:line


@dataclass(frozen=True)
class OptimiseSpec:
    variables: tuple[Variable, ...]
    objectives: tuple[Objective, ...]

    @property
    def multi(self) -> bool:
        return len(self.objectives) > 1


def coils_for(raw: dict, n: int, templates: Sequence[dict] | None = None) -> tuple[dict, dict[str, str], dict]:
    """The config with `n` coils, and the old → new coil- and state-name maps (see the module docstring)."""
    old = [c["name"] for c in raw.get("coils", [])]
    if n == len(old):
        same = {name: name for name in old}
        return copy.deepcopy(raw), same, {}
    source = list(templates) if templates else raw["coils"]
    coils = [copy.deepcopy(source[min(k, len(source) - 1)]) for k in range(n)]
    used: set[str] = set()
    for k, coil in enumerate(coils):
        coil["name"] = _fresh(coil["name"] if k < len(source) else f"coil{k + 1}", used)
    coil_map = {name: coils[min(j, n - 1)]["name"] for j, name in enumerate(old)}
    out = copy.deepcopy(raw)
    out["coils"] = coils
    state_map = {} if "states" in raw else _default_state_map(coil_map, coils)
    if isinstance(raw.get("requirements"), list):
        out["requirements"] = [_renamed_requirement(r, coil_map, state_map) for r in raw["requirements"]]
    if "states" in raw:
        out["states"] = [_renamed_state(s, coil_map) for s in raw["states"]]
    _rename_table_entries(out, raw, old, [c["name"] for c in coils])
    return out, coil_map, state_map


def _fresh(name: str, used: set[str]) -> str:
    candidate, k = name, 1
    while candidate in used:
        k += 1
        candidate = f"{name}_{k}"
    used.add(candidate)
    return candidate


def _default_state_map(coil_map: dict[str, str], coils: list[dict]) -> dict[str, str]:
    states = {"off": "off", **coil_map}
    states["all"] = "all" if len(coils) > 1 else coils[0]["name"]
    return states


def _renamed_requirement(req: Any, coil_map: dict[str, str], state_map: dict[str, str]) -> Any:
    if not isinstance(req, dict):
        return req
    req = dict(req)
    if isinstance(req.get("coil"), str):
        req["coil"] = coil_map.get(req["coil"], req["coil"])
    if isinstance(req.get("state"), str):
        req["state"] = state_map.get(req["state"], req["state"])
    return req


def _renamed_state(state: Any, coil_map: dict[str, str]) -> Any:
    if not isinstance(state, dict):
        return state
    state = dict(state)
    if isinstance(state.get("on"), list):
        state["on"] = list(dict.fromkeys(coil_map.get(x, x) for x in state["on"]))
    if isinstance(state.get("currents"), dict):
        currents = {k: v for k, v in state["currents"].items() if coil_map.get(k, k) == k}
        for name, amps in state["currents"].items():
            currents.setdefault(coil_map.get(name, name), amps)
        state["currents"] = currents
    return state


def _rename_table_entries(out: dict, raw: dict, old: list[str], new: list[str]) -> None:
    entries = ((raw.get("tables") or {}).get("currents") or {}) if isinstance(raw.get("tables"), dict) else {}
    if not isinstance(entries, dict) or not entries:
        return
    renamed = {}
    for k, name in enumerate(new):
        stand_in = old[min(k, len(old) - 1)] if old else None
        if stand_in in entries:
            renamed[name] = copy.deepcopy(entries[stand_in])
    out["tables"] = {**out["tables"], "currents": renamed}


def optimise_spec(root: Section, raw: dict, coils: int, names: tuple[dict, dict]) -> OptimiseSpec:
    """Validate the ``optimise:`` section for `coils` coils; `raw` is the config with those coils."""
    sec = root.mapping("optimise")
    sec.reject_unknown(("variables", "objectives", "coil_templates"))
    variables = sec.mapping("variables")
    if not variables.key_names():
        raise variables.error("must name at least one variable, e.g. geometry.gap: {min: 0.4, max: 1.2}")
    out: list[Variable] = []
    for key in variables.key_names():
        out.extend(_variables(variables, key, raw, coils))
    seen = [v.key for v in out]
    for v in out:
        if seen.count(v.key) > 1:
            raise variables.error(f"{v.key} is given twice (after expanding {{k}})")
    return OptimiseSpec(tuple(out), _objectives(sec, *names))


def _variables(section: Section, key: str, raw: dict, coils: int) -> list[Variable]:
    spec = section.mapping(key)
    if re.search(r"\{(?!k\})", key):
        raise section.error("the only placeholder is {k} (one variable per coil k < N)", key)
    if spec.has("choices"):
        spec.reject_unknown(("choices",))
        choices = spec.child("choices").data
        if not isinstance(choices, list) or not choices or not all(_scalar(c) for c in choices):
            raise spec.error("must be a non-empty list of numbers or names", "choices")
        if len(set(map(repr, choices))) != len(choices):
            raise spec.error("lists a value twice", "choices")
        proto = Variable(key, choices=tuple(choices))
    else:
        proto = _bounded(spec, key)
    paths = [key.replace("{k}", str(k)) for k in range(coils)] if "{k}" in key else [key]
    for path in paths:
        problem = key_path_problem(raw, path)
        if problem:
            raise section.error(problem, key)
    return [Variable(path, proto.low, proto.high, proto.integer, proto.choices) for path in paths]


def _bounded(spec: Section, key: str) -> Variable:
    spec.reject_unknown(("min", "max", "integer"))
    low, high = spec.number("min"), spec.number("max")
    if high <= low:
        raise spec.error(f"must exceed min ({low:g})", "max")
    integer = spec.child("integer").data if spec.has("integer") else False
    if not isinstance(integer, bool):
        raise spec.error(f"must be true or false, got {integer!r}", "integer")
    if integer:
        low, high = float(math.ceil(low)), float(math.floor(high))
        if high <= low:
            raise spec.error("holds fewer than two integers between min and max", "max")
    return Variable(key, low, high, integer)


def _scalar(value: Any) -> bool:
    return isinstance(value, str) or (isinstance(value, int | float) and not isinstance(value, bool)
                                      and math.isfinite(value))


def key_path_problem(raw: dict, path: str) -> str | None:
    """Why `path` is not a settable key of config `raw` (None when it is).

    A key must exist already, or be a parameter of the geometry template, or be
    a wire size (``diameter_mm`` / ``awg``, which replaces the other).
    """
    parts = keypath.parts(path)
    if not parts or keypath.joined(parts) != path:
        return f"{path!r} is not a key path such as geometry.gap or coils[0].turns"
    node: Any = raw
    for depth, part in enumerate(parts):
        where = keypath.joined(parts[:depth]) or "the config"
        if part.startswith("["):
            index = int(part[1:-1])
            if not isinstance(node, list) or index >= len(node):
                count = len(node) if isinstance(node, list) else 0
                hint = "; --coils sets the number of coils" if where == "coils" else ""
                return f"{where} has no element {index} (it has {count}{hint})"
            node = node[index]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        elif depth == len(parts) - 1 and isinstance(node, dict) and _may_add(parts[:-1], part, node):
            return None
        else:
            return f"{where} has no key {part!r}"
    return None


def _may_add(parent: list[str], key: str, node: dict) -> bool:
    if parent == ["geometry"] and node.get("template") in TEMPLATES:
        return key in {p.name for p in TEMPLATES[node["template"]].parameters}
    return bool(parent) and parent[-1] == "wire" and key in ("diameter_mm", "awg")


def _objectives(sec: Section, coil_map: dict[str, str], state_map: dict[str, str]) -> tuple[Objective, ...]:
    objectives = sec.mapping("objectives", {"score": "max"})
    names = objectives.key_names()
    if not names:
        raise objectives.error("must name at least one objective, e.g. {score: max}")
    out = []
    for name in names:
        sense = objectives.string(name, choices=("min", "max"))
        if name == "score" and sense != "max":
            raise objectives.error("the score (smallest requirement margin) can only be maximised", name)
        path = f"{objectives.path}.{name}"
        column = _renamed_column(name, coil_map, state_map)
        out.append(Objective(column, sense, path, objectives.source.where(path)))
    return tuple(out)


def _renamed_column(column: str, coil_map: dict[str, str], state_map: dict[str, str]) -> str:
    """A figure column of the config's coils as named for the new coils (``step_large.x`` → ``step_small.x``)."""
    head, dot, rest = column.partition(".")
    if not dot or not coil_map:
        return column
    if head.startswith("step_"):
        name = head[5:]
        if name == "all" and len(set(coil_map.values())) == 1:
            name = next(iter(coil_map.values()))
        return f"step_{coil_map.get(name, name)}.{rest}"
    return f"{state_map.get(head, head)}.{rest}"


# -- one design point ------------------------------------------------------------------------
def table_currents(raw: dict, design) -> dict[str, list[float]]:
    """Each coil's table axis spanned to its steady current (A); see the module docstring."""
    coils = design.geometry.coils
    tables = raw.get("tables") if isinstance(raw.get("tables"), dict) else {}
    entries = tables.get("currents") if isinstance(tables.get("currents"), dict) else {}
    multi = len(coils) > 1
    amps = [c.operating_current or 0.0 for c in coils]
    turns = [sum(w.turns for w in c.windings) for c in coils]
    ampere_turns = [abs(i) * n for i, n in zip(amps, turns, strict=True)]
    out = {}
    for j, coil in enumerate(coils):
        steps, reach = _grid_shape(entries.get(coil.name), multi)
        if amps[j] <= 0:
            if coil.name in entries:
                out[coil.name] = entries[coil.name]
            continue
        reach = max(reach, 1.1 * (sum(ampere_turns) - ampere_turns[j]) / ampere_turns[j]) if multi else 0.0
        positive = np.linspace(0.0, amps[j], max(2, steps - (1 if reach > 0 else 0)))
        out[coil.name] = ([-reach * amps[j]] if reach > 0 else []) + [float(a) for a in positive]
    return out


def _grid_shape(entry: Any, multi: bool) -> tuple[int, float]:
    """(number of points, reverse reach as a fraction of the top) of a tables.currents entry."""
    default = 0.25 if multi else 0.0
    if isinstance(entry, list) and entry and all(_scalar(x) and not isinstance(x, str) for x in entry):
        top = max(entry)
        return len(entry), max(0.0, -min(entry) / top) if top > 0 else default
    if isinstance(entry, dict):
        steps = entry.get("steps", DEFAULT_TABLE_STEPS)
        top, low = entry.get("max"), entry.get("min", 0.0)
        reach = max(0.0, -low / top) if _number(top) and _number(low) and top > 0 else default
        return (steps if isinstance(steps, int) and steps > 1 else DEFAULT_TABLE_STEPS), reach
    return DEFAULT_TABLE_STEPS, default


def _number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def design_config(raw: dict, params: dict[str, Any]) -> dict:
    """The complete config of one design: `params` set, and the table grid spanned to its currents."""
    out = with_params(raw, params)
    try:
        design = design_from_dict(out, source="<design point>")
    except MrvalveError:
        return out  # evaluate_point records why it cannot be built
    tables = dict(out["tables"]) if isinstance(out.get("tables"), dict) else {}
    tables["currents"] = table_currents(out, design)
    out["tables"] = tables
    return out


def evaluate_design(job: tuple[dict, dict[str, Any], str | None]) -> PointResult:
    """Evaluate one design (picklable unit of work): (base config, parameters, table cache folder)."""
    raw, params, cache_dir = job
    return evaluate_point(design_config(raw, params), params, cache_dir)


# -- a run -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Study:
    """Everything a run needs: the N-coil base config, the validated spec, where tables are cached."""

    name: str
    source: str  # config file
    raw: dict  # the config with N coils, the optimise section removed
    spec: OptimiseSpec
    coils: int
    cache_dir: str
    n_constraints: int  # requirement results (NSGA-II constraints)

    def params(self, x: Sequence[float]) -> dict[str, Any]:
        """The config values at one search point."""
        return {v.key: v.value(xi) for v, xi in zip(self.spec.variables, x, strict=True)}

    def start(self) -> np.ndarray | None:
        """The config's own design as a search point, when every variable lies within its bounds."""
        out = []
        for v in self.spec.variables:
            try:
                value = _lookup(self.raw, v.key)
            except (KeyError, IndexError, TypeError):
                return None
            x = v.coordinate(value)
            if x is None:
                return None
            out.append(x)
        return np.array(out)


def _lookup(raw: dict, path: str) -> Any:
    node: Any = raw
    for part in keypath.parts(path):
        node = node[int(part[1:-1])] if part.startswith("[") else node[part]
    return node


def load_study(config_path: str | Path, coils: int, cache_dir: str | Path) -> Study:
    """Read a config and its ``optimise:`` section for `coils` coils (errors name file, line and key)."""
    if isinstance(coils, bool) or not isinstance(coils, int) or coils < 1:
        raise ConfigError("--coils", f"must be a whole number of coils >= 1, got {coils!r}")
    root = load_yaml(config_path)
    if not isinstance(root.data, dict) or not root.has("coils") or not root.items("coils"):
        raise root.error("needs a coils: list to optimise", "coils")
    for coil in root.items("coils"):
        if not isinstance(coil.data, dict):
            raise coil.error("each coil must be a mapping with name, turns and wire")
        coil.string("name")
    if not root.has("optimise"):
        raise root.error("is required by mrvalve optimise: give variables (key path: {min, max} or "
                         "{choices: [...]}) and objectives", "optimise")
    templates = _coil_templates(root)
    raw = {k: v for k, v in root.data.items() if k != "optimise"}
    raw, coil_map, state_map = coils_for(raw, coils, templates)
    spec = optimise_spec(root, raw, coils, (coil_map, state_map))
    raw = _one_wire_size(raw, spec.variables)
    return Study(str(raw.get("name", Path(config_path).stem)), str(config_path), raw, spec, coils,
                 str(cache_dir), _count_constraints(raw))


def _coil_templates(root: Section) -> list[dict] | None:
    sec = root.mapping("optimise")
    if not sec.has("coil_templates"):
        return None
    items = sec.items("coil_templates")
    if not items:
        raise sec.error("must list at least one coil", "coil_templates")
    for item in items:
        if not isinstance(item.data, dict):
            raise item.error("each coil template must be a coil mapping with name, turns and wire")
        item.string("name")
    return [item.data for item in items]


def _one_wire_size(raw: dict, variables: Sequence[Variable]) -> dict:
    """A wire-size variable replaces the other way of giving the size (awg ↔ diameter_mm)."""
    out = copy.deepcopy(raw)
    for v in variables:
        parent, _, last = v.key.rpartition(".")
        other = {"diameter_mm": "awg", "awg": "diameter_mm"}.get(last)
        if other and parent.endswith("wire"):
            wire = _lookup(out, parent)
            if isinstance(wire, dict):
                wire.pop(other, None)
    return out


def _count_constraints(raw: dict) -> int:
    count = 0
    for req in raw.get("requirements") or []:
        if not isinstance(req, dict):
            continue
        kind = req.get("kind")
        if kind == "envelope":
            count += sum(k in req for k in ("max_radius_mm", "max_length_mm"))
        elif kind == "dp_band":
            count += sum(k in req for k in ("lower", "upper"))
        else:
            count += 1
    return count


class _Runner:
    """Evaluates populations through `parallel_map` and records every evaluation, in population order."""

    def __init__(self, study: Study, jobs: int, cluster: str | None,
                 progress: Callable[[int, int], None] | None, planned: int):
        self.study, self.jobs, self.cluster = study, jobs, cluster
        self.progress, self.planned = progress, planned
        self.results: list[PointResult] = []
        self.batches: list[int] = []

    def evaluate(self, population: np.ndarray) -> list[PointResult]:
        """Evaluate each row of `population` (search coordinates); identical designs are evaluated once."""
        params = [self.study.params(x) for x in np.atleast_2d(population)]
        keys = [json.dumps(p, sort_keys=True, default=str) for p in params]
        unique = list(dict.fromkeys(keys))
        items = [(self.study.raw, params[keys.index(k)], self.study.cache_dir) for k in unique]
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
        for obj in self.study.spec.objectives:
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


def objective_values(result: PointResult, objectives: Sequence[Objective]) -> list[float] | None:
    """The objective columns of one design (config units), or None when it was not evaluated."""
    if result.error is not None:
        return None
    out = []
    for obj in objectives:
        value = result.score if obj.column == "score" else result.figures.get(obj.column)
        if value is None or not math.isfinite(value):
            return None
        out.append(float(value))
    return out


def constraint_values(result: PointResult, n: int) -> list[float]:
    """pymoo's G ≤ 0 form of the requirement margins: −margin each (feasible iff all ≤ 0)."""
    if result.error is not None:
        return [UNBUILDABLE] * n
    margins = sorted((int(m.group(1)), v) for k, v in result.figures.items() if (m := _REQ_MARGIN.match(k)))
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
@dataclass(frozen=True)
class ParetoMember:
    """A feasible design no other feasible design beats in every objective."""

    evaluation: int  # 1-based index into the history
    params: dict[str, Any]
    objectives: dict[str, float]  # column → value (config units)
    result: PointResult


@dataclass(frozen=True)
class OptimisationResult:
    """The outcome of `run_optimisation` (all figures in config units: mm, ms, kA/m, bar, W)."""

    config: str
    coils: int
    method: str  # differential_evolution | nsga2
    seed: int
    budget: int
    best_params: dict[str, Any]
    best: PointResult
    feasible: bool
    binding: str | None  # the requirement with the smallest margin at the best design
    binding_margin: float | None
    requirements: tuple[dict[str, Any], ...]  # the best design's requirements table
    history: tuple[tuple[int, float], ...]  # (evaluation, best score so far)
    evaluations: tuple[PointResult, ...]  # every evaluation, in order
    pareto: tuple[ParetoMember, ...]  # multi-objective runs only
    n_evaluations: int
    wall_time: float  # s
    converged_at: int | None  # first evaluation whose best-so-far score is within 0.01 of the final best
    first_feasible_at: int | None
    out_dir: str
    files: dict[str, str] = field(default_factory=dict)


def best_so_far(results: Sequence[PointResult]) -> tuple[tuple[int, float], ...]:
    """(evaluation, highest score up to it) for every evaluation (unbuildable designs count as −inf)."""
    best, out = -math.inf, []
    for k, r in enumerate(results, start=1):
        if r.error is None and not math.isnan(r.score):
            best = max(best, r.score)
        out.append((k, best))
    return tuple(out)


def pareto_set(results: Sequence[PointResult], objectives: Sequence[Objective]) -> tuple[ParetoMember, ...]:
    """The feasible, mutually non-dominated evaluations (the first of identical designs)."""
    candidates, seen = [], set()
    for k, r in enumerate(results, start=1):
        values = objective_values(r, objectives) if r.feasible else None
        key = json.dumps(r.params, sort_keys=True, default=str)
        if values is None or key in seen:
            continue
        seen.add(key)
        candidates.append((k, r, [v if o.sense == "min" else -v for v, o in zip(values, objectives, strict=True)]))
    out = []
    for k, r, f in candidates:
        if not any(dominates(g, f) for _, _, g in candidates):
            shown = {o.column: (v if o.sense == "min" else -v) for o, v in zip(objectives, f, strict=True)}
            out.append(ParetoMember(k, r.params, shown, r))
    return tuple(out)


def dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    """Whether objective vector `a` dominates `b` (all minimised): no worse anywhere, better somewhere."""
    return all(x <= y for x, y in zip(a, b, strict=True)) and any(x < y for x, y in zip(a, b, strict=True))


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


def _converged(history: Sequence[tuple[int, float]]) -> int | None:
    final = history[-1][1] if history else -math.inf
    if not math.isfinite(final):
        return None
    return next(k for k, best in history if best >= final - CONVERGED_WITHIN)


def run_optimisation(
    config_path: str | Path,
    coils: int,
    out_dir: str | Path,
    budget: int = DEFAULT_BUDGET,
    seed: int = 0,
    jobs: int = 1,
    cluster: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> OptimisationResult:
    """Optimise the config's ``optimise:`` variables for `coils` independently driven coils.

    - `budget` is the total number of design evaluations; the optimiser may
      stop earlier when its population has converged.
    - `seed` fixes the optimiser's random numbers. A seed gives the same
      designs and best design whatever `jobs` (local processes, −1 = every
      core) or `cluster` (a Dask scheduler address such as
      ``tcp://host:8786``) are. The scores agree to about 1e-8 (see the
      module docstring).
    - `progress(done, total)` is called after each evaluation.
    - Tables are cached under ``out_dir/cache``. With a cluster, that folder
      must be on storage the workers share.
    - The run writes best.yaml, report.md, report.json, history.csv,
      convergence.png and, for several objectives, pareto.png into `out_dir`.
    """
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ConfigError("--budget", f"must be a whole number of evaluations >= 1, got {budget!r}")
    out = Path(out_dir)
    study = load_study(config_path, coils, out / "cache")
    started = time.perf_counter()
    runner_args = (jobs, cluster, progress)
    method = "nsga2" if study.spec.multi else "differential_evolution"
    runner = (_run_nsga if study.spec.multi else _run_de)(study, budget, seed, runner_args)
    result = _result(study, runner, method, seed, budget, time.perf_counter() - started, out)
    from .report import write_outputs

    return write_outputs(result, study, out)


def _result(study: Study, runner: _Runner, method: str, seed: int, budget: int, wall: float,
            out: Path) -> OptimisationResult:
    pareto = pareto_set(runner.results, study.spec.objectives) if study.spec.multi else ()
    best = runner.results[_best_index(runner, study.spec, pareto)]
    requirements = best_requirements(study, best)
    binding = min(requirements, key=lambda r: r["margin"]) if requirements else None
    history = best_so_far(runner.results)
    return OptimisationResult(
        config=study.source, coils=study.coils, method=method, seed=seed, budget=budget,
        best_params=dict(best.params), best=best, feasible=bool(best.feasible and best.error is None),
        binding=None if binding is None else f"{binding['description']} ({binding['key']})",
        binding_margin=None if binding is None else float(binding["margin"]),
        requirements=tuple(requirements), history=history, evaluations=tuple(runner.results), pareto=pareto,
        n_evaluations=len(runner.results), wall_time=wall, converged_at=_converged(history),
        first_feasible_at=next((k for k, r in enumerate(runner.results, 1) if r.feasible), None),
        out_dir=str(out),
    )


def best_requirements(study: Study, best: PointResult) -> list[dict[str, Any]]:
    """The requirements table of a design (kind, key, description, value, bound, unit, margin, passed)."""
    if best.error is not None:
        return []
    from ...evaluation.evaluate import evaluate
    from ...evaluation.report import evaluation_summary

    design = design_from_dict(best_config(study, best.params), source=study.source)
    return evaluation_summary(evaluate(design, cached_table(design, study.cache_dir)))["requirements"]


def best_config(study: Study, params: dict[str, Any]) -> dict:
    """The complete config of a design, as best.yaml holds it (no optimise section)."""
    return design_config(study.raw, params)


def cached_table(design, cache_dir: str | Path):
    """The design's table from the evaluation cache (the layout of `evaluate_point`), else built now."""
    from ...solve import point_solver
    from ...tables.table import build_table, load_table

    folder = Path(cache_dir) / "tables" / design.magnetics_hash[:20]
    if (folder / "table.json").exists():
        return load_table(folder)
    return build_table(design, point_solver(design))
