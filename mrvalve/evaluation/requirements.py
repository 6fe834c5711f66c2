"""Requirements: each configured bound → value, bound, margin, pass/fail; and the design's score.

Margins are relative and positive when the requirement is met:
``(bound − value)/bound`` for an upper bound, ``(value − bound)/bound`` for a
lower bound. The score is the smallest margin over all requirements
(maximin): a design is feasible exactly when its score is ≥ 0, and among
feasible designs a higher score means more headroom on the tightest
requirement. With no requirements the score is 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..base.units import BAR
from ..design.model import Design


@dataclass(frozen=True)
class RequirementResult:
    kind: str
    key: str  # config key path
    description: str
    value: float  # in `unit`
    bound: float  # in `unit`
    unit: str
    margin: float  # relative, > 0 when met
    passed: bool

    def row(self) -> dict:
        """The requirement as a plain dict (kind, key, description, value, bound, unit, margin, passed)."""
        return {"kind": self.kind, "key": self.key, "description": self.description, "value": self.value,
                "bound": self.bound, "unit": self.unit, "margin": self.margin, "passed": self.passed}


def score(results: tuple[RequirementResult, ...]) -> float:
    """The smallest relative margin (≥ 0 iff every requirement is met)."""
    return min((r.margin for r in results), default=0.0)


def _result(req, description: str, value: float, bound: float, unit: str, upper: bool) -> RequirementResult:
    if not np.isfinite(value):
        margin = -np.inf
    else:
        margin = (bound - value) / abs(bound) if upper else (value - bound) / abs(bound)
    return RequirementResult(req.kind, req.key, description, float(value), float(bound), unit, float(margin),
                             bool(margin >= 0))


def check_requirements(design: Design, spec, states, steps) -> tuple[RequirementResult, ...]:
    """Evaluate every configured requirement on the computed states and step responses."""
    by_state = {s.state.name: s for s in states}
    by_step = {s.name: s for s in steps}
    out = []
    for req in spec.requirements:
        p = req.params
        if req.kind == "off_state_dp":
            st = by_state[req.state]
            value = _dp_at(st, p["flow"]) / BAR
            out.append(_result(req, f"ΔP at {p['flow'] * 1e3:g} L/s, state {req.state}", value, p["max"] / BAR,
                               "bar", upper=True))
        elif req.kind == "blocking_dp":
            st = by_state[req.state]
            flow = p["flow"] if p["flow"] is not None else spec.hydraulics.blocking_flow
            value = _dp_at(st, flow, blocking=p["flow"] is None) / BAR
            out.append(_result(req, f"blocking ΔP at {flow * 1e3:g} L/s, state {req.state}", value, p["min"] / BAR,
                               "bar", upper=False))
        elif req.kind in ("response_t95", "response_t63"):
            step = by_step.get(p["coil"])
            k = 1 if req.kind == "response_t95" else 0
            value = step.times[p["signal"]][k] * 1e3 if step is not None else float("nan")
            level = "95" if k else "63"
            out.append(_result(req, f"{p['coil']} coil {level} % {p['signal']} time after a supply step", value,
                               p["max"] * 1e3, "ms", upper=True))
        elif req.kind == "gap_field":
            st = by_state[req.state]
            out.append(_result(req, f"gap |H| over the poles, state {req.state}", st.gap_h_active / 1e3,
                               p["min"] / 1e3, "kA/m", upper=False))
        elif req.kind == "dynamic_range":
            st, off = by_state[req.state], _off_state(by_state)
            ratio = _dp_at(st, p["flow"]) / _dp_at(off, p["flow"])
            out.append(_result(req, f"ΔP on/off at {p['flow'] * 1e3:g} L/s, state {req.state}", ratio, p["min"],
                               "", upper=False))
        elif req.kind == "power":
            st = by_state[req.state]
            out.append(_result(req, f"coil power, state {req.state}", st.power, p["max"], "W", upper=True))
        elif req.kind == "envelope":
            r_max, z_min, z_max = design.geometry.device_extent()
            if p["max_radius"] is not None:
                out.append(_result(req, "outer radius", r_max * 1e3, p["max_radius"] * 1e3, "mm", upper=True))
            if p["max_length"] is not None:
                out.append(_result(req, "overall length", (z_max - z_min) * 1e3, p["max_length"] * 1e3, "mm",
                                   upper=True))
        elif req.kind == "dp_band":
            out.extend(_band_results(req, by_state[req.state]))
    return tuple(out)


def _off_state(by_state):
    for st in by_state.values():
        if not any(st.state.currents):
            return st
    raise KeyError("a dynamic_range requirement needs an off state (all currents 0)")


def _dp_at(st, flow: float, blocking: bool = False) -> float:
    if blocking:
        return st.blocking_dp
    return float(np.interp(flow, st.flows, st.dp.total))


def _band_results(req, st) -> list[RequirementResult]:
    out = []
    for side, (q, dp) in req.params.items():
        inside = (st.flows >= q[0]) & (st.flows <= q[-1])
        if not np.any(inside):
            continue
        bound = np.interp(st.flows[inside], q, dp)
        ours = st.dp.total[inside]
        rel = (bound - ours) / bound if side == "upper" else (ours - bound) / bound
        worst = int(np.argmin(rel))
        flow = st.flows[inside][worst] * 1e3
        out.append(RequirementResult(
            req.kind, req.key, f"ΔP {'below' if side == 'upper' else 'above'} the {side} band curve, state "
            f"{req.state} (worst at {flow:.3g} L/s)", float(ours[worst] / BAR), float(bound[worst] / BAR), "bar",
            float(rel[worst]), bool(rel[worst] >= 0)))
    return out
