"""What a rig's sensor does to a signal between the valve and the log: dead time, first-order lag, gain and
offset, and a flow meter's gain (which moves the flow the valve ran at, not the reading).

These effects change the *reading*, not the valve, so they transform the
model's prediction of a recorded step (current or pressure channel) instead of
the config. Times in s; the prediction in the measurement's SI unit. Before
t = 0 (the recorded switching instant) a step's signal holds its first value.
"""

from __future__ import annotations

import numpy as np

from ..hydraulics.dynamics import first_order_lag
from .measured import FlowCurve, Measurement, Step
from .noise import nominal_settings


def dead_time(m: Measurement, prediction: np.ndarray, delay: float) -> np.ndarray:
    """The reading of a sensor that reports `prediction` (at `m.t`) `delay` s late; other measurements unchanged."""
    if not isinstance(m, Step) or delay <= 0.0:
        return prediction
    return np.interp(m.t - delay, m.t, prediction, left=float(prediction[0]))


def lag(m: Measurement, prediction: np.ndarray, tau: float) -> np.ndarray:
    """The reading of a first-order sensor (time constant `tau` s) of `prediction` at `m.t`.

    Exact for a prediction that is piecewise linear between the samples; the
    sensor has settled on the first value before the first sample.
    """
    if not isinstance(m, Step) or tau <= 0.0:
        return prediction
    return first_order_lag(m.t, prediction, tau)


def gain(m: Measurement, prediction: np.ndarray, factor: float, offset: float = 0.0) -> np.ndarray:
    """The reading of a sensor of gain `factor` and zero `offset` (the measurement's SI unit)."""
    return factor * np.asarray(prediction, dtype=float) + offset


def flow_gain(m: Measurement, prediction: np.ndarray, factor: float) -> np.ndarray:
    """What a ΔP–flow file shows when its flow meter reads `factor` × the true flow: at each recorded flow q the
    valve ran at q/factor, so each series' prediction (sorted by flow) is taken at q/factor, linearly
    extrapolated past its ends. Other measurements unchanged."""
    if not isinstance(m, FlowCurve) or factor == 1.0:
        return prediction
    out = np.array(prediction, dtype=float)
    _, index = nominal_settings(m)
    for k in np.unique(index):
        rows = np.nonzero(index == k)[0]
        rows = rows[np.argsort(m.flow[rows], kind="stable")]
        q, y = m.flow[rows], out[rows]
        if len(rows) < 2 or np.ptp(q) == 0:
            continue
        out[rows] = _linear(q / factor, q, y)
    return out


def _linear(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """np.interp with straight-line extrapolation from the two end points on either side; `xp` ascending, repeated
    points (replicates at one set point) averaged first."""
    xp, where = np.unique(xp, return_inverse=True)
    fp = np.bincount(where, weights=fp) / np.bincount(where)
    y = np.interp(x, xp, fp)
    if len(xp) < 2:
        return y
    lo, hi = x < xp[0], x > xp[-1]
    y[lo] = fp[0] + (x[lo] - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0])
    y[hi] = fp[-1] + (x[hi] - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    return y
