"""Rise times of a step signal: the 63.2 % / 95 % levels and where a sampled progress first reaches them."""

from __future__ import annotations

import math

import numpy as np

LEVELS = (1.0 - math.exp(-1.0), 0.95)  # 63.2 % and 95 % of the change


def first_crossing(t: np.ndarray, progress: np.ndarray, level: float) -> float:
    """First time (s) the progress (0 at the start, 1 at the end) reaches `level`, linear between samples.

    nan when it never does.

    >>> first_crossing(np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.5, 1.0]), 0.75)
    1.5
    """
    reached = np.nonzero(progress >= level)[0]
    if len(reached) == 0:
        return math.nan
    k = int(reached[0])
    if k == 0:
        return float(t[0])
    p0, p1 = progress[k - 1], progress[k]
    return float(t[k - 1] + (level - p0) / (p1 - p0) * (t[k] - t[k - 1]))
