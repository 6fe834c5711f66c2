"""Discretisation of axisymmetric magnetostatics on a tensor grid.

Unknown: ψ = r·Aφ at the grid nodes. With s = r² the field is
B_z = 2·∂ψ/∂s and B_r = −(1/r)·∂ψ/∂z, and the volume element is
dV = 2πr·dr·dz = π·ds·dz. Inside each cell ψ is interpolated bilinearly in
(s, z): this represents a uniform axial field exactly and gives the correct
B_r ∝ r behaviour next to the axis, which a plain r–z interpolation does not.

Each cell becomes a 4×4 symmetric "permeance" matrix G with
ψ_cᵀ·G·ψ_c = ∫_cell |B|² dV (exact integration), i.e. a small reluctance
network per cell. The cell's reluctivity ν(|B|²) is evaluated at the
energy-mean B² = ψ_cᵀGψ_c / V_c, so the discrete energy Σ V_c·w(B²_c) is a
convex function of ψ whose gradient is Σ ν_c·G_c·ψ_c and whose Hessian
(Newton's exact Jacobian) is Σ [ν_c·G_c + (2ν'_c/V_c)(G_cψ_c)(G_cψ_c)ᵀ].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .grid import Grid

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


@dataclass(frozen=True)
class CellSystem:
    """Per-cell matrices of a grid and the map from cell entries to the sparse system."""

    grid: Grid
    nodes: np.ndarray  # (nc, 4) global node index of each cell corner
    G: np.ndarray  # (nc, 4, 4) permeance matrices, m (∫|B|²dV per ψ²)
    volume: np.ndarray  # (nc,) m³
    load: np.ndarray  # (nc, 4) 2π∫N dr dz per node: source per unit current density, m²
    free: np.ndarray  # (n_free,) global indices of non-Dirichlet nodes
    entry_keep: np.ndarray  # (nc*16,) bool: entries with both nodes free
    entry_slot: np.ndarray  # (kept,) position of each kept entry in the CSR data
    pattern: sp.csr_matrix  # CSR structure of the free-node system (data = 0)
    band_order: np.ndarray | None  # free-node order of a narrower band than the natural one (None: natural)
    entry_map: sp.csr_matrix  # (nnz, nc*16): pattern data = entry_map @ flattened cell blocks
    permeance_map: sp.csr_matrix  # (nnz, nc): pattern data of Σ_c x_c·G_c = permeance_map @ x


def _weighted_mass_s(s0: np.ndarray, s1: np.ndarray) -> np.ndarray:
    """∫ N_a N_b / s ds for linear N on [s0, s1]: (n, 2, 2).

    Gauss–Legendre (8 points, exact to ~1e-8 even for s1 = 4·s0) off the
    axis; closed form on it, where the N_0 row multiplies ψ = 0 and is zeroed.
    """
    ds = s1 - s0
    out = np.zeros((len(s0), 2, 2))
    off = s0 > 0
    if np.any(off):
        a, b = s0[off, None], ds[off, None]
        s = a + 0.5 * b * (_GL_X[None, :] + 1.0)
        n1 = (s - a) / b
        n0 = 1.0 - n1
        w = 0.5 * b * _GL_W[None, :] / s
        out[off, 0, 0] = np.sum(w * n0 * n0, axis=1)
        out[off, 0, 1] = out[off, 1, 0] = np.sum(w * n0 * n1, axis=1)
        out[off, 1, 1] = np.sum(w * n1 * n1, axis=1)
    on = ~off
    out[on, 0, 1] = out[on, 1, 0] = 0.5
    out[on, 1, 1] = 0.5
    return out


def cell_system(grid: Grid) -> CellSystem:
    """Build the permeance matrices, loads and sparsity map of a grid."""
    r, z = grid.r, grid.z
    nr, nz = len(r), len(z)
    ii, jj = np.meshgrid(np.arange(nr - 1), np.arange(nz - 1))
    ii, jj = ii.ravel(), jj.ravel()
    n00 = jj * nr + ii
    nodes = np.column_stack([n00, n00 + 1, n00 + nr, n00 + nr + 1])

    s0, s1 = r[ii] ** 2, r[ii + 1] ** 2
    ds = s1 - s0
    dz = z[jj + 1] - z[jj]
    stiff = np.array([[1.0, -1.0], [-1.0, 1.0]])
    mass = np.array([[1.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 1.0 / 3.0]])
    # B_z² part: 4·(∂ψ/∂s)², B_r² part: (∂ψ/∂z)²/s; both times π ds dz
    as_ = (4.0 * np.pi / ds)[:, None, None] * stiff[None]
    mz = dz[:, None, None] * mass[None]
    msw = np.pi * _weighted_mass_s(s0, s1)
    kz = (1.0 / dz)[:, None, None] * stiff[None]
    # local node order a + 2b (a: r-local, b: z-local)
    G = np.einsum("cbd,cae->cbade", mz, as_) + np.einsum("cbd,cae->cbade", kz, msw)
    G = G.reshape(-1, 4, 4)
    volume = np.pi * ds * dz

    dr = r[ii + 1] - r[ii]
    int_n1 = ((r[ii + 1] ** 3 - r[ii] ** 3) / 3.0 - s0 * dr) / ds
    int_n0 = dr - int_n1
    half = 0.5 * dz
    load = 2.0 * np.pi * np.column_stack(
        [int_n0 * half, int_n1 * half, int_n0 * half, int_n1 * half]
    )

    fixed = np.zeros((nz, nr), dtype=bool)
    fixed[:, 0] = fixed[:, -1] = fixed[0, :] = fixed[-1, :] = True
    free = np.flatnonzero(~fixed.ravel())
    local = np.full(nr * nz, -1, dtype=np.int64)
    local[free] = np.arange(len(free))
    rows = np.repeat(local[nodes], 4, axis=1).ravel()
    cols = np.tile(local[nodes], (1, 4)).ravel()
    keep = (rows >= 0) & (cols >= 0)
    key = rows[keep] * len(free) + cols[keep]
    uniq, slot = np.unique(key, return_inverse=True)
    pattern = sp.csr_matrix(
        (np.zeros(len(uniq)), (uniq // len(free), uniq % len(free))),
        shape=(len(free), len(free)),
    )
    pattern.sort_indices()
    kept = np.flatnonzero(keep)
    entry_map = sp.csr_matrix((np.ones(len(kept)), (slot, kept)), shape=(len(uniq), keep.size))
    entry_map.sort_indices()
    permeance_map = sp.csr_matrix((G.reshape(-1)[kept], (slot, kept // 16)), shape=(len(uniq), len(volume)))
    permeance_map.sort_indices()
    return CellSystem(grid, nodes, G, volume, load, free, keep, slot, pattern, _band_order(nz - 2, nr - 2),
                      entry_map, permeance_map)


def _band_order(rows: int, columns: int) -> np.ndarray | None:
    """Free-node order for a narrow band, free nodes being numbered row by row (`columns` a row).

    The half-bandwidth is a row's length + 1 in that natural order; numbering
    column by column instead pays (a permutation per solve) only on a grid
    clearly longer than wide.
    """
    if columns <= 1.25 * rows:
        return None
    return np.arange(rows * columns).reshape(rows, columns).T.ravel()


def assemble(system: CellSystem, cell_values: np.ndarray) -> sp.csr_matrix:
    """Sparse free-node matrix from per-cell 4×4 blocks (nc, 4, 4)."""
    data = np.bincount(
        system.entry_slot,
        weights=cell_values.reshape(-1)[system.entry_keep],
        minlength=system.pattern.nnz,
    )
    # np.unique sorts keys row-major, which is CSR order
    return sp.csr_matrix((data, system.pattern.indices, system.pattern.indptr), shape=system.pattern.shape)


def scatter(system: CellSystem, cell_vectors: np.ndarray) -> np.ndarray:
    """Free-node vector from per-cell 4-vectors (nc, 4)."""
    n_all = len(system.grid.r) * len(system.grid.z)
    full = np.bincount(system.nodes.ravel(), weights=cell_vectors.ravel(), minlength=n_all)
    return full[system.free]


def expand(system: CellSystem, psi_free: np.ndarray) -> np.ndarray:
    """Full nodal ψ (nz·nr,) with zeros on the Dirichlet boundary."""
    full = np.zeros(len(system.grid.r) * len(system.grid.z))
    full[system.free] = psi_free
    return full


def eddy_mass(grid: Grid) -> np.ndarray:
    """Per-cell 4×4 eddy-current "mass" matrices per unit conductivity (m), (nc, 4, 4).

    With ψ bilinear in (s, z) as for G, ψ̇_cᵀ·M_c·ψ̇_c = ∫_cell (ψ̇/r)² dV
    = π∫∫ ψ̇²/s ds dz, so σ_c·M_c is the cell's share of ∫σ·Ȧφ²dV (the eddy
    Joule power) and σ_c·M_c·ψ̇_c its share of the induced-current load.
    Same node order (a + 2b) and cell order as `cell_system`.
    """
    r, z = grid.r, grid.z
    nr, nz = len(r), len(z)
    ii, jj = np.meshgrid(np.arange(nr - 1), np.arange(nz - 1))
    ii, jj = ii.ravel(), jj.ravel()
    dz = z[jj + 1] - z[jj]
    mass = np.array([[1.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 1.0 / 3.0]])
    mz = dz[:, None, None] * mass[None]
    msw = np.pi * _weighted_mass_s(r[ii] ** 2, r[ii + 1] ** 2)
    return np.einsum("cbd,cae->cbade", mz, msw).reshape(-1, 4, 4)
