"""What a residual looks like in physical terms, and which quantities could produce it.

When nothing in the library fits, the report still says what the model gets
wrong, per kind of measurement (`diagnose`):

* a gap-field curve: the field per ampere, low or high, by how much;
* a current step: the steady current against the model's V/R, and the rise
  time against the model's L/R;
* a pressure step: the rise time of ΔP against the model's;
* a ΔP–flow file: the off-state level and how its error scales with flow
  (ΔP_data/ΔP_model ∝ Q^b), the field part (on − off) against current and
  flow, and a setting recorded twice that reads differently the second time
  (a dependence on recording order).

A ratio of orders of magnitude (≥ UNIT_SLIP) is a unit slip, not physics:
the finding names the column whose unit to check. Ratios are quoted only
beyond the noise (the Student-t quantile at DIAGNOSIS_P of its standard error,
from the residuals of its own fit) and beyond SMALL_RATIO. Pure functions of the measurements and a model's predictions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import singledispatch

import numpy as np
from scipy import stats

from .measured import CurrentStep, FieldCurve, FlowCurve, Measurement, PressureStep, Step
from .noise import Noise, nominal_settings, observed

UNIT_SLIP = 30.0  # a ratio beyond this (or below its inverse) is a unit, not physics
SMALL_RATIO = 0.02  # level ratios closer to 1 than this are not quoted
SMALL_TIMING = 0.1  # timing ratios closer to 1 than this are not quoted
SMALL_EXPONENT = 0.05  # |b| of ΔP_data/ΔP_model ∝ Q^b below this: no scaling with flow
TAIL = 0.1  # the last fraction of a step's record is its steady value
RISE = 1.0 - math.exp(-1.0)  # a step's rise time: to 63 % of its change
DIAGNOSIS_P = 1e-3  # two-sided probability that noise alone gives a quoted pattern
SETTLED = 0.02  # of its rise: a step whose tail halves differ by less has settled


@dataclass(frozen=True)
class Finding:
    """One pattern of a measurement's residual: what it is, the quantities that could produce it, and the
    column whose unit to check when it is a unit slip ("" otherwise)."""

    measurement: str
    pattern: str
    causes: tuple[str, ...]
    unit_check: str = ""

    def describe(self) -> str:
        """One line for the report."""
        if self.unit_check:
            return f"{self.measurement}: {self.pattern}: check the unit of {self.unit_check}"
        return f"{self.measurement}: {self.pattern}; could be: {', '.join(self.causes)}"


def diagnose(measurements: Sequence[Measurement], predictions: Sequence[np.ndarray], noise: Sequence[Noise],
             conductance: Mapping[str, float] | None = None) -> tuple[Finding, ...]:
    """The findings on each measurement under a model whose predictions (SI) are `predictions`; `conductance`
    (coil name → S) is 1/R of each coil's circuit by the config, for the steady current V/R of a step."""
    out: list[Finding] = []
    for m, p, n in zip(measurements, predictions, noise, strict=True):
        out.extend(_findings(m, np.asarray(p, dtype=float), n, conductance or {}))
    return tuple(out)


def unit_slips(findings: Sequence[Finding]) -> tuple[Finding, ...]:
    """The findings that are unit slips."""
    return tuple(f for f in findings if f.unit_check)


@singledispatch
def _findings(m: Measurement, prediction: np.ndarray, noise: Noise, v_over_r: Mapping[str, float]) -> list[Finding]:
    return []


@_findings.register
def _(m: CurrentStep, prediction: np.ndarray, noise: Noise, conductance: Mapping[str, float]) -> list[Finding]:
    data = _steady(m, observed(m))
    column = "the current column (current_A / current_mA)"
    v_over_r = m.voltages.get(m.coil, 0.0) * conductance.get(m.coil, 0.0)  # by the config, whatever the table did
    if v_over_r and _slip(data / v_over_r):
        return [Finding(m.label, f"the steady current {data:.4g} A is {_times(data / v_over_r)} V/R = "
                        f"{v_over_r:.4g} A by the config", (), column)]
    late = _unsettled(m, prediction, "the current", "the coil's L/R")
    if late:
        return late
    out = []
    model = _steady(m, prediction)
    ratio = data / model if model else math.nan
    if _slip(ratio):
        out.append(Finding(m.label, f"the steady current {data:.4g} A is {_times(ratio)} the model's V/R = "
                           f"{model:.4g} A", (), column))
    elif _level_matters(m, ratio, model, noise):
        out.append(Finding(m.label, f"the steady current is {_percent(ratio)} the model's V/R = {model:.4g} A",
                           ("coil resistance (temperature, turns, wire)", "lead and driver resistance",
                            "supply voltage", "current-sensor gain")))
    out += _timing(m, prediction, "the current rises", "the coil's L/R",
                   ("inductance (turns, gap width, steel permeability)", "eddy currents in solid steel",
                    "circuit resistance", "a driver's current limit or slew rate", "current-sensor bandwidth"))
    return out


@_findings.register
def _(m: PressureStep, prediction: np.ndarray, noise: Noise, v_over_r: Mapping[str, float]) -> list[Finding]:
    late = _unsettled(m, prediction, "ΔP", "the model's response")
    if late:
        return late
    out = []
    data, model = _steady(m, observed(m)), _steady(m, prediction)
    ratio = data / model if model else math.nan
    if _slip(ratio):
        out.append(Finding(m.label, f"the steady ΔP is {_times(ratio)} the model's", (),
                           "the pressure column (dp_bar / dp_kPa / dp_Pa) or the step's flow (flow_lps)"))
    elif _level_matters(m, ratio, model, noise):
        out.append(Finding(m.label, f"the steady ΔP is {_percent(ratio)} the model's",
                           ("yield stress of the fluid", "field in the gap", "the flow at the step",
                            "pressure-sensor gain or zero")))
    out += _timing(m, prediction, "ΔP builds up", "the model's response",
                   ("chain-formation time of the fluid", "fluid compressibility and trapped air",
                    "the coil's L/R and eddy currents", "pressure-sensor bandwidth"))
    return out


@_findings.register
def _(m: FieldCurve, prediction: np.ndarray, noise: Noise, v_over_r: Mapping[str, float]) -> list[Finding]:
    y = observed(m)
    on = prediction > 0.05 * float(np.max(np.abs(prediction)) or 1.0)
    if not np.any(on):
        return []
    fit = _wls(np.zeros(int(np.sum(on))), y[on] / prediction[on], prediction[on] ** 2, slope=False)
    ratio = fit.a  # data ≈ ratio × model
    if _slip(ratio):
        return [Finding(m.label, f"the gap field is {_times(ratio)} the model's", (),
                        "the field column (H_Apm / H_kApm) or the coil-current columns (I_<coil>, A or mA)")]
    if abs(ratio - 1.0) < max(SMALL_RATIO, _limit(fit.dof) * fit.se_a):
        return []
    top = y[on] / prediction[on]
    grows = _trend(m.currents[on, m.varied], top)
    shape = "" if not grows else (", and more so at high current" if (grows < 0) == (ratio < 1) else
                                  ", and less so at high current")
    return [Finding(m.label, f"the field per ampere is {_percent(ratio)} the model's{shape}",
                    ("gap width (the field goes as 1/gap)", "steel permeability or saturation (B–H curve)",
                     "turns per coil", "current-sensor gain", "Hall probe calibration or position"))]


@_findings.register
def _(m: FlowCurve, prediction: np.ndarray, noise: Noise, v_over_r: Mapping[str, float]) -> list[Finding]:
    y, q = observed(m), m.flow
    settings, index = nominal_settings(m)
    off = [k for k in range(len(settings)) if not np.any(settings[k])]
    out: list[Finding] = []
    if off:
        rows = np.nonzero(np.isin(index, off) & (q > 0) & (np.abs(prediction) > 0))[0]
        out += _off_state(m, rows, y, prediction, noise)
    out += _field_part(m, settings, index, y, prediction, noise)
    out += _order(m, index, y, prediction, noise)
    return out


def _off_state(m: FlowCurve, rows: np.ndarray, y: np.ndarray, prediction: np.ndarray, noise: Noise) -> list[Finding]:
    """The off-state level and its scaling with flow: ΔP_data/ΔP_model ≈ a·(Q/Q_mid)^b."""
    if len(rows) < 3:
        return []
    ratio = y[rows] / prediction[rows]
    level = float(np.median(ratio))
    if _slip(level):
        return [Finding(m.label, f"the off-state ΔP is {_times(level)} the model's", (),
                        "the pressure column (dp_bar / dp_kPa / dp_Pa) or the flow column (flow_lps / flow_lpm)")]
    good = ratio > 0
    x = np.log(m.flow[rows][good] / np.exp(np.mean(np.log(m.flow[rows][good]))))
    if np.sum(good) < 4 or np.ptp(x) == 0:
        return []
    fit = _wls(x, np.log(ratio[good]), prediction[rows][good] ** 2)
    out = []
    if abs(fit.b) >= max(SMALL_EXPONENT, _limit(fit.dof) * fit.se_b):
        high = math.exp(fit.a + fit.b * float(np.max(x)))
        causes = ("minor losses or inertia at the ports (ΔP ∝ Q²)", "turbulence at the entry",
                  "flow-meter non-linearity") if fit.b > 0 else (
                  "shear thinning of the carrier fluid", "the fluid warming at high flow",
                  "flow-meter non-linearity")
        out.append(Finding(m.label, f"the off-state ΔP is {_percent(high)} the model's at the highest flow and "
                           f"scales as Q^{fit.b:+.2f} relative to it", causes))
        return out
    level = _wls(x, np.log(ratio[good]), prediction[rows][good] ** 2, slope=False)
    if abs(math.exp(level.a) - 1.0) >= max(SMALL_RATIO, _limit(level.dof) * level.se_a):
        out.append(Finding(m.label, f"the off-state ΔP is {_percent(math.exp(level.a))} the model's at every flow",
                           ("viscosity (fluid temperature)", "gap width (ΔP ∝ 1/gap³)", "flow-meter gain",
                            "pressure-sensor gain")))
    return out


def _field_part(m: FlowCurve, settings: np.ndarray, index: np.ndarray, y: np.ndarray, prediction: np.ndarray,
                noise: Noise) -> list[Finding]:
    """The field part ΔP(I) − ΔP(0) at the same flows against the model's: its level, and its trend with current
    and with flow."""
    off = [k for k in range(len(settings)) if not np.any(settings[k])]
    if not off:
        return []
    off_rows = np.nonzero(index == off[0])[0]
    order = np.argsort(m.flow[off_rows])
    qf, yf, pf = m.flow[off_rows][order], y[off_rows][order], prediction[off_rows][order]
    ratios, currents, flows, weights = [], [], [], []
    for k in range(len(settings)):
        if k in off:
            continue
        rows = np.nonzero(index == k)[0]
        rows = rows[(m.flow[rows] >= qf[0]) & (m.flow[rows] <= qf[-1])]
        data = y[rows] - np.interp(m.flow[rows], qf, yf)
        model = prediction[rows] - np.interp(m.flow[rows], qf, pf)
        keep = np.abs(model) > 5 * noise.sigma
        ratios += list(data[keep] / model[keep])
        weights += list(model[keep] ** 2)
        currents += [float(np.max(np.abs(settings[k])))] * int(np.sum(keep))
        flows += list(m.flow[rows][keep])
    if len(ratios) < 3:
        return []
    r, w = np.array(ratios), np.array(weights)
    fit = _wls(np.zeros(len(r)), r, w, slope=False)
    level = fit.a
    if abs(level - 1.0) < max(SMALL_RATIO, _limit(fit.dof) * fit.se_a):
        return []
    trend = []
    for name, x in (("current", np.array(currents)), ("flow", np.array(flows))):
        t = _trend(x, r)
        if t:
            trend.append(f"{'falling' if t < 0 else 'rising'} with {name}")
    shape = f" ({', '.join(trend)})" if trend else ""
    causes = ("yield stress of the fluid (its τy(H) curve)", "field in the gap (gap width, steel, turns)",
              "current-sensor gain")
    if any("with flow" in t for t in trend):
        causes += ("chains broken by the flow (a field loss with flow)", "flow-meter gain")
    return [Finding(m.label, f"the field part of ΔP is {_percent(level)} the model's{shape}", causes)]


def _order(m: FlowCurve, index: np.ndarray, y: np.ndarray, prediction: np.ndarray, noise: Noise) -> list[Finding]:
    """A setting recorded in two separate blocks of lines whose relative residual differs beyond the noise."""
    order = np.argsort(m.lines, kind="stable")
    out = []
    for k in np.unique(index):
        at = np.nonzero(index[order] == k)[0]  # positions in line order
        blocks = np.split(order[at], np.nonzero(np.diff(at) > 1)[0] + 1)
        if len(blocks) < 2:
            continue
        first, last = blocks[0], blocks[-1]
        if min(len(first), len(last)) < 3:
            continue
        both = np.r_[first, last]
        fit = _wls(np.r_[np.zeros(len(first)), np.ones(len(last))], (y[both] - prediction[both]) /
                   np.abs(prediction[both]), prediction[both] ** 2)  # b: the second record's shift
        shift = (fit.a, fit.a + fit.b)
        if abs(fit.b) >= max(SMALL_RATIO, _limit(fit.dof) * fit.se_b):
            out.append(Finding(m.label, f"the same setting reads {abs(shift[1] - shift[0]):.1%} "
                               f"{'higher' if shift[1] > shift[0] else 'lower'} when recorded again (lines "
                               f"{int(m.lines[last].min())}–{int(m.lines[last].max())} against "
                               f"{int(m.lines[first].min())}–{int(m.lines[first].max())}): it depends on the "
                               "recording order",
                               ("the fluid warming or cooling over the test (viscosity)",
                                "remanent magnetisation of the steel after a high current",
                                "sensor drift", "settling of the particles")))
    return out


# -- helpers --------------------------------------------------------------------------------------------------
def _limit(dof: float) -> float:
    """Two-sided Student-t quantile at DIAGNOSIS_P with `dof` degrees of freedom (inf for none)."""
    return float(stats.t.isf(DIAGNOSIS_P / 2, dof)) if dof > 0 else math.inf


@dataclass(frozen=True)
class _Line:
    """A weighted least-squares line z ≈ a + b·x with standard errors from its own residuals."""

    a: float
    b: float
    se_a: float
    se_b: float
    dof: float


def _wls(x: np.ndarray, z: np.ndarray, w: np.ndarray, slope: bool = True) -> _Line:
    """z ≈ a + b·x (or a alone) with weights `w`; the residual variance sets the standard errors."""
    design = np.column_stack([np.ones(len(z)), x]) if slope else np.ones((len(z), 1))
    sw = np.sqrt(w / np.mean(w))
    coef, *_ = np.linalg.lstsq(design * sw[:, None], z * sw, rcond=None)
    dof = len(z) - design.shape[1]
    r = (z - design @ coef) * sw
    s2 = float(r @ r) / dof if dof > 0 else math.inf
    cov = s2 * np.linalg.pinv((design * sw[:, None]).T @ (design * sw[:, None]))
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return _Line(float(coef[0]), float(coef[1]) if slope else 0.0, float(se[0]), float(se[1]) if slope else 0.0,
                 float(dof))


def _steady(m: Step, y: np.ndarray) -> float:
    tail = m.t >= m.t[-1] - TAIL * (m.t[-1] - m.t[0])
    return float(np.mean(y[tail]))


def _settled(m: Step, y: np.ndarray) -> bool:
    """Whether `y` changes by less than SETTLED of its rise between the two halves of the record's tail."""
    tail = m.t >= m.t[-1] - TAIL * (m.t[-1] - m.t[0])
    half = m.t >= m.t[-1] - 0.5 * TAIL * (m.t[-1] - m.t[0])
    if not np.any(tail & ~half):  # too sparse a record to tell: taken as settled
        return True
    rise = abs(float(np.mean(y[half])) - float(y[0])) or 1.0
    return abs(float(np.mean(y[half])) - float(np.mean(y[tail & ~half]))) < SETTLED * rise


def _unsettled(m: Step, prediction: np.ndarray, what: str, against: str) -> list[Finding]:
    """A finding when the data settle within the record but the model does not: the response is much faster
    than the model's (a time column in seconds headed ms?); [] otherwise."""
    y = observed(m)
    if _settled(m, prediction) or not _settled(m, y):
        return []
    data = _rise_time(m.t, y)
    k = max(int(np.searchsorted(m.t, 0.02 * m.t[-1])), 2)
    slope = (prediction[k] - prediction[0]) / (m.t[k] - m.t[0]) if m.t[k] > m.t[0] else 0.0
    model = (_steady(m, y) - float(y[0])) / slope if slope else math.inf  # the model's τ were its end the data's
    ratio = model / data if data > 0 else math.inf
    if ratio >= UNIT_SLIP:
        return [Finding(m.label, f"{what} settles {_times(ratio)} faster than {against} (63 % at {data * 1e3:.3g} ms "
                        f"where the model needs about {model * 1e3:.3g} ms and has not settled by the record's end)",
                        (), "the time column (t_ms over seconds?)")]
    return [Finding(m.label, f"{what} settles within the record, {against} does not (63 % at {data * 1e3:.3g} ms, "
                    f"the model about {model * 1e3:.3g} ms)",
                    ("inductance or time constant of the model", "eddy currents in solid steel",
                     "a driver that forces the current"))]


def _rise_time(t: np.ndarray, y: np.ndarray) -> float:
    """Time (s) to reach RISE of the change from the first to the steady value; nan when there is no change."""
    start, end = float(y[0]), float(np.mean(y[-max(3, len(y) // 10):]))
    if end == start:
        return math.nan
    progress = (y - start) / (end - start)
    above = np.nonzero(progress >= RISE)[0]
    if not len(above) or above[0] == 0:
        return math.nan
    k = above[0]
    return float(np.interp(RISE, [progress[k - 1], progress[k]], [t[k - 1], t[k]]))


def _timing(m: Step, prediction: np.ndarray, what: str, against: str, causes: tuple[str, ...]) -> list[Finding]:
    data, model = _rise_time(m.t, observed(m)), _rise_time(m.t, prediction)
    if not (math.isfinite(data) and math.isfinite(model) and data > 0 and model > 0):
        return []
    ratio = data / model
    if _slip(ratio):
        hint = "t_ms over seconds?" if ratio < 1 else "t_s over milliseconds?"
        return [Finding(m.label, f"{what} {_times(1 / ratio)} {'faster' if ratio < 1 else 'slower'} than "
                        f"{against} ({data * 1e3:.3g} ms against {model * 1e3:.3g} ms to 63 %)", (),
                        f"the time column ({hint})")]
    if abs(ratio - 1.0) < SMALL_TIMING:
        return []
    return [Finding(m.label, f"{what} {ratio:.3g}× as slowly as {against} predicts ({data * 1e3:.3g} ms against "
                    f"{model * 1e3:.3g} ms to 63 %)", causes)]


def _level_matters(m: Step, ratio: float, model: float, noise: Noise) -> bool:
    if not math.isfinite(ratio):
        return False
    n = int(np.sum(m.t >= m.t[-1] - TAIL * (m.t[-1] - m.t[0])))
    se = noise.sigma * math.sqrt(noise.inflation / max(n, 1)) / abs(model)
    return abs(ratio - 1.0) >= max(SMALL_RATIO, _limit(noise.dof) * se)


def _trend(x: np.ndarray, r: np.ndarray) -> float:
    """The sign of a clear trend of `r` with `x` (Spearman |ρ| ≥ 0.6 over ≥ 2 distinct x), else 0."""
    if len(np.unique(x)) < 2 or len(r) < 4:
        return 0.0
    rx, rr = np.argsort(np.argsort(x)), np.argsort(np.argsort(r))
    rho = float(np.corrcoef(rx, rr)[0, 1])
    return math.copysign(1.0, rho) if abs(rho) >= 0.6 else 0.0


def _slip(ratio: float) -> bool:
    return math.isfinite(ratio) and ratio != 0 and (abs(ratio) >= UNIT_SLIP or abs(ratio) <= 1 / UNIT_SLIP)


def _times(ratio: float) -> str:
    return f"{abs(ratio):.3g}×" if abs(ratio) >= 1 else f"1/{1 / abs(ratio):.3g} of"


def _percent(ratio: float) -> str:
    return f"{abs(ratio - 1):.1%} {'high' if ratio > 1 else 'low'} against"
