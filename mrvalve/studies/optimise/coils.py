"""The config for ``--coils N`` (`coils_for`), and the table current grid of each design (`table_currents`).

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
import math
from collections.abc import Sequence
from typing import Any

from ...evaluation import figures
from ...tables.grid import DEFAULT_STEPS, REVERSE_REACH, span_axis

DEFAULT_TABLE_STEPS = DEFAULT_STEPS  # table currents per coil when tables.currents gives no entry


def coils_for(raw: dict, n: int, templates: Sequence[dict] | None = None) -> tuple[dict, dict[str, str], dict]:
    """The config with `n` coils, and the old → new coil- and state-name maps (see the module docstring).

    The maps also rename the objective columns (`renamed_column`).
    """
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


def renamed_column(column: str, coil_map: dict[str, str], state_map: dict[str, str]) -> str:
    """A figure column of the config's coils as named for the new coils (``step_large.x`` → ``step_small.x``)."""
    if not coil_map:
        return column
    steps = dict(coil_map)
    if len(set(coil_map.values())) == 1:  # one coil left: the step on all coils is its step
        steps.setdefault("all", next(iter(coil_map.values())))
    return figures.renamed_column(column, state_map, steps)


def table_currents(raw: dict, design) -> dict[str, list[float]]:
    """Each coil's table axis (A), spanned to the steady current of `design`; see the module docstring.

    `raw` is the design's config, whose ``tables.currents`` entries give the
    number of points and the reverse reach.
    """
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
        below = 1 if reach > 0 else 0  # one point at the reverse reach
        out[coil.name] = span_axis(amps[j], max(2, steps - below), reach, below).tolist()
    return out


def _grid_shape(entry: Any, multi: bool) -> tuple[int, float]:
    """(number of points, reverse reach as a fraction of the top) of a tables.currents entry."""
    default = REVERSE_REACH if multi else 0.0
    if isinstance(entry, list) and entry and all(_finite_number(x) for x in entry):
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


def _finite_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
