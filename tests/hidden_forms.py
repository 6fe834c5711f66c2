"""Independent hidden-effect data for `mrvalve reconcile`: other physics and other functional forms than the library's.

Not part of the package, and written apart from `mrvalve/reconcile/effects.py`
on purpose: reconciliation is tested on data its own effect code did not make.
The generator starts from the project's *baseline* curves, the model's
prediction of a campaign through `Forward` on the unmodified config, split into

- a viscous part: the prediction with the yield stress scaled to ~0
  (`fluid.yield_stress.saturate_at` × 1e-6), i.e. the off-state drop;
- a field part: total − viscous;

and changes them by each hidden effect in a form of its own (see `HIDDEN`):
Reynolds-dependent minor losses, a Carreau–Yasuda slot-flow integral, a
stretched-exponential or tanh field loss, a current-dependent fluid weakness,
a drifting sensor zero, an own coil ODE with self-heating, two-time-constant
or stretched chain formation, a pressure-dependent compliance, sensor dead
time and lag, remanence, fluid warming, and two effects no library holds (a
quadratic sensor nonlinearity, a supply switched late). Then noise of one of
`NOISES` is added: white, AR(1), Student-t, hum + drift, sensor zero errors
with drift, gross outliers.

Units: SI inside (Pa, m³/s, A, s); parameter names carry their unit when it is
not SI (`_lps`, `_ms`, `_bar`, `_ml_per_bar`).
"""

from __future__ import annotations

import copy
import math
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.signal import fftconvolve

from mrvalve.design.model import Design
from mrvalve.design.parser import load_design
from mrvalve.evaluation.spec import LPS
from mrvalve.reconcile.forward import Context, Forward
from mrvalve.reconcile.measured import CurrentStep, FieldCurve, FlowCurve, Measurement, PressureStep

BAR = 1e5  # Pa
ML = 1e-6  # m³
ALPHA_CU = 0.00393  # 1/K, copper's temperature coefficient of resistance at 20 °C
ORIGINAL = "configs/original_single_coil.yaml"
DUAL = "configs/dual_coil_051.yaml"


# --- pure forms (no model): each checked against a closed form in tests/reconcile/test_hidden_forms.py ---------
def carreau_yasuda(eta0: float, lam: float, n: float, a: float = 2.0) -> Callable[[np.ndarray], np.ndarray]:
    """η(γ̇) = η0·(1 + (λγ̇)^a)^((n − 1)/a) (Pa·s), λ in s; η∞ = 0."""
    return lambda gdot: eta0 * (1.0 + (lam * gdot) ** a) ** ((n - 1.0) / a)


def slot_gradient(q_per_width: np.ndarray, gap: float, eta: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Pressure gradient G (Pa/m) that drives q = Q/w (m²/s) through a slot of width `gap` (m) of a
    generalised-Newtonian fluid with viscosity law `eta` (γ̇ in 1/s → Pa·s).

    Own slot-flow integral: with τ = G·y across the half gap h = g/2,
    q = (2/G²)·∫₀^τw τ·γ̇(τ) dτ and τw = G·h; the integral is tabulated over
    γ̇ (τ = η(γ̇)·γ̇ must rise with γ̇) and q(τw) inverted in log–log.
    """
    h = gap / 2.0
    gdot = np.geomspace(1e-4, 1e9, 4000)
    tau = eta(gdot) * gdot
    if np.any(np.diff(tau) <= 0):
        raise ValueError("the shear stress must rise with the shear rate")
    integrand = tau * gdot
    first = tau[0] ** 3 / (3.0 * eta(gdot[:1])[0])  # Newtonian below the grid
    cumulative = first + np.concatenate([[0.0], np.cumsum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(tau))])
    q_of_tau = 2.0 * h**2 * cumulative / tau**2
    tau_w = np.exp(np.interp(np.log(q_per_width), np.log(q_of_tau), np.log(tau)))
    return tau_w / h


def first_order_lag(t: np.ndarray, y: np.ndarray, tau: float) -> np.ndarray:
    """x' = (y − x)/τ from x(t0) = y(t0), exact for y linear between samples (t s, τ s)."""
    x = np.empty_like(y, dtype=float)
    x[0] = y[0]
    for k in range(1, len(t)):
        dt = t[k] - t[k - 1]
        s = (y[k] - y[k - 1]) / dt
        e = math.exp(-dt / tau)
        x[k] = y[k] - s * tau + (x[k - 1] - y[k - 1] + s * tau) * e
    return x


def delayed(t: np.ndarray, y: np.ndarray, delay: float) -> np.ndarray:
    """y(t − delay), held at y(t0) before the start (s)."""
    return np.interp(t - delay, t, y, left=y[0])


def stretched_response(t: np.ndarray, y: np.ndarray, tau: float, beta: float, dt: float = 2e-5) -> np.ndarray:
    """∫ S(t − s) dy(s) with the step response S(t) = 1 − exp(−(t/τ)^β) (a Kohlrausch lag; τ s)."""
    fine = np.arange(t[0], t[-1] + dt, dt)
    yf = np.interp(fine, t, y)
    dy = np.diff(yf, prepend=yf[0])
    s = 1.0 - np.exp(-((fine - fine[0]) / tau) ** beta)
    out = yf[0] + fftconvolve(dy, s)[: len(fine)]
    return np.interp(t, fine, out)


def compliant_pressure(t: np.ndarray, quasi_static: np.ndarray, r_h: float, c0: float, p_ref: float,
                       dt: float = 1e-5) -> np.ndarray:
    """Valve inlet ΔP (Pa) behind an upstream compliance C(P) = C0·p_ref/(p_ref + P) (m³/Pa, P gauge Pa).

    C·dP/dt = Q − Q_valve with Q_valve = Q + (P − P_qs(t))/R_h (R_h Pa·s/m³ the
    valve's flow resistance), so dP/dt = (P_qs − P)/(R_h·C(P)): a lag whose
    time constant falls as the bulk modulus β = β0(1 + P/p_ref) rises.
    Integrated with the exponential update on a `dt` grid.
    """
    fine = np.arange(t[0], t[-1] + dt, dt)
    target = np.interp(fine, t, quasi_static)
    p = np.empty_like(fine)
    p[0] = target[0]
    for k in range(1, len(fine)):
        tau = r_h * c0 * p_ref / (p_ref + max(p[k - 1], 0.0))
        p[k] = target[k] + (p[k - 1] - target[k]) * math.exp(-dt / tau)
    return np.interp(t, fine, p)


def coil_current(t: np.ndarray, current_grid: np.ndarray, flux_grid: np.ndarray, volts: float, r20: float,
                 r_source: float = 0.0, dT_ss: float = 0.0, tau_th: float = 10.0) -> np.ndarray:
    """Coil current (A) after a supply step of `volts` (V) at t = 0 from rest, by an own ODE.

    dλ/dt = V − (R_s + R20·(1 + α·ΔT))·i, with i(λ) from the flux linkage
    `flux_grid` (Wb-turns) at `current_grid` (A), and the winding's
    temperature rise dΔT/dt = (ΔT_ss·P/P0 − ΔT)/τ_th, P = i²R the winding's
    power and P0 = V²/R20 the cold steady power: ΔT_ss (K) is the rise P0
    would give, τ_th (s) the thermal time constant.
    """

    def rates(_t: float, state: np.ndarray) -> list[float]:
        lam, d_t = state
        i = float(np.interp(lam, flux_grid, current_grid))
        r = r20 * (1.0 + ALPHA_CU * d_t)
        return [volts - (r_source + r) * i, (dT_ss * i * i * r / (volts**2 / r20) - d_t) / tau_th]

    sol = solve_ivp(rates, (0.0, float(t[-1]) * (1 + 1e-9)), [0.0, 0.0], method="LSODA", t_eval=t, rtol=1e-8,
                    atol=[1e-9, 1e-6], first_step=1e-7)
    return np.interp(sol.y[0], flux_grid, current_grid)


# --- noise ------------------------------------------------------------------------------------------
NU = 3.0  # Student-t degrees of freedom
RHO = 0.5  # AR(1) coefficient
HUM_HZ = 50.0
ZERO_FRACTION = 0.002  # sensor zero error, of the range
OUTLIER_FRACTION = 0.02


def _white(n, sigma, rng, t):
    return rng.normal(0.0, sigma, n)


def _ar1(n, sigma, rng, t):
    e = rng.normal(0.0, sigma * math.sqrt(1 - RHO**2), n)
    out = np.empty(n)
    out[0] = rng.normal(0.0, sigma)
    for k in range(1, n):
        out[k] = RHO * out[k - 1] + e[k]
    return out


def _student_t(n, sigma, rng, t):
    return sigma * rng.standard_t(NU, n) / math.sqrt(NU / (NU - 2))


def _ramp(n):
    return np.linspace(-0.5, 0.5, n)


def _hum(n, sigma, rng, t):
    """White σ/√2 + a 50 Hz hum of RMS σ/√2 on time series + a slow drift of ±σ over the record."""
    hum = np.sin(2 * math.pi * HUM_HZ * t + rng.uniform(0, 2 * math.pi)) if t is not None else 0.0
    return rng.normal(0.0, sigma / math.sqrt(2), n) + sigma * hum + 2 * sigma * _ramp(n) * rng.choice([-1, 1])


def _zero(n, sigma, rng, t, span=1.0):
    """White σ + a zero error of ±0.2 % of `span` and a drift of 0.2 % of `span` over the record."""
    sign = rng.choice([-1.0, 1.0], 2)
    return rng.normal(0.0, sigma, n) + ZERO_FRACTION * span * (sign[0] + sign[1] * _ramp(n))


def _outliers(n, sigma, rng, t):
    """White σ and 2 % (at least 2) gross outliers of ±8–15 σ."""
    out = rng.normal(0.0, sigma, n)
    k = rng.choice(n, max(2, round(OUTLIER_FRACTION * n)), replace=False)
    out[k] += rng.choice([-1, 1], len(k)) * rng.uniform(8, 15, len(k)) * sigma
    return out


NOISES: dict[str, Callable] = {"white": _white, "ar1": _ar1, "student_t": _student_t, "hum": _hum, "zero": _zero,
                               "outliers": _outliers}
"""Noise kinds: (n, σ, rng, t or None) → n values; `zero` also takes the signal's span."""


def noise(kind: str, clean: np.ndarray, level: float, rng: np.random.Generator,
          t: np.ndarray | None = None) -> np.ndarray:
    """Noise of `kind` for `clean`, σ = `level` × the signal's range (record order = array order)."""
    span = float(np.ptp(clean) or np.max(np.abs(clean)) or 1.0)
    if kind == "zero":
        return _zero(len(clean), level * span, rng, t, span)
    return NOISES[kind](len(clean), level * span, rng, t)


# --- campaigns: which points a rig records (values zero) ----------------------------------------------------
def _lines(n: int) -> np.ndarray:
    return np.arange(2, n + 2)


def _states(design: Design, after: bool) -> list[np.ndarray]:
    """Coil states in record order: off, each coil at half and full current, all on (several coils), and, when
    `after`, off again (recorded after an energised state)."""
    on = np.array([c.operating_current or 0.0 for c in design.geometry.coils])
    n = len(on)
    states = [np.zeros(n)] + [np.where(np.arange(n) == k, level * on, 0.0) for k in range(n) for level in (0.5, 1)]
    if n > 1:
        states.append(on)
    return states + ([np.zeros(n)] if after else [])


def flow_sweep(design: Design, points: int = 12, after: bool = False, ripple: float = 0.0,
               rng: np.random.Generator | None = None) -> FlowCurve:
    """One ΔP–flow file of `points`-point sweeps (0.04–0.5 L/s) at each state of `_states`.

    `ripple` > 0: each row logs the *measured* coil currents, nominal × (1 ± `ripple`) uniformly.
    """
    q = np.linspace(0.04, 0.5, points) * LPS
    states = _states(design, after)
    currents = np.vstack([np.tile(s, (points, 1)) for s in states])
    if ripple:
        currents = currents * (1.0 + rng.uniform(-ripple, ripple, currents.shape))
    flow = np.tile(q, len(states))
    return FlowCurve("dp_flow.csv", flow, np.zeros(len(flow)), currents, _lines(len(flow)))


def step_pair(design: Design, duration: float = 0.5, rate: float = 2000.0) -> tuple[Measurement, ...]:
    """A current step of each supplied coil and the pressure step of all of them at the response flow,
    sampled uniformly at `rate` (Hz) for `duration` (s), as a scope records."""
    t = np.arange(0.0, duration + 0.5 / rate, 1.0 / rate)
    supplied = {c.name: c.supply_voltage for c in design.geometry.coils if c.supply_voltage}
    flow = 0.2 * LPS
    out: list[Measurement] = [CurrentStep(f"step_{n}.csv", t, np.zeros(len(t)), n, {n: v}, _lines(len(t)))
                              for n, v in supplied.items()]
    out.append(PressureStep("dp_step.csv", t, np.zeros(len(t)), flow, dict(supplied), _lines(len(t))))
    return tuple(out)


def long_steps(design: Design, duration: float = 30.0) -> tuple[Measurement, ...]:
    """A `duration`-s current step of each supplied coil alone: 1 kHz for the first second, then 20 Hz."""
    t = np.concatenate([np.arange(0.0, 1.0, 1e-3), np.arange(1.0, duration + 1e-9, 0.05)])
    return tuple(CurrentStep(f"long_{c.name}.csv", t, np.zeros(len(t)), c.name, {c.name: c.supply_voltage},
                             _lines(len(t))) for c in design.geometry.coils if c.supply_voltage)


CAMPAIGNS: dict[str, tuple[str, Callable[[Design, np.random.Generator], tuple[Measurement, ...]]]] = {
    # name → (valve config, templates)
    "sweep": (ORIGINAL, lambda d, rng: (flow_sweep(d),)),
    "sweep_after": (ORIGINAL, lambda d, rng: (flow_sweep(d, after=True),)),
    "ripple": (ORIGINAL, lambda d, rng: (flow_sweep(d, ripple=0.005, rng=rng),)),
    "steps": (ORIGINAL, lambda d, rng: step_pair(d)),
    "heating": (DUAL, lambda d, rng: long_steps(d)),
}
"""The rig campaigns of the independent batch: 12-point flow sweeps, scope-sampled steps, 30 s steps."""


# --- the baseline and its parts --------------------------------------------------------------------------
@dataclass(frozen=True)
class Signal:
    """One measurement's clean values in parts: `base` (the viscous part of a pressure, else the value itself),
    `field` (the field part of a pressure) and `extra` (added drops), SI; total = sum."""

    base: np.ndarray
    field: np.ndarray
    extra: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.base + self.field + self.extra

    @staticmethod
    def of(total: np.ndarray) -> Signal:
        """A signal that is only its total (after a sensor has acted on it)."""
        zero = np.zeros_like(total)
        return Signal(np.asarray(total, dtype=float), zero, zero)


def without_yield(raw: dict) -> dict:
    """`raw` with the fluid's yield stress scaled by 1e-6 (the viscous, off-state behaviour at any field)."""
    raw = copy.deepcopy(raw)
    ys = raw.setdefault("fluid", {}).setdefault("yield_stress", {})
    if "saturate_at" in ys:
        ys["saturate_at"] = float(ys["saturate_at"]) * 1e-6
    else:
        ys["scale"] = float(ys.get("scale", 1.0)) * 1e-6
    return raw


@dataclass(frozen=True)
class Bench:
    """What the hidden effects act on: the design, the campaign, its forward model and baseline parts."""

    design: Design
    templates: tuple[Measurement, ...]
    forward: Forward
    context: Context
    parts: dict[int, Signal]


def baseline(design: Design, templates: Sequence[Measurement], cache_dir: str | Path | None = None) -> Bench:
    """The baseline model's prediction of `templates`, split into viscous and field parts."""
    forward = Forward(design, templates, cache_dir)
    total = forward.predict(design.raw)
    viscous = forward.predict(without_yield(design.raw))
    parts = {}
    for k, m in enumerate(forward.measurements):
        if isinstance(m, FlowCurve | PressureStep):
            parts[k] = Signal(viscous[k], total[k] - viscous[k], np.zeros(len(total[k])))
        else:
            parts[k] = Signal.of(total[k])
    return Bench(design, tuple(templates), forward, forward.context(design.raw), parts)


# --- the hidden effects ------------------------------------------------------------------------------------
Parts = dict[int, Signal]


def _pressures(b: Bench) -> list[int]:
    return [k for k, m in enumerate(b.templates) if isinstance(m, FlowCurve | PressureStep)]


def _flow(m: FlowCurve | PressureStep) -> np.ndarray:
    return m.flow if isinstance(m, FlowCurve) else np.full(len(m.t), m.flow)


def _minor_losses_re(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """ΔP += (K∞ + A/Re)·ρv²/2, v = Q/(w·g), Re = ρ·v·D_h/η with D_h = 2g (laminar entrance and exit losses)."""
    fluid, ann = b.context.spec.fluid, b.context.annulus
    out = dict(s)
    for k in _pressures(b):
        v = _flow(b.templates[k]) / (ann.width * ann.gap)
        re = np.maximum(fluid.density * v * 2 * ann.gap / fluid.viscosity, 1e-9)
        drop = (p["K_inf"] + p["A"] / re) * 0.5 * fluid.density * v**2
        out[k] = replace(s[k], extra=s[k].extra + drop)
    return out


def thinning_factor(b: Bench, q: np.ndarray, p: Mapping[str, float]) -> np.ndarray:
    """ΔP_CY/ΔP_Newton at flows `q` (m³/s) through the valve's gap: the Carreau–Yasuda slot integral."""
    fluid, ann = b.context.spec.fluid, b.context.annulus
    law = carreau_yasuda(fluid.viscosity, p["lambda_ms"] * 1e-3, p["n"], p["a"])
    newton = carreau_yasuda(fluid.viscosity, 0.0, 1.0)
    qw = np.maximum(q, 1e-12) / ann.width
    return slot_gradient(qw, ann.gap, law) / slot_gradient(qw, ann.gap, newton)


def _carreau_yasuda(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Viscous part × ΔP_CY(Q)/ΔP_N(Q): Carreau–Yasuda thinning by the own slot-flow integral, the field part
    kept (an approximation: the plug's thinning is not modelled)."""
    return {k: replace(v, base=v.base * thinning_factor(b, _flow(b.templates[k]), p)) if k in _pressures(b) else v
            for k, v in s.items()}


def _field_scaled(b: Bench, s: Parts, factor: Callable[[Measurement], np.ndarray]) -> Parts:
    return {k: replace(v, field=v.field * factor(b.templates[k])) if k in _pressures(b) else v for k, v in s.items()}


def _field_loss_exp(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Field part × exp(−(Q/Qc)^m): chains broken by the flow, a stretched exponential."""
    return _field_scaled(b, s, lambda m: np.exp(-((_flow(m) / (p["Q_c_lps"] * LPS)) ** p["m"])))


def _field_loss_tanh(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Field part × tanh(x)/x, x = Q/Qc: quadratic at low flow, 1/x at high flow."""
    def factor(m):
        x = np.maximum(_flow(m) / (p["Q_c_lps"] * LPS), 1e-12)
        return np.tanh(x) / x
    return _field_scaled(b, s, factor)


def _weaker_fluid(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Field part of the ΔP–flow rows × s(r) = s_sat + (1 − s_sat)·exp(−r/r0), r = |I|/I_op of the most
    energised coil: a fluid whose τy(H) saturates lower, as nominal at weak fields (pressure steps unchanged)."""
    on = np.array([c.operating_current or 1.0 for c in b.design.geometry.coils])

    def factor(m):
        if not isinstance(m, FlowCurve):
            return 1.0
        r = np.max(np.abs(m.currents) / on, axis=1)
        return p["s_sat"] + (1 - p["s_sat"]) * np.exp(-r / p["r0"])
    return _field_scaled(b, s, factor)


def _record(n: int) -> np.ndarray:
    """Record position 0…1 of each of `n` rows (rows are stored in the order recorded)."""
    return np.linspace(0.0, 1.0, n)


def _zero_drift(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Pressure readings + z0 + drift·(record position − 0.5) (bar): a sensor zero that walks during the run."""
    return {k: replace(v, extra=v.extra + (p["z0_bar"] + p["drift_bar"] * (_record(len(v.extra)) - 0.5)) * BAR)
            if k in _pressures(b) else v for k, v in s.items()}


def _warming(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Viscous part of each ΔP–flow row × exp(−b·ΔT), ΔT = ΔT_end·(1 − e^(−3x))/(1 − e^(−3)), x the record
    position: the fluid warms during the run (b ≈ 2.5 %/K for MR fluids' carrier oils)."""
    out = dict(s)
    for k, m in enumerate(b.templates):
        if isinstance(m, FlowCurve):
            x = _record(len(m.flow))
            d_t = p["dT_end_K"] * (1 - np.exp(-3 * x)) / (1 - math.exp(-3))
            out[k] = replace(s[k], base=s[k].base * np.exp(-p["b_per_K"] * d_t))
    return out


def _remanence(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Rows at 0 A recorded after an energised state get a fraction `r` of that state's field part at the same
    flow: the steel's remanent field."""
    out = dict(s)
    for k, m in enumerate(b.templates):
        if not isinstance(m, FlowCurve):
            continue
        extra = s[k].extra.copy()
        last_on = None  # row index of the last energised row at each flow
        for row in range(len(m.flow)):
            if np.any(m.currents[row] != 0):
                last_on = row
            elif last_on is not None:
                same_flow = [r for r in range(last_on + 1) if np.isclose(m.flow[r], m.flow[row])
                             and np.any(m.currents[r] != 0)]
                extra[row] += p["r"] * s[k].field[same_flow[-1]]
        out[k] = replace(s[k], extra=extra)
    return out


def flux_curve(b: Bench, coil: str, points: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """(current A, flux linkage Wb-turns) of `coil` with the others at 0 A, from the baseline's lookup table."""
    table = b.context.table
    j = table.coil_names.index(coil)
    current = np.linspace(0.0, table.axes[j][-1], points)
    point = [0.0] * len(table.coil_names)
    flux = []
    for i in current:
        point[j] = i
        flux.append(table.interpolate(f"{coil}.flux_linkage", point))
    flux = np.maximum.accumulate(np.asarray(flux) - flux[0])
    return current, flux + 1e-12 * np.arange(points)  # strictly rising, for i(λ)


def _coil(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Current steps + ODE(effect) − ODE(none) of `coil_current`, with a source resistance and/or self-heating
    (p: R_s_ohm, dT_ss_K, tau_th_s, each optional). The difference keeps the baseline exact where the own
    ODE and the library's step differ (about 1 % of the range on the original valve)."""
    out = dict(s)
    for k, m in enumerate(b.templates):
        if isinstance(m, CurrentStep):
            coil = next(c for c in b.design.geometry.coils if c.name == m.coil)
            i_grid, flux = flux_curve(b, m.coil)
            args = (m.t, i_grid, flux, m.voltages[m.coil], coil.resistance)
            changed = coil_current(*args, coil.source_resistance + p.get("R_s_ohm", 0.0), p.get("dT_ss_K", 0.0),
                                   p.get("tau_th_s", 10.0))
            out[k] = Signal.of(s[k].total + changed - coil_current(*args, coil.source_resistance))
    return out


def _steps(b: Bench, s: Parts, kind: type, change: Callable[[Measurement, Signal], Signal]) -> Parts:
    return {k: change(b.templates[k], v) if isinstance(b.templates[k], kind) else v for k, v in s.items()}


def _chain_two_tau(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Pressure step's field part through S(t) = 1 − w·e^(−t/τ1) − (1 − w)·e^(−t/τ2) (fast and slow chains)."""
    def change(m, v):
        f = p["w"] * first_order_lag(m.t, v.field, p["tau1_ms"] * 1e-3) + (1 - p["w"]) * first_order_lag(
            m.t, v.field, p["tau2_ms"] * 1e-3)
        return replace(v, field=f)
    return _steps(b, s, PressureStep, change)


def _chain_stretched(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Pressure step's field part through S(t) = 1 − exp(−(t/τ)^β)."""
    return _steps(b, s, PressureStep, lambda m, v: replace(
        v, field=stretched_response(m.t, v.field, p["tau_ms"] * 1e-3, p["beta"])))


def _compressibility(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Pressure step behind C(P) = C0·p_ref/(p_ref + P) (`compliant_pressure`), R_h = viscous ΔP/Q."""
    def change(m, v):
        r_h = float(v.base[0]) / m.flow
        return Signal.of(compliant_pressure(m.t, v.total, r_h, p["C0_ml_per_bar"] * ML / BAR, p["p_ref_bar"] * BAR))
    return _steps(b, s, PressureStep, change)


_CHANNEL = {"dp": PressureStep, "current": CurrentStep}


def _dead_time(b: Bench, s: Parts, p: Mapping[str, float], channel: str) -> Parts:
    """One channel's readings late by `delay_ms`: y(t − td)."""
    return _steps(b, s, _CHANNEL[channel], lambda m, v: Signal.of(delayed(m.t, v.total, p["delay_ms"] * 1e-3)))


def _sensor_lag(b: Bench, s: Parts, p: Mapping[str, float], channel: str) -> Parts:
    """One channel's sensor a first-order lag of `tau_ms`."""
    return _steps(b, s, _CHANNEL[channel], lambda m, v: Signal.of(first_order_lag(m.t, v.total, p["tau_ms"] * 1e-3)))


def _late_supply(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """The supply switched `delay_ms` after the recorded t = 0: every step channel (current and ΔP) late."""
    return _steps(b, s, CurrentStep | PressureStep,
                  lambda m, v: Signal.of(delayed(m.t, v.total, p["delay_ms"] * 1e-3)))


def _quadratic_sensor(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Pressure gauge y → y + c·y²/range, range = 1.25 × the largest reading of the file."""
    def change(v):
        y = v.total
        return Signal.of(y + p["c"] * y**2 / (1.25 * float(np.max(np.abs(y)))))
    return {k: change(v) if k in _pressures(b) else v for k, v in s.items()}


def _eddy_fine(b: Bench, s: Parts, p: Mapping[str, float]) -> Parts:
    """Eddy currents by the built-in transient solver on a finer mesh (`h_max_mm`) and 120 time steps."""
    return transient_steps(b, p["sigma_MS_m"], p["h_max_mm"], 120)


@dataclass(frozen=True)
class Hidden:
    """A hidden effect: its library family (None: outside the library), its stage, parameter ranges, form."""

    name: str
    family: str | None
    stage: int  # 0 fluid and hydraulics on the parts; 1 circuit and dynamics; 2 sensors (on the totals)
    ranges: dict[str, tuple[float, float]]
    apply: Callable[[Bench, Parts, Mapping[str, float]], Parts]
    accept: frozenset[str] = field(default_factory=frozenset)  # other families that are fair names on these data

    @property
    def meaning(self) -> str:
        """The form, from the docstring of `apply`."""
        doc = getattr(self.apply, "__doc__", None) or getattr(getattr(self.apply, "func", None), "__doc__", "")
        return " ".join(doc.split())


def _on(channel: str, f):
    def apply(b, s, p):
        return f(b, s, p, channel)
    apply.__doc__ = f"{f.__doc__} Channel: {channel}."
    return apply


HIDDEN: dict[str, Hidden] = {h.name: h for h in (
    Hidden("minor_losses_re", "minor_losses", 0, {"K_inf": (2.0, 6.0), "A": (100.0, 400.0)}, _minor_losses_re),
    Hidden("carreau_yasuda", "shear_thinning", 0, {"lambda_ms": (0.03, 0.1), "n": (0.4, 0.65), "a": (1.5, 2.5)},
           _carreau_yasuda),
    Hidden("field_loss_exp", "flow_field_loss", 0, {"Q_c_lps": (0.25, 0.6), "m": (1.3, 2.0)}, _field_loss_exp),
    Hidden("field_loss_tanh", "flow_field_loss", 0, {"Q_c_lps": (0.2, 0.5)}, _field_loss_tanh),
    Hidden("weaker_fluid", "yield_stress_scale", 0, {"s_sat": (0.6, 0.8), "r0": (0.3, 0.6)}, _weaker_fluid),
    Hidden("warming", "viscosity_drift", 0, {"dT_end_K": (5.0, 12.0), "b_per_K": (0.02, 0.03)}, _warming),
    Hidden("remanence", "remanence", 0, {"r": (0.03, 0.08)}, _remanence),
    Hidden("chain_two_tau", "chain_formation", 0, {"tau1_ms": (2.0, 5.0), "tau2_ms": (15.0, 40.0), "w": (0.5, 0.7)},
           _chain_two_tau),
    Hidden("chain_stretched", "chain_formation", 0, {"tau_ms": (4.0, 12.0), "beta": (0.5, 0.7)}, _chain_stretched),
    Hidden("source_resistance_ode", "source_resistance", 1, {"R_s_ohm": (1.5, 5.0)}, _coil),
    Hidden("self_heating", "coil_heating", 1, {"dT_ss_K": (40.0, 100.0), "tau_th_s": (5.0, 15.0)}, _coil),
    Hidden("compressibility_p", "fluid_compressibility", 1, {"C0_ml_per_bar": (1.0, 3.0), "p_ref_bar": (3.0, 10.0)},
           _compressibility),
    Hidden("eddy_fine", "eddy_currents", 1, {"sigma_MS_m": (2.0, 8.0), "h_max_mm": (0.7, 0.7)}, _eddy_fine),
    Hidden("zero_drift", "friction_offset", 2, {"z0_bar": (0.5, 1.5), "drift_bar": (0.2, 0.6)}, _zero_drift),
    Hidden("dead_time_dp", "pressure_sensor", 2, {"delay_ms": (2.0, 5.0)}, _on("dp", _dead_time)),
    Hidden("lag_dp", "pressure_sensor", 2, {"tau_ms": (3.0, 8.0)}, _on("dp", _sensor_lag),
           frozenset({"chain_formation"})),  # a lag of the reading is a chain lag of the field part
    Hidden("lag_current", "current_sensor", 2, {"tau_ms": (3.0, 8.0)}, _on("current", _sensor_lag)),
    Hidden("quadratic_sensor", None, 2, {"c": (0.04, 0.08)}, _quadratic_sensor),
    Hidden("late_supply", None, 2, {"delay_ms": (6.0, 6.0)}, _late_supply,
           frozenset({"current_sensor", "pressure_sensor"})),
)}
"""The generator's effects by name. `family` is the library family that should be named (the existing effect
families; `remanence` and `viscosity_drift` are families the library does not hold yet, so those cases can at
best be partly explained)."""


def draw(name: str, rng: np.random.Generator) -> dict[str, float]:
    """Parameter values of hidden effect `name`, uniform over its ranges; an offset's sign is random."""
    values = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in HIDDEN[name].ranges.items()}
    if "z0_bar" in values:
        values["z0_bar"] *= float(rng.choice([-1.0, 1.0]))
    return values


def _merge(hidden: Mapping[str, Mapping[str, float]]) -> list[tuple[Hidden, dict[str, float]]]:
    """The effects in stage order; effects sharing one form (the coil ODE) get their parameters merged."""
    out: dict[object, tuple[Hidden, dict[str, float]]] = {}
    for name, values in hidden.items():
        h = HIDDEN[name]
        key = h.apply
        out[key] = (h, {**out[key][1], **values}) if key in out else (h, dict(values))
    return sorted(out.values(), key=lambda hv: hv[0].stage)


def generate(b: Bench, hidden: Mapping[str, Mapping[str, float]], noise_kind: str, level: float,
             rng: np.random.Generator) -> tuple[Measurement, ...]:
    """The campaign's data: the baseline parts with the `hidden` effects (name → values) applied, then noise."""
    s: Parts = dict(b.parts)
    for h, values in _merge(hidden):
        s = h.apply(b, s, values)
    out = []
    for k, m in enumerate(b.templates):
        clean = s[k].total
        y = clean + noise(noise_kind, clean, level, rng, getattr(m, "t", None))
        out.append(with_values(m, y))
    return tuple(out)


def with_values(m: Measurement, y: np.ndarray) -> Measurement:
    """`m` with the measured values `y` (its SI unit; a gap field is a magnitude)."""
    if isinstance(m, FieldCurve):
        y = np.maximum(y, 0.0)
    return replace(m, **{m.values_field: np.asarray(y, dtype=float)})


def transient_steps(b: Bench, sigma_ms_m: float, h_max_mm: float, steps: int) -> Parts:
    """Current and pressure steps by the built-in eddy-current solver at steel conductivity `sigma_ms_m` (MS/m),
    on a mesh of largest cell `h_max_mm` (mm) and with `steps` time steps (finer than reconcile's model)."""
    from mrvalve.evaluation.gap import lagged_field_dp, profile_field_dp
    from mrvalve.evaluation.transient import eddy_current_model

    raw = copy.deepcopy(b.design.raw)
    raw["response"] = {**(raw.get("response") or {}), "model": "transient", "steel_conductivity_MS_m": sigma_ms_m}
    raw["solver"] = {**(raw.get("solver") or {}), "h_max": h_max_mm}
    ctx = b.forward.context(raw)
    out = dict(b.parts)
    runs = {}
    for k, m in enumerate(b.templates):
        if not isinstance(m, CurrentStep | PressureStep):
            continue
        key = tuple(sorted(m.voltages.items()))
        if key not in runs:
            model = eddy_current_model(ctx.design, ctx.spec)
            runs[key] = model.step(dict(m.voltages), float(m.t[-1]) * (1 + 1e-9),
                                   flow=ctx.spec.hydraulics.response_flow, steps=steps, idle="diode")
        tr = runs[key]
        if isinstance(m, CurrentStep):
            out[k] = Signal.of(np.interp(m.t, tr.t, tr.currents[:, ctx.table.coil_names.index(m.coil)]))
        else:
            quasi = profile_field_dp(ctx.spec, ctx.annulus, m.flow, tr.gap_z, tr.gap_profile)
            f = lagged_field_dp(ctx.spec, ctx.annulus, ctx.table, ctx.probe, m.flow, tr.t, quasi, tr.steady_currents)
            out[k] = replace(b.parts[k], field=np.interp(m.t, tr.t, f))
    return out


# --- the batch ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One benchmark case: a campaign, the hidden effects (names of `HIDDEN`; none: a noise-only control) and
    the noise kind."""

    name: str
    group: str
    campaign: str
    hidden: tuple[str, ...] = ()
    noise: str = "white"

    @property
    def control(self) -> bool:
        return not self.hidden

    @property
    def in_library(self) -> bool:
        return all(HIDDEN[h].family is not None for h in self.hidden)

    @property
    def families(self) -> frozenset[str]:
        """The library families that should be named."""
        return frozenset(HIDDEN[h].family for h in self.hidden if HIDDEN[h].family)

    @property
    def accept(self) -> frozenset[str]:
        """Out-of-library cases: the families that are fair names of what was hidden."""
        return frozenset().union(*(HIDDEN[h].accept for h in self.hidden)) if self.hidden else frozenset()

    def seed(self, seed: int) -> int:
        """A stable seed of this case for run `seed`."""
        return zlib.crc32(self.name.encode()) + 1_000_003 * seed


def _cases() -> tuple[Case, ...]:
    hydraulic = [Case(f"sweep/{h}", "hydraulic", "sweep", (h,)) for h in (
        "minor_losses_re", "carreau_yasuda", "field_loss_exp", "field_loss_tanh", "weaker_fluid", "zero_drift",
        "warming")]
    hydraulic += [Case("sweep_after/remanence", "hydraulic", "sweep_after", ("remanence",)),
                  Case("sweep/minor_losses_re+field_loss_exp", "hydraulic", "sweep",
                       ("minor_losses_re", "field_loss_exp")),
                  Case("sweep/minor_losses_re@ar1", "hydraulic", "sweep", ("minor_losses_re",), "ar1"),
                  Case("ripple/minor_losses_re", "hydraulic", "ripple", ("minor_losses_re",))]
    steps = [Case(f"steps/{h}", "steps", "steps", (h,)) for h in (
        "chain_two_tau", "chain_stretched", "compressibility_p", "dead_time_dp", "lag_dp", "lag_current",
        "eddy_fine")]
    steps.append(Case("steps/chain_two_tau@student_t", "steps", "steps", ("chain_two_tau",), "student_t"))
    heating = [Case("heating/self_heating", "circuit", "heating", ("self_heating",)),
               Case("heating/source_resistance_ode", "circuit", "heating", ("source_resistance_ode",)),
               Case("heating/self_heating+source_resistance_ode", "circuit", "heating",
                    ("self_heating", "source_resistance_ode"))]
    outside = [Case("sweep/quadratic_sensor", "outside", "sweep", ("quadratic_sensor",)),
               Case("steps/late_supply", "outside", "steps", ("late_supply",))]
    controls = [Case(f"sweep/noise@{n}", "controls", "sweep", (), n)
                for n in ("white", "ar1", "student_t", "zero", "outliers")]
    controls += [Case(f"steps/noise@{n}", "controls", "steps", (), n) for n in ("ar1", "hum", "student_t")]
    controls += [Case("ripple/noise@white", "controls", "ripple"),
                 Case("heating/noise@ar1", "controls", "heating", (), "ar1")]
    return tuple(hydraulic + steps + heating + outside + controls)


CASES: tuple[Case, ...] = _cases()
"""The independent batch: in-library effects in other forms, pairs, out-of-library effects, noise-only controls."""

GROUPS: dict[str, str] = {
    "hydraulic": "ΔP–flow: other forms of the hydraulic effects",
    "steps": "steps: other forms of the dynamic effects, sensor channels, eddy currents on a finer mesh",
    "circuit": "30 s current steps: own coil ODE with self-heating and source resistance",
    "outside": "out of the library: quadratic sensor, supply switched 6 ms late",
    "controls": "noise-only controls",
}
"""Case groups (id → what they hold), in table order."""


def cache_folder(root: Path, campaign: str) -> Path:
    """One table cache per campaign: each campaign's table covers the currents its data need."""
    return root / f"forms_{campaign}"


def case_data(case: Case, level: float, seed: int, cache_root: Path) -> tuple[Design, tuple[Measurement, ...],
                                                                              dict[str, dict[str, float]]]:
    """(design, measurements, hidden values) of `case` at noise `level` (σ of each signal's range), run `seed`."""
    rng = np.random.default_rng(case.seed(seed))
    config, build = CAMPAIGNS[case.campaign]
    design = load_design(config)
    b = baseline(design, build(design, rng), cache_folder(cache_root, case.campaign))
    hidden = {h: draw(h, rng) for h in case.hidden}
    return design, generate(b, hidden, case.noise, level, rng), hidden
