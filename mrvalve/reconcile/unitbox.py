"""The space a reconcile fit searches: each fitted parameter on the unit box of its fitting bounds (log for
scale-like ones), starts inside it, and a residual function with a forward-difference Jacobian of absolute
steps, so that a parameter starting on a bound still moves."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .effects import Parameter

FD_STEP = 1e-3  # finite-difference step on the unit box of a parameter's bounds
INSIDE = 2e-3  # how far inside its bounds (unit box) a fit starts
BOUND_TOLERANCE = 1e-3  # a fitted value this close to a bound (unit box) is on it


class UnitBox:
    """Fitted parameters on the unit box of their fitting-space bounds (log for scale-like ones)."""

    def __init__(self, params: list[tuple[str, Parameter]]):
        self.params = params
        self.lo = np.array([p.fit_bounds[0] for _, p in params])
        self.span = np.array([p.fit_bounds[1] - p.fit_bounds[0] for _, p in params])

    def unit(self, values: Sequence[float]) -> np.ndarray:
        """Config-unit values → unit box, clipped to it."""
        u = [(p.to_fit(v) - lo) / s for (_, p), v, lo, s in zip(self.params, values, self.lo, self.span, strict=True)]
        return np.clip(np.array(u, dtype=float), 0.0, 1.0)

    def value(self, j: int, u: float) -> float:
        """The config-unit value of parameter `j` at unit-box coordinate `u`."""
        return self.params[j][1].from_fit(float(self.lo[j] + u * self.span[j]))

    def values(self, u: np.ndarray) -> dict[str, float]:
        """name → config-unit value at the unit-box point `u`."""
        return {name: self.value(j, x) for j, ((name, _), x) in enumerate(zip(self.params, u, strict=True))}


class Residuals:
    """A residual function that remembers its last value, with a forward-difference Jacobian of absolute steps
    (FD_STEP on the unit box, taken inwards at the upper bound) so that a bound is no obstacle."""

    def __init__(self, fun: Callable[[np.ndarray], np.ndarray]):
        self.fun = fun
        self._last: tuple[bytes, np.ndarray] | None = None

    def __call__(self, u: np.ndarray) -> np.ndarray:
        key = np.asarray(u, dtype=float).tobytes()
        if self._last is None or self._last[0] != key:
            self._last = (key, self.fun(np.asarray(u, dtype=float)))
        return self._last[1]

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        f0 = self(u)
        columns = []
        for j in range(len(u)):
            h = FD_STEP if u[j] + FD_STEP <= 1.0 else -FD_STEP
            shifted = np.array(u, dtype=float)
            shifted[j] += h
            columns.append((self.fun(shifted) - f0) / h)
        return np.column_stack(columns)


def on_bound(p: Parameter, value: float) -> bool:
    """Whether `value` lies within BOUND_TOLERANCE of either bound of `p` on its unit box."""
    lo, hi = p.fit_bounds
    u = (p.to_fit(value) - lo) / (hi - lo)
    return u <= BOUND_TOLERANCE or u >= 1.0 - BOUND_TOLERANCE


def starts_inside(u0: np.ndarray, expensive: bool) -> list[np.ndarray]:
    """Starting points on the unit box: the given one and, for cheap models, two more inside.

    None lies on a bound (the trust-region solver hardly leaves a bound it starts on), but within INSIDE of it.
    """
    u0 = np.clip(u0, INSIDE, 1.0 - INSIDE)
    if expensive:
        return [u0]
    return [u0, np.full_like(u0, 0.2), np.full_like(u0, 0.8)]
