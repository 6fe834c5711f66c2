"""The `sweep:` section of a config: which key paths vary, over which values, and how points are formed.

```yaml
sweep:
  mode: grid                      # grid (full factorial, the default) | zip (parameters advance together)
  parameters:                     # key path → values (config units: mm, A, L/s, ...)
    geometry.gap: [0.4, 0.51, 0.6]                        # a list (any values, taken as given)
    geometry.core_radius: {start: 24, stop: 30, step: 2}  # a range; stop included when it lands on a step
    coils[0].turns: {min: 150, max: 250, num: 3}          # evenly spaced; turns, awg, stages stay integers
    coils[1].wire.diameter_mm: {min: 0.3, max: 0.5, num: 3, log: true}   # geometrically spaced
  sample: {method: lhs, n: 20, seed: 1}   # optional: lhs | random sample instead of grid / zip
  best: 5                                 # how many of the best designs to write as configs
```

With `sample`, lists and ranges are drawn from as discrete choices, and
``{min, max, num}`` parameters as the continuous interval min … max
(log-uniform with ``log: true``; ``num`` is then unused). Key paths are
checked against the base config before anything runs, and so are the
settings every point shares (``tables:``, the evaluation's sections): a
mistake there fails with its file and line instead of failing every point.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..base.errors import ConfigError, MrvalveError
from ..design.parser import design_from_dict
from ..evaluation.spec import eval_spec
from ..io.keypath import delete_key, is_key_path, set_key
from ..io.yamlsource import Section, load_yaml
from .point import check_shared_settings, related, with_params

INTEGER_KEYS = ("turns", "awg", "stages")  # last key-path parts whose values are whole numbers
NON_DESIGN_SECTIONS = ("sweep", "optimise")  # stripped from the config before a point is built
_RANGE_KEYS = ("start", "stop", "step")
_SPACE_KEYS = ("min", "max", "num", "log")


@dataclass(frozen=True)
class Parameter:
    """One swept key path.

    `values` are the grid values; `interval` is (low, high) for a
    ``{min, max, num}`` parameter, which a sample draws from continuously.
    """

    path: str
    values: tuple[Any, ...]
    interval: tuple[float, float] | None = None
    log: bool = False

    @property
    def integer(self) -> bool:
        return _integer_key(self.path)


@dataclass(frozen=True)
class Sample:
    method: str  # "lhs" or "random"
    n: int
    seed: int


@dataclass(frozen=True)
class SweepSpec:
    mode: str  # "grid" or "zip"
    parameters: tuple[Parameter, ...]
    sample: Sample | None
    best: int


@dataclass(frozen=True)
class SweepPlan:
    """A parsed sweep: the base config (sweep section removed), its spec and the expanded points."""

    source: str
    raw: dict  # the whole file as read
    base: dict  # what every point starts from
    spec: SweepSpec
    points: tuple[dict[str, Any], ...]  # in expansion order, duplicates removed
    duplicates: int  # points dropped because an earlier point had the same parameters


# -- parsing ------------------------------------------------------------------------------------
def parse_sweep(root: Section) -> SweepSpec:
    """Read and validate the ``sweep:`` section of a parsed config."""
    sec = root.mapping("sweep")
    sec.reject_unknown(("mode", "parameters", "sample", "best"))
    mode = sec.string("mode", "grid", choices=("grid", "zip"))
    pars = sec.mapping("parameters")
    if not pars.key_names():
        raise sec.error("must list at least one key path to vary, e.g. {geometry.gap: [0.4, 0.5]}", "parameters")
    parameters = tuple(_parameter(pars, path) for path in pars.key_names())
    sample = _sample(sec) if sec.has("sample") else None
    if sample is not None and mode == "zip":
        raise sec.error("cannot be zip together with sample: a sample draws from the whole parameter box", "mode")
    if mode == "zip":
        _check_zip_lengths(pars, parameters)
    best = sec.integer("best", 5)
    if best < 0:
        raise sec.error(f"must be >= 0, got {best}", "best")
    return SweepSpec(mode, parameters, sample, best)


def _parameter(pars: Section, path: str) -> Parameter:
    if not is_key_path(path):
        raise pars.error("is not a key path such as geometry.gap or coils[0].wire.awg", path)
    sub = pars.child(path)
    integer = _integer_key(path)
    if isinstance(sub.data, list):
        if not sub.data:
            raise sub.error("must list at least one value")
        return Parameter(path, tuple(sub.data))
    if not isinstance(sub.data, dict):
        raise sub.error("must be a list of values, {start, stop, step} or {min, max, num[, log]}")
    if any(k in sub.data for k in _RANGE_KEYS):
        sub.reject_unknown(_RANGE_KEYS)
        return Parameter(path, _range_values(sub, integer))
    sub.reject_unknown(_SPACE_KEYS)
    return _spaced(sub, path, integer)


def _integer_key(path: str) -> bool:
    """Whether the key path ends in a key that takes whole numbers (turns, awg, stages)."""
    return re.split(r"[.\[]", path)[-1] in INTEGER_KEYS


def _range_values(sub: Section, integer: bool) -> tuple[Any, ...]:
    """start, start + step, … up to stop (included when it lands on a step, within 1e-9 of a step)."""
    start, stop, step = (sub.number(k) for k in _RANGE_KEYS)
    if step <= 0:
        raise sub.error(f"must be > 0, got {step:g}", "step")
    if stop < start:
        raise sub.error(f"must be >= start ({start:g}), got {stop:g}", "stop")
    count = math.floor((stop - start) / step + 1e-9) + 1
    values = [_clean(start + k * step) for k in range(count)]
    whole = all(isinstance(sub.child(k).data, int) for k in _RANGE_KEYS)
    return tuple(_whole(values) if integer or whole else values)


def _spaced(sub: Section, path: str, integer: bool) -> Parameter:
    low, high = sub.number("min"), sub.number("max")
    num = sub.integer("num", positive=True)
    log = sub.child("log").data if sub.has("log") else False
    if not isinstance(log, bool):
        raise sub.error(f"must be true or false, got {log!r}", "log")
    if high < low:
        raise sub.error(f"must be >= min ({low:g}), got {high:g}", "max")
    if log and low <= 0:
        raise sub.error(f"must be > 0 for log: true, got {low:g}", "min")
    values = np.geomspace(low, high, num) if log else np.linspace(low, high, num)
    cleaned = [_clean(v) for v in values]
    return Parameter(path, tuple(_whole(cleaned) if integer else cleaned), (low, high), log)


def _sample(sec: Section) -> Sample:
    sub = sec.mapping("sample")
    sub.reject_unknown(("method", "n", "seed"))
    seed = sub.integer("seed", 0)
    if seed < 0:
        raise sub.error(f"must be a whole number >= 0 (numpy's random seeds are), got {seed}", "seed")
    return Sample(sub.string("method", "lhs", choices=("lhs", "random")), sub.integer("n", positive=True), seed)


def _check_zip_lengths(pars: Section, parameters: tuple[Parameter, ...]) -> None:
    first = parameters[0]
    for p in parameters[1:]:
        if len(p.values) != len(first.values):
            raise pars.error(
                f"has {len(p.values)} values but {first.path} has {len(first.values)}; "
                "mode: zip advances the parameters together, so they need equal lengths", p.path)


def _clean(value: float) -> float:
    """Round off the last digits of binary arithmetic (0.30000000000000004 → 0.3)."""
    return float(f"{float(value):.12g}")


def _whole(values: list[float]) -> list[int]:
    """Rounded to integers, repeated values dropped, order kept."""
    return list(dict.fromkeys(int(round(v)) for v in values))


# -- expansion ----------------------------------------------------------------------------------
def expand(spec: SweepSpec) -> list[dict[str, Any]]:
    """The sweep's points as key path → value mappings, in a fixed order.

    grid: full factorial, the last parameter varying fastest; zip: the k-th
    values together; sample: `n` draws of the parameter box.
    """
    names = [p.path for p in spec.parameters]
    if spec.sample is not None:
        rows = _sampled(spec.parameters, spec.sample)
    elif spec.mode == "zip":
        rows = list(zip(*(p.values for p in spec.parameters), strict=True))
    else:
        rows = list(itertools.product(*(p.values for p in spec.parameters)))
    return [dict(zip(names, row, strict=True)) for row in rows]


def _sampled(parameters: tuple[Parameter, ...], sample: Sample) -> list[tuple[Any, ...]]:
    """Latin-hypercube (scipy.stats.qmc) or uniform random points of the unit cube, mapped to the box."""
    d = len(parameters)
    if sample.method == "lhs":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d, rng=np.random.default_rng(sample.seed)).random(sample.n)
    else:
        unit = np.random.default_rng(sample.seed).random((sample.n, d))
    return [tuple(_from_unit(p, float(u)) for p, u in zip(parameters, row, strict=True)) for row in unit]


def _from_unit(p: Parameter, u: float) -> Any:
    """The value at fraction u ∈ [0, 1) of a parameter's range (a choice for lists and ranges)."""
    if p.interval is None:
        return p.values[min(int(u * len(p.values)), len(p.values) - 1)]
    low, high = p.interval
    value = low * (high / low) ** u if p.log else low + u * (high - low)
    return int(round(value)) if p.integer else _clean(value)


def point_id(params: dict[str, Any]) -> str:
    """A stable 12-hex-digit id of a point's parameters (key order does not matter)."""
    text = json.dumps(params, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


# -- the plan: config + spec + points, checked against the base config ----------------------------
def load_sweep(path: str | Path) -> SweepPlan:
    """Read a config with a ``sweep:`` section, check its key paths and expand its points."""
    root = load_yaml(path)
    if not isinstance(root.data, dict):
        raise root.error("the config must be a mapping of sections (geometry, coils, sweep, ...)")
    spec = parse_sweep(root)
    base = base_config(root.data, spec)
    _check_paths(root, base, spec)
    expanded = expand(spec)
    points = list({point_id(params): params for params in expanded}.values())  # first occurrences, in order
    check_shared_settings((with_params(base, p) for p in points), [p.path for p in spec.parameters],
                          root.source.where, every_point=True)
    return SweepPlan(str(path), copy.deepcopy(root.data), base, spec, tuple(points), len(expanded) - len(points))


def base_config(raw: dict, spec: SweepSpec) -> dict:
    """The config every point starts from: without sweep/optimise, and without wire keys a swept one replaces.

    Sweeping ``…wire.awg`` removes the base's ``…wire.diameter_mm`` (and the
    other way round) and any ``outer_diameter_mm``, which belonged to the old wire.
    """
    base = {k: copy.deepcopy(v) for k, v in raw.items() if k not in NON_DESIGN_SECTIONS}
    swept = {p.path for p in spec.parameters}
    for path in swept:
        match = re.fullmatch(r"(.*\.wire)\.(awg|diameter_mm)", path)
        if match is None:
            continue
        other = "diameter_mm" if match.group(2) == "awg" else "awg"
        for key in (other, "outer_diameter_mm"):
            if f"{match.group(1)}.{key}" not in swept:
                delete_key(base, f"{match.group(1)}.{key}")
    return base


def _check_paths(root: Section, base: dict, spec: SweepSpec) -> None:
    """Every swept key path must name a key the config may have; typos in the base config fail here too."""
    pars = root.mapping("sweep").mapping("parameters")
    for p in spec.parameters:
        try:
            trial = set_key(base, p.path, p.values[0])
        except MrvalveError as exc:
            raise pars.error(f"is not a key of the config: {str(exc).split(': ', 1)[-1]}", p.path) from None
        problem = _unknown_key(trial)
        if problem is not None and related(problem.key, p.path):
            raise pars.error(f"is not a key of the config: {problem.key}: {problem.message}", p.path)
    problem = _unknown_key(base)
    if problem is not None:
        raise ConfigError(problem.key, problem.message, root.source.where(problem.key))


def _unknown_key(raw: dict) -> ConfigError | None:
    """The config's first unknown-key error, if any; other mistakes are left to each point to report."""
    try:
        eval_spec(design_from_dict(raw))
    except ConfigError as exc:
        return exc if exc.message.startswith("unknown key") else None
    except MrvalveError:
        return None
    return None

