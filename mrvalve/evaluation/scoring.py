"""What a design's score reads: the states, supply steps and table nodes its requirements name.

An optimiser scores hundreds of designs and reports the figures of one. The
score (`requirements.score`) reads only the states and step responses its
requirements name, and those read only some nodes of the lookup table:

- a state reads the table at its currents: the node itself when the currents
  lie on the grid (the optimiser's grids are spanned so that they do), else the
  corners of the grid cell around it;
- a one-coil supply step (lumped response) reads that coil's axis between 0 A
  and its steady current, with every other coil at 0 A: the Hermite λ(i) between
  two nodes depends on those two nodes only, so the response is the full grid's;
- a step on several coils reads their whole axes, since the currents may swing
  anywhere in them; an eddy-current (transient) step reads the table only at its
  steady currents.

`scored_spec` keeps those states, steps and step signals, and `scored_axes`
picks the sub-grid (a tensor product of node subsets) that holds every node
they read. `scored_parts` splits the work further: one sub-grid per supply
step and one for the states, since the nodes a step and a state read do not
make a tensor grid together (the thesis optimisation: the small coil's axis at
0 A of the large, and the one node of both coils on, 4 nodes where one sub-grid
needs 6). `merged` joins the parts' evaluations into the design's. Tables built
on those sub-grids give the same score as the full table, to the field solver's
tolerance: the nodes are the same, only their Newton warm starts differ.
tests/studies/test_scoring.py checks it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..design.model import Design
from .evaluate import Evaluation
from .requirements import check_requirements, score
from .spec import EvalSpec
from .stepmodel import step_model

RESPONSE_KINDS = ("response_t95", "response_t63")
STATE_KINDS = ("off_state_dp", "blocking_dp", "gap_field", "dynamic_range", "power", "dp_band")
ON_NODE_RTOL = 1e-9  # of the axis span: a current this close to a node reads that node alone


def scored_spec(spec: EvalSpec) -> EvalSpec:
    """`spec` with only the states, supply steps and step signals its requirements read.

    A ``dynamic_range`` requirement also reads the off state (every current 0).
    With no requirements nothing is kept: the score is then 0 whatever the design.
    """
    states = {r.state for r in spec.requirements if r.kind in STATE_KINDS}
    if any(r.kind == "dynamic_range" for r in spec.requirements):
        states |= {s.name for s in spec.states if not any(s.currents)}
    responses = [r for r in spec.requirements if r.kind in RESPONSE_KINDS]
    steps = tuple(dict.fromkeys(r.params["coil"] for r in responses))
    signals = tuple(dict.fromkeys(r.params["signal"] for r in responses))
    return replace(spec, states=tuple(s for s in spec.states if s.name in states), steps=steps, signals=signals)


def scored_axes(spec: EvalSpec, coil_names: tuple[str, ...], axes: tuple[np.ndarray, ...],
                steady: dict[str, float]) -> tuple[np.ndarray, ...]:
    """The sub-grid of `axes` (A, one per coil in `coil_names` order) holding every node `spec` reads.

    `steady` maps each driven coil to its steady step current V/(R + Rs) (A).
    `spec` is a `scored_spec`; its steps name coils (or ``all``).
    """
    steady_only = step_model(spec.response).steady_only
    picked: list[set[int]] = [set() for _ in axes]
    for state in spec.states:
        _add_point(picked, axes, state.currents)
    for step in spec.steps or ():
        driven = coil_names if step == "all" else (step,)
        if steady_only:
            _add_point(picked, axes, [steady[n] if n in driven else 0.0 for n in coil_names])
            continue
        for k, (name, axis) in enumerate(zip(coil_names, axes, strict=True)):
            if name not in driven:
                picked[k] |= _nodes_around(axis, 0.0)
            elif len(driven) > 1:
                picked[k] |= set(range(len(axis)))
            else:
                picked[k] |= _nodes_between(axis, 0.0, steady[name])
    return tuple(axis[sorted(nodes)] if nodes else axis[:1] for axis, nodes in zip(axes, picked, strict=True))


@dataclass(frozen=True)
class Part:
    """A share of a scored evaluation: the states or the one step of `spec`, on the table sub-grid `axes` (A)."""

    spec: EvalSpec
    axes: tuple[np.ndarray, ...]


def scored_parts(spec: EvalSpec, coil_names: tuple[str, ...], axes: tuple[np.ndarray, ...],
                 steady: dict[str, float]) -> tuple[Part, ...]:
    """One `Part` per supply step of the `scored_spec` `spec`, then one for its states (when it has any and no
    step's sub-grid holds their nodes; one coil: its step's axis holds its state).

    A part's spec has no requirements: `merged` checks them on the joined states and steps.
    """
    steps = [replace(spec, states=(), steps=(step,), requirements=()) for step in spec.steps or ()]
    parts = [Part(s, scored_axes(s, coil_names, axes, steady)) for s in steps]
    if not spec.states:
        return tuple(parts)
    states = replace(spec, steps=(), requirements=())
    own = scored_axes(states, coil_names, axes, steady)
    for k, part in enumerate(parts):  # a step's sub-grid that holds the states' nodes serves them too
        if all(np.isin(a, b).all() for a, b in zip(own, part.axes, strict=True)):
            parts[k] = Part(replace(part.spec, states=states.states), part.axes)
            return tuple(parts)
    return (*parts, Part(states, own))


def merged(design: Design, spec: EvalSpec, parts: list[Evaluation]) -> Evaluation:
    """The evaluation of `design` under `spec` from its parts' evaluations (`scored_parts`, in that order)."""
    states = tuple(s for part in parts for s in part.states)
    steps = tuple(s for part in parts for s in part.steps)
    results = check_requirements(design, spec, states, steps)
    return Evaluation(valve=design.name, annulus=parts[0].annulus, states=states, steps=steps, requirements=results,
                      feasible=all(r.passed for r in results), score=score(results))


def _add_point(picked: list[set[int]], axes: tuple[np.ndarray, ...], currents) -> None:
    for nodes, axis, current in zip(picked, axes, currents, strict=True):
        nodes |= _nodes_around(axis, float(current))


def _nodes_around(axis: np.ndarray, x: float) -> set[int]:
    """The node at x (A), or the two nodes around it (the end node when x lies outside the axis)."""
    tol = ON_NODE_RTOL * max(float(axis[-1] - axis[0]), 1e-300)
    on = np.flatnonzero(np.abs(axis - x) <= tol)
    if len(on):
        return {int(on[0])}
    j = int(np.clip(np.searchsorted(axis, x) - 1, 0, max(len(axis) - 2, 0)))
    return {j, min(j + 1, len(axis) - 1)}


def _nodes_between(axis: np.ndarray, a: float, b: float) -> set[int]:
    """Every node of `axis` inside [min(a, b), max(a, b)] (A), and the nodes around both ends."""
    lo, hi = min(a, b), max(a, b)
    inside = {int(k) for k in np.flatnonzero((axis >= lo) & (axis <= hi))}
    return inside | _nodes_around(axis, lo) | _nodes_around(axis, hi)
