"""`FieldSolution`: the one result type every magnetostatic backend returns.

Everything here is backend-neutral: the built-in solver and FEMM both fill
the same probes, coil quantities and saturation summaries, so tables,
evaluation and sweeps never know which backend ran.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SegmentResult:
    """Mean |H| over one active stretch of a gap probe (z in m, H in A/m)."""

    z0: float
    z1: float
    mean_h: float


@dataclass(frozen=True)
class ProbeResult:
    """Field sampled along a probe line.

    `weight` is the probe length each sample stands for (m), so the mean of
    any profile is ``sum(weight * x) / sum(weight)``.
    """

    name: str
    r: np.ndarray  # m
    z: np.ndarray  # m
    weight: np.ndarray  # m
    h: np.ndarray  # |H|, A/m
    b: np.ndarray  # |B|, T
    br: np.ndarray  # B_r, T
    bz: np.ndarray  # B_z, T
    mean_h: float  # A/m, length-weighted mean of |H|
    segments: tuple[SegmentResult, ...]


@dataclass(frozen=True)
class PartSaturation:
    """Where a steel part sits on its B–H curve (the thesis' Fig. 4.8 view).

    `b_p95` is the |B| exceeded in 5 % of the part's volume. `state` is
    ``linear`` while the differential permeability at `b_p95` is above half
    the curve's maximum, ``saturated`` below a tenth of it, and ``knee`` in
    between (the single peak sits at a re-entrant corner and grows as the grid
    is refined, so it does not decide the state). `b_knee` is the |B| at which the
    differential permeability has fallen to a tenth of its maximum, and
    `saturated_fraction` the share of the part's volume above it.
    """

    region: str
    material: str
    b_peak: float  # T
    b_mean: float  # T, volume-weighted
    b_p95: float  # T, exceeded in 5 % of the volume
    h_peak: float  # A/m at b_peak
    mu_r_secant_peak: float
    mu_r_differential_peak: float
    b_knee: float  # T
    saturated_fraction: float
    state: str


@dataclass(frozen=True)
class SolverInfo:
    """How the solution was obtained."""

    backend: str
    grid_shape: tuple[int, int]  # (nz, nr) nodes; (0, 0) where no grid exists
    unknowns: int
    iterations: int
    residual: float  # final relative residual
    wall_time: float  # s
    converged: bool
    elements: int = 0  # triangles of a body-fitted mesh; 0 on a grid


@dataclass(frozen=True)
class FieldMap:
    """Field over the r–z half-section, for plots (grid nodes in m)."""

    r: np.ndarray  # (nr,) node radii
    z: np.ndarray  # (nz,) node heights
    psi: np.ndarray  # (nz, nr) r·Aφ at nodes, Wb/rad
    b: np.ndarray  # (nz-1, nr-1) |B| per cell, T


@dataclass(frozen=True)
class MeshFieldMap:
    """Field of a P2 solution on its triangle mesh, for plots (m, T)."""

    nodes: np.ndarray  # (n, 2) r, z of the P2 nodes (vertices first, then edge midpoints)
    triangles: np.ndarray  # (nt, 3) vertex indices
    elements: np.ndarray  # (nt, 6) P2 node indices
    a: np.ndarray  # (n,) Aφ at the nodes, Wb/m
    b: np.ndarray  # (nt, nq) |B| at each element's quadrature points, T
    region: np.ndarray  # (nt,) region index, −1 background

    @property
    def psi(self) -> np.ndarray:
        """r·Aφ at the nodes (Wb/rad): its contours are flux lines."""
        return self.nodes[:, 0] * self.a


@dataclass(frozen=True)
class DiscretisationError:
    """Estimated relative discretisation errors (answer − converged, as fractions of the answer).

    `probe_mean[k]` for probe k's mean |H|, `segments[k][j]` for its j-th active
    segment, `flux_linkage[c]` for coil c. Zero where the figure itself is zero.
    """

    probe_mean: tuple[float, ...]
    segments: tuple[tuple[float, ...], ...]
    flux_linkage: tuple[float, ...]

    @property
    def worst(self) -> float:
        """The largest relative error of any figure (magnitude)."""
        values = [*self.probe_mean, *(v for seg in self.segments for v in seg), *self.flux_linkage]
        return max((abs(v) for v in values), default=0.0)


@dataclass(frozen=True)
class FieldSolution:
    """Magnetostatic solution at one set of coil currents.

    Coil arrays follow the order of `coil_names`. `inductance_incremental`
    is the matrix ∂λ_j/∂I_k (H); its diagonal is each coil's incremental
    self-inductance.
    """

    coil_names: tuple[str, ...]
    currents: np.ndarray  # A
    flux_linkage: np.ndarray  # Wb-turn
    inductance_incremental: np.ndarray  # H, (N, N)
    energy: float  # J, stored field energy ∫∫∫ ∫H·dB dV
    coenergy: float  # J, ∫∫∫ ∫B·dH dV
    probes: tuple[ProbeResult, ...]
    saturation: tuple[PartSaturation, ...]
    solver: SolverInfo
    field: FieldMap | MeshFieldMap | None = None
    state: object | None = None  # backend state for warm starts (fd: `WarmStart`)
    error: DiscretisationError | None = None  # estimated discretisation error, where it was estimated

    @property
    def inductance_secant(self) -> np.ndarray:
        """λ/I per coil (H); the incremental self-inductance where I = 0."""
        with np.errstate(divide="ignore", invalid="ignore"):
            sec = self.flux_linkage / self.currents
        diag = np.diag(self.inductance_incremental)
        return np.where(self.currents != 0, sec, diag)

    def probe(self, name: str) -> ProbeResult:
        for p in self.probes:
            if p.name == name:
                return p
        raise KeyError(name)
