"""The lookup table: quantities on a grid of coil currents, and multilinear interpolation in it.

The thesis ran FEMM once per current combination and interpolated a table
(its §6.2); here a table is built once per design (`tables.build`), stored
(`tables.store`) and read by everything downstream, which never re-solves a
point the table holds.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..base.errors import MrvalveError

CHECK_RTOL = 1e-4  # of each quantity's largest magnitude over the table


@dataclass(frozen=True)
class Table:
    """Quantities on the full grid of coil currents (SI units).

    `quantities` maps names such as ``gap.mean_H`` (A/m),
    ``gap.active_H[0]`` (A/m), ``small.flux_linkage`` (Wb-turn),
    ``small.L_secant``, ``small.L_incremental`` (H), ``small.L_over_R`` (s)
    and ``L_incremental[small,large]`` (H) to arrays of the grid's shape;
    `profiles` maps each probe to (z in m, |H| of shape grid + (n_z,)).
    """

    coil_names: tuple[str, ...]
    axes: tuple[np.ndarray, ...]  # A, one increasing axis per coil
    resistance: dict[str, float]  # Ω
    quantities: dict[str, np.ndarray]
    profiles: dict[str, tuple[np.ndarray, np.ndarray]]
    meta: dict = field(default_factory=dict, compare=False)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self.axes)

    def interpolate(self, name: str, currents: Sequence[float] | Mapping[str, float]) -> float:
        """Multilinear interpolation of a scalar quantity at coil currents (A)."""
        point = self._point(currents)
        if name not in self.quantities:
            raise MrvalveError(f"the table has no quantity {name!r} (it has: {', '.join(sorted(self.quantities))})")
        return float(grid_interpolator(self.axes, self.quantities[name])(point)[0])

    def profile(self, probe: str, currents: Sequence[float] | Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """(z in m, |H| in A/m) along a probe, interpolated at coil currents (A)."""
        z, h = self.profiles[probe]
        return z, grid_interpolator(self.axes, h)(self._point(currents))[0]

    def slice(self, fixed: Mapping[str, float]) -> Table:
        """The table over the other coils, with the coils in `fixed` held at those currents (A)."""
        keep = [k for k, n in enumerate(self.coil_names) if n not in fixed]
        quantities, profiles = dict(self.quantities), dict(self.profiles)
        for k in sorted((self.coil_names.index(n) for n in fixed), reverse=True):
            value = fixed[self.coil_names[k]]
            self._point([value if j == k else a[0] for j, a in enumerate(self.axes)])  # range check
            quantities = {n: _along_axis(v, k, value, self.axes[k]) for n, v in quantities.items()}
            profiles = {n: (z, _along_axis(h, k, value, self.axes[k])) for n, (z, h) in profiles.items()}
        return Table(
            coil_names=tuple(self.coil_names[k] for k in keep),
            axes=tuple(self.axes[k] for k in keep),
            resistance={n: self.resistance[n] for n in self.coil_names if n not in fixed},
            quantities=quantities,
            profiles=profiles,
            meta=self.meta,
        )

    def _point(self, currents) -> np.ndarray:
        if isinstance(currents, Mapping):
            missing = [c for c in self.coil_names if c not in currents]
            if missing:
                raise MrvalveError(f"no current given for coil(s) {', '.join(missing)}")
            currents = [currents[c] for c in self.coil_names]
        point = np.asarray(currents, dtype=float).reshape(1, -1)
        for k, (value, axis) in enumerate(zip(point[0], self.axes, strict=True)):
            if not axis[0] - 1e-12 <= value <= axis[-1] + 1e-12:
                raise MrvalveError(
                    f"current {value:g} A of coil {self.coil_names[k]!r} lies outside the table "
                    f"({axis[0]:g} … {axis[-1]:g} A); extend tables.currents and rebuild"
                )
        return point


def _along_axis(values: np.ndarray, k: int, x: float, axis: np.ndarray) -> np.ndarray:
    """`values` linearly interpolated at x along array axis k (which the table's axis `axis` labels)."""
    if len(axis) == 1:
        return np.take(values, 0, axis=k)
    i = int(np.clip(np.searchsorted(axis, x, side="right") - 1, 0, len(axis) - 2))
    w = (x - axis[i]) / (axis[i + 1] - axis[i])
    return (1 - w) * np.take(values, i, axis=k) + w * np.take(values, i + 1, axis=k)


def grid_interpolator(axes, values):
    """scipy's linear RegularGridInterpolator over `axes`, extrapolating; a singleton axis is held constant."""
    from scipy.interpolate import RegularGridInterpolator

    # singleton axes (a coil tabulated at one current) are handled by clipping to it
    axes = tuple(a if len(a) > 1 else np.array([a[0], a[0] + 1.0]) for a in axes)
    values = np.asarray(values)
    for k in range(len(axes)):
        if values.shape[k] == 1:
            values = np.concatenate([values, values], axis=k)
    return RegularGridInterpolator(axes, values, method="linear", bounds_error=False, fill_value=None)
