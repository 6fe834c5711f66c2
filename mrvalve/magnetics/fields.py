"""Field quantities from a grid solution: B at points, probe profiles, saturation.

B is evaluated from the same bilinear-in-(r², z) interpolation of ψ that the
discretisation uses, so probe values are the solver's own field, not a
smoothed copy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..geometry.model import Probe
from ..materials.library import Material
from .grid import Grid
from .solution import PartSaturation, ProbeResult, SegmentResult


def locate(axis: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Index of the cell along `axis` containing each x (clipped to the grid)."""
    return np.clip(np.searchsorted(axis, x, side="right") - 1, 0, len(axis) - 2)


def b_at(grid: Grid, psi: np.ndarray, r: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(B_r, B_z) in T at points (r, z) in m, from nodal ψ of shape (nz, nr)."""
    i, j = locate(grid.r, r), locate(grid.z, z)
    s0, s1 = grid.r[i] ** 2, grid.r[i + 1] ** 2
    t = (r**2 - s0) / (s1 - s0)
    u = (z - grid.z[j]) / (grid.z[j + 1] - grid.z[j])
    p00, p10 = psi[j, i], psi[j, i + 1]
    p01, p11 = psi[j + 1, i], psi[j + 1, i + 1]
    dpsi_ds = ((p10 - p00) * (1 - u) + (p11 - p01) * u) / (s1 - s0)
    dpsi_dz = ((p01 - p00) * (1 - t) + (p11 - p10) * t) / (grid.z[j + 1] - grid.z[j])
    with np.errstate(divide="ignore", invalid="ignore"):
        br = np.where(r > 0, -dpsi_dz / r, 0.0)
    return br, 2.0 * dpsi_ds


def _probe_samples(grid: Grid, probe: Probe) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample points (r, z) and the length each represents, one per grid cell crossed."""
    vertical = abs(probe.r1 - probe.r0) < 1e-12
    axis = grid.z if vertical else grid.r
    lo, hi = (probe.z0, probe.z1) if vertical else (probe.r0, probe.r1)
    lo, hi = min(lo, hi), max(lo, hi)
    inner = axis[(axis > lo) & (axis < hi)]
    edges = np.concatenate([[lo], inner, [hi]])
    mids = 0.5 * (edges[1:] + edges[:-1])
    weight = np.diff(edges)
    if vertical:
        return np.full_like(mids, probe.r0), mids, weight
    # general straight probe: parametrise by its radial coordinate
    t = (mids - probe.r0) / (probe.r1 - probe.r0)
    zs = probe.z0 + t * (probe.z1 - probe.z0)
    return mids, zs, weight * probe.length / abs(probe.r1 - probe.r0)


def probe_result(
    grid: Grid,
    psi: np.ndarray,
    probe: Probe,
    material_at_cell: np.ndarray,
    materials: Sequence[Material],
) -> ProbeResult:
    """|H| and |B| along a probe; H from each sampled cell's own B–H curve."""
    r, z, weight = _probe_samples(grid, probe)
    br, bz = b_at(grid, psi, r, z)
    b = np.hypot(br, bz)
    mat_idx = material_at_cell[locate(grid.z, z), locate(grid.r, r)]
    h = np.empty_like(b)
    for k in np.unique(mat_idx):
        sel = mat_idx == k
        h[sel] = materials[k].h_of_b(b[sel])
    mean_h = float(np.sum(weight * h) / np.sum(weight))
    segments = []
    for z0, z1 in probe.active:
        sel = (z >= z0) & (z <= z1)
        if np.any(sel):
            seg_mean = float(np.sum(weight[sel] * h[sel]) / np.sum(weight[sel]))
            segments.append(SegmentResult(z0, z1, seg_mean))
    return ProbeResult(
        name=probe.name,
        r=r,
        z=z,
        weight=weight,
        h=h,
        b=b,
        br=br,
        bz=bz,
        mean_h=mean_h,
        segments=tuple(segments),
    )


def part_saturation(
    region: str, material: Material, b2: np.ndarray, volume: np.ndarray
) -> PartSaturation:
    """Peak and mean |B| of one steel part and where it sits on its curve."""
    b = np.sqrt(np.maximum(b2, 0.0))
    peak = float(b.max())
    mean = float(np.dot(volume, b) / volume.sum())
    curve_b = np.linspace(0.01, 2.6, 600)
    mu_d = material.mu_r_differential(curve_b)
    mu_max = float(mu_d.max())
    past = np.flatnonzero((mu_d < 0.1 * mu_max) & (curve_b > curve_b[np.argmax(mu_d)]))
    knee = float(curve_b[past[0]]) if len(past) else float(curve_b[-1])
    mu_peak = float(material.mu_r_differential(np.array([peak]))[0])
    # the state follows the |B| exceeded by 5 % of the volume: the single peak
    # sits at a re-entrant corner, where |B| grows as the grid is refined
    b95 = _volume_quantile(b, volume, 0.95)
    ratio = float(material.mu_r_differential(np.array([b95]))[0]) / mu_max
    state = "linear" if ratio > 0.5 else ("knee" if ratio >= 0.1 else "saturated")
    return PartSaturation(
        region=region,
        material=material.name,
        b_peak=peak,
        b_mean=mean,
        h_peak=float(material.h_of_b(np.array([peak]))[0]),
        mu_r_secant_peak=float(material.mu_r_secant(np.array([max(peak, 1e-6)]))[0]),
        mu_r_differential_peak=mu_peak,
        b_p95=b95,
        b_knee=knee,
        saturated_fraction=float(volume[b > knee].sum() / volume.sum()),
        state=state,
    )


def _volume_quantile(values: np.ndarray, volume: np.ndarray, q: float) -> float:
    """The value below which a share `q` of the volume lies."""
    order = np.argsort(values)
    cum = np.cumsum(volume[order]) / volume.sum()
    return float(values[order][min(np.searchsorted(cum, q), len(values) - 1)])
