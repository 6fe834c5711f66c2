"""The field-induced pressure drop from a gap |H| profile: the one path every stage uses.

The static states, the lumped step response and the eddy-current solver all turn a
profile (z in m, |H| in A/m) into ΔP (Pa) with `pressure_drop_for`, and a quasi-static
ΔP into what a gauge sees with `lagged_field_dp`.
"""

from __future__ import annotations

import numpy as np

from ..design.model import Design
from ..geometry.model import fluid_band
from ..hydraulics.annulus import Annulus, PressureDrop, field_drops, pressure_drop
from ..hydraulics.dynamics import pressure_build_up
from ..magnetics.solution import ProbeResult
from ..magnetics.transient import GapPressure
from ..tables.table import Table, grid_interpolator
from .response import StepResponse, step_response
from .spec import EvalSpec


def gap_annulus(design: Design, extra_length: float = 0.0, probe: str = "gap") -> Annulus:
    """The annular gap around a probe: width and mean radius from the geometry, length of the probe (m)."""
    geometry = design.geometry
    p = next((x for x in geometry.probes if x.name == probe), geometry.probes[0])
    r_in, r_out = fluid_band(p, geometry, lambda m: design.materials[m].kind == "fluid")
    return Annulus(gap=r_out - r_in, mean_radius=0.5 * (r_in + r_out), length=p.length + extra_length)


def model_options(spec: EvalSpec) -> dict:
    """The configured pressure-model constants, as keyword arguments of `hydraulics.pressure_drop`."""
    hyd, fluid = spec.hydraulics, spec.fluid
    return {"c": hyd.c, "scale_C": hyd.c_scale, "minor_k": hyd.minor_loss_k, "density": fluid.density}


def pressure_drop_for(spec: EvalSpec, annulus: Annulus, flows, z, h) -> PressureDrop:
    """ΔP (Pa) of `flows` (m³/s) with the |H| profile (z m, h A/m), every configured correction included."""
    fluid, hyd = spec.fluid, spec.hydraulics
    return pressure_drop(hyd.model, np.atleast_1d(flows), annulus, z, h, fluid.yield_stress, fluid.viscosity_law,
                         field_loss_flow=hyd.field_loss_flow, field_loss_form=hyd.field_loss_form,
                         field_loss_exponent=hyd.field_loss_exponent, offset=hyd.offset, **model_options(spec))


def valve_slope(spec: EvalSpec, annulus: Annulus, flow: float, z, h) -> float:
    """∂ΔP/∂Q (Pa·s/m³) of the whole valve at `flow` (m³/s) with the |H| profile (z, h)."""
    dq = 1e-3 * flow if flow > 0 else 1e-9
    drops = pressure_drop_for(spec, annulus, [flow, flow + dq], z, h).total
    return float((drops[1] - drops[0]) / dq)


def lagged_field_dp(spec: EvalSpec, annulus: Annulus, table: Table, probe: str, flow: float, t: np.ndarray,
                    field_dp: np.ndarray, final_currents) -> np.ndarray:
    """The field-induced ΔP (Pa) a gauge sees: `field_dp` (quasi-static, Pa on `t`, s) through the fluid's and
    the hydraulics' lags (hydraulics.dynamics).

    The valve's slope ∂ΔP/∂Q is taken at no field and at the final currents
    (A, from the table) and interpolated in between by the progress of the
    quasi-static field ΔP.
    """
    fluid, hyd = spec.fluid, spec.hydraulics
    if fluid.chain_time <= 0.0 and hyd.compliance <= 0.0:
        return field_dp
    slope = 0.0
    if hyd.compliance > 0.0:
        z, h = table.profile(probe, _clip(table, final_currents))
        s_off = valve_slope(spec, annulus, flow, z, np.zeros_like(h))
        s_on = valve_slope(spec, annulus, flow, z, h)
        span = field_dp[-1] - field_dp[0]
        progress = (field_dp - field_dp[0]) / span if span != 0 else np.ones_like(field_dp)
        slope = s_off + (s_on - s_off) * np.clip(progress, 0.0, 1.0)
    return pressure_build_up(t, field_dp, slope, fluid.chain_time, hyd.compliance, fluid.chain_slow_time,
                             fluid.chain_slow_fraction)


def _clip(table: Table, currents) -> list[float]:
    return [float(np.clip(i, a[0], a[-1])) for i, a in zip(currents, table.axes, strict=True)]


def field_dp_along(table: Table, resp: StepResponse, spec: EvalSpec, annulus: Annulus, probe: str, flow: float,
                   samples: int = 240) -> np.ndarray:
    """Quasi-static field-induced ΔP (Pa) at `flow` (m³/s) along the response.

    The pressure model runs on `samples` instants (every solver step early on,
    evenly spread later) and is interpolated linearly onto all of `resp.t`:
    the signal is smooth, and this keeps an evaluation well under a second.
    """
    t = resp.t
    pick = np.unique(np.concatenate([
        np.searchsorted(t, np.geomspace(max(t[1], 1e-9), t[-1], samples // 2)),
        np.linspace(0, len(t) - 1, samples // 2).astype(int),
    ]).clip(0, len(t) - 1))
    z, h = table.profiles[probe]
    profiles = grid_interpolator(table.axes, h)(np.array([_clip(table, resp.currents[idx]) for idx in pick]))
    return np.interp(t, t[pick], profile_field_dp(spec, annulus, flow, z, profiles))


def profile_field_dp(spec: EvalSpec, annulus: Annulus, flow: float, z, profiles) -> np.ndarray:
    """Quasi-static field-induced ΔP (Pa) at `flow` (m³/s) of each |H| profile (rows of `profiles`, A/m, on z m):
    `pressure_drop_for`'s field part, all profiles in one pass."""
    fluid, hyd = spec.fluid, spec.hydraulics
    return field_drops(hyd.model, flow, annulus, z, profiles, fluid.yield_stress, fluid.viscosity_law, c=hyd.c,
                       field_loss_flow=hyd.field_loss_flow, field_loss_form=hyd.field_loss_form,
                       field_loss_exponent=hyd.field_loss_exponent)


def supply_step(design: Design, table: Table, voltages: dict[str, float],
                duration: float | None = None) -> tuple[Table, StepResponse]:
    """(table sliced at 0 A for the idle coils, step response) after stepping the supplies (V) of `voltages`.

    Coils not in `voltages` stay open-circuit (switch off, flyback diode
    blocking), so they carry no current; the driven coils see their winding
    and source resistances (Ω). A coil with `heating` warms during the step: its winding resistance rises
    from `resistance` to `hot_resistance` with the heating's thermal time constant. `duration` (s): see
    `step_response` (left None, a heated coil runs until its thermal sag has settled too).
    """
    coils = design.geometry.coils
    sub = idle_sliced(design, table, voltages)
    keep = sub.coil_names
    heated = [c for c in coils if c.name in keep and c.hot_resistance != c.resistance]
    resp = step_response(sub, voltages, resistance={c.name: c.resistance for c in coils if c.name in keep},
                         source_resistance={c.name: c.source_resistance for c in coils if c.name in keep},
                         duration=duration, hot_resistance={c.name: c.hot_resistance for c in heated},
                         thermal_time_constant={c.name: c.heating.time_constant for c in heated})
    return sub, resp


def idle_sliced(design: Design, table: Table, voltages: dict[str, float]) -> Table:
    """`table` sliced at 0 A for every coil not in `voltages` (open-circuit, so it carries no current)."""
    return table.slice({c.name: 0.0 for c in design.geometry.coils if c.name not in voltages})


def step_field_dp(spec: EvalSpec, annulus: Annulus, table: Table, probe: str, flow: float,
                  resp: StepResponse) -> np.ndarray:
    """The field-induced ΔP (Pa) a gauge sees at `flow` (m³/s) along `resp` (on `table`, as `supply_step` gives):
    `field_dp_along` through `lagged_field_dp`, on `resp.t` (s)."""
    quasi_static = field_dp_along(table, resp, spec, annulus, probe, flow)
    return lagged_field_dp(spec, annulus, table, probe, flow, resp.t, quasi_static, resp.currents[-1])


def has_gap_fluid(design: Design) -> bool:
    """Whether any region of the design is MR fluid (else there is no pressure drop to compute)."""
    return any(design.materials[r.material].kind == "fluid" for r in design.geometry.regions)


def gap_pressure(design: Design, spec: EvalSpec) -> GapPressure | None:
    """The transient solver's pressure model: (gap probe result, flow m³/s) → field-induced ΔP (Pa).

    None without a gap fluid.
    """
    if not has_gap_fluid(design):
        return None
    annulus = gap_annulus(design, spec.hydraulics.extra_length)

    def drop(probe: ProbeResult, flow: float) -> float:
        return float(pressure_drop_for(spec, annulus, flow, probe.z, probe.h).field[0])

    return drop
