"""Non-uniform tensor grids whose lines include every region edge.

Each interval between consecutive break lines gets cells no larger than a
target size; thin intervals (gaps) get at least `min_cells` cells; and the
cell size grows geometrically (ratio `growth`) away from small cells so that
neighbouring cells never differ by more than that ratio, inside or outside
the device.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np

from ..base.errors import ConfigError, MrvalveWarning


@dataclass(frozen=True)
class GridSettings:
    """Resolution of the built-in solver's grid (metres)."""

    h_max: float = 1.0e-3  # largest cell inside the device
    h_far: float = 8e-3  # largest cell in the air around it
    min_cells: int = 3  # fewest cells across any interval, e.g. the gap
    growth: float = 1.4  # largest ratio of neighbouring cell sizes
    max_cells: int = 400_000  # larger grids are refused (a nonlinear solve would take minutes)

    def refined(self, factor: float) -> GridSettings:
        """Settings with every cell size divided by `factor` (cell counts × factor)."""
        return replace(self, h_max=self.h_max / factor, h_far=self.h_far / factor,
                       min_cells=int(round(self.min_cells * factor)))


@dataclass(frozen=True)
class Grid:
    """Node coordinates of a tensor grid in r (from the axis) and z (m)."""

    r: np.ndarray
    z: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        """(nz, nr) node counts."""
        return len(self.z), len(self.r)

    @property
    def cells(self) -> int:
        return (len(self.r) - 1) * (len(self.z) - 1)

    @property
    def r_centres(self) -> np.ndarray:
        return 0.5 * (self.r[1:] + self.r[:-1])

    @property
    def z_centres(self) -> np.ndarray:
        return 0.5 * (self.z[1:] + self.z[:-1])


def graded_axis(
    breaks: np.ndarray, inner: tuple[float, float], settings: GridSettings
) -> np.ndarray:
    """Node coordinates along one axis containing every break (m).

    `inner` is the (lo, hi) span of the device, where `h_max` applies;
    beyond it cells may grow to `h_far`.
    """
    breaks = np.asarray(breaks, dtype=float)
    widths = np.diff(breaks)
    mids = 0.5 * (breaks[1:] + breaks[:-1])
    inside = (mids >= inner[0]) & (mids <= inner[1])
    h_cap = np.where(inside, settings.h_max, settings.h_far)
    own = np.minimum(h_cap, widths / settings.min_cells)
    slope = settings.growth - 1.0

    def target(x: np.ndarray) -> np.ndarray:
        # distance from x to each interval, then the smallest size it allows
        d = np.maximum(0.0, np.maximum(breaks[:-1][None, :] - x[:, None], x[:, None] - breaks[1:][None, :]))
        cap = np.where((x >= inner[0]) & (x <= inner[1]), settings.h_max, settings.h_far)
        return np.minimum(np.min(own[None, :] + slope * d, axis=1), cap)

    nodes = [breaks[:1]]
    for a, b in zip(breaks[:-1], breaks[1:], strict=True):
        x = np.linspace(a, b, 257)
        density = 1.0 / target(x)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(x))])
        n = max(1, int(np.ceil(cum[-1] - 1e-9)))
        nodes.append(np.interp(np.linspace(0.0, cum[-1], n + 1)[1:], cum, x))
        nodes[-1][-1] = b
    return np.concatenate(nodes)


def build_grid(
    r_breaks: np.ndarray,
    z_breaks: np.ndarray,
    device: tuple[float, float, float],
    settings: GridSettings,
) -> Grid:
    """Tensor grid through all breaks; `device` is (r_max, z_min, z_max) of the valve (m)."""
    r = graded_axis(r_breaks, (0.0, device[0]), settings)
    z = graded_axis(z_breaks, (device[1], device[2]), settings)
    grid = Grid(r=r, z=z)
    check_size(grid, settings)
    return grid


# one nonlinear solve of the dual-coil valve (6 900 cells, 9 Newton steps) takes 0.17 s on the
# 2-core reference machine; 24 000 and 51 000 cells take 1.2 s and 3.3 s (time ∝ cells^1.5)
_REFERENCE_CELLS, _REFERENCE_SECONDS, _SCALING = 6_900, 0.17, 1.5
SLOW_SOLVE = 10.0  # s: an estimate above this is announced before solving


def solve_seconds(cells: int) -> float:
    """Rough wall time (s) of one nonlinear solve on a grid of `cells` cells."""
    return _REFERENCE_SECONDS * (cells / _REFERENCE_CELLS) ** _SCALING


def check_size(grid: Grid, settings: GridSettings) -> None:
    """Refuse a grid above `settings.max_cells`; warn, before any solve, when one solve will be slow."""
    nz, nr = grid.shape
    estimate = solve_seconds(grid.cells)
    size = f"{nz - 1} × {nr - 1} = {grid.cells} cells (about {estimate:.0f} s per nonlinear solve)"
    if grid.cells > settings.max_cells:
        raise ConfigError("solver.max_cells", f"the grid would have {size}, above the {settings.max_cells} allowed; "
                          "check the geometry's dimensions (mm), or coarsen solver.h_max / h_far, "
                          "or raise solver.max_cells")
    if estimate > SLOW_SOLVE:
        warnings.warn(f"large grid: {size}", MrvalveWarning, stacklevel=3)
