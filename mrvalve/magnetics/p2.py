"""Second-order (P2) Lagrange triangles for axisymmetric magnetostatics in Aφ.

Unknown: the azimuthal vector potential Aφ, quadratic on each straight-sided
triangle (nodes: the three vertices, then the midpoints of edges 01, 12, 20).
The flux density is B_r = −∂A/∂z, B_z = ∂A/∂r + A/r, so a uniform axial
field (A = B₀r/2) is represented exactly, and the volume element is
dV = 2πr·dr·dz. Integrals use the 6-point degree-4 rule of Dunavant
for the coil loads (exact for N·r) and the symmetric 3-point degree-2 rule
for the energy and its derivatives: degree 2k − 2 = 2 keeps P2's order of
convergence (Ciarlet's quadrature condition), and halves the work per
Newton step (the convergence study observes order ≈ 2 for λ and the gap
means with either rule; they agree to 1e-5 on the finest mesh).

`p2_system` precomputes, per quadrature point q of element e, the 2×6 matrix
D_eq with B = D_eq·a_e and the weight c_eq = 2π·r·area·w_q, plus the
element-to-matrix scatter map, once per mesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .mesh import Mesh, edge_numbering

# Dunavant's degree-4 rule (loads): barycentric points and weights (weights sum to 1)
_A, _B = 0.445948490915965, 0.091576213509771
_LOAD_L = np.array([[1 - 2 * _A, _A, _A], [_A, 1 - 2 * _A, _A], [_A, _A, 1 - 2 * _A],
                    [1 - 2 * _B, _B, _B], [_B, 1 - 2 * _B, _B], [_B, _B, 1 - 2 * _B]])
_LOAD_W = np.array([0.223381589678011] * 3 + [0.109951743655322] * 3)
# the interior degree-2 rule (energy): no point on an edge, so none on the axis
_QUAD_L = np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])
_QUAD_W = np.full(3, 1 / 3)


def shape_values(lam: np.ndarray) -> np.ndarray:
    """P2 basis values (..., 6) at barycentric coordinates lam (..., 3)."""
    l0, l1, l2 = lam[..., 0], lam[..., 1], lam[..., 2]
    return np.stack([l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1),
                     4 * l0 * l1, 4 * l1 * l2, 4 * l2 * l0], axis=-1)


def shape_gradients_bary(lam: np.ndarray) -> np.ndarray:
    """∂N_i/∂λ_k (..., 6, 3) at barycentric coordinates lam (..., 3)."""
    l0, l1, l2 = lam[..., 0], lam[..., 1], lam[..., 2]
    z = np.zeros_like(l0)
    rows = [
        [4 * l0 - 1, z, z],
        [z, 4 * l1 - 1, z],
        [z, z, 4 * l2 - 1],
        [4 * l1, 4 * l0, z],
        [z, 4 * l2, 4 * l1],
        [4 * l2, z, 4 * l0],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


@dataclass(frozen=True)
class P2Mesh:
    """A mesh with its P2 numbering: element nodes (nt, 6) into `nodes` (n, 2) (vertices first, then midpoints)."""

    mesh: Mesh
    nodes: np.ndarray  # (n, 2) r, z in m
    elements: np.ndarray  # (nt, 6)

    @property
    def vertex_count(self) -> int:
        return len(self.mesh.vertices)


def p2_numbering(mesh: Mesh) -> P2Mesh:
    """Add a node at the midpoint of every edge of `mesh`."""
    tri = mesh.triangles
    unique, edge = edge_numbering(tri)
    mid = len(mesh.vertices) + edge  # (nt, 3): edges 01, 12, 20
    midpoints = 0.5 * (mesh.vertices[unique[:, 0]] + mesh.vertices[unique[:, 1]])
    return P2Mesh(mesh, np.concatenate([mesh.vertices, midpoints]), np.column_stack([tri, mid]))


def barycentric_gradients(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(∇λ_k as (nt, 3, 2) in 1/m, signed areas (nt,) in m²) of triangles with corner coordinates (nt, 3, 2)."""
    p0, p1, p2 = vertices[:, 0], vertices[:, 1], vertices[:, 2]
    area2 = (p1[:, 0] - p0[:, 0]) * (p2[:, 1] - p0[:, 1]) - (p2[:, 0] - p0[:, 0]) * (p1[:, 1] - p0[:, 1])
    # ∇λ_0 = (z1 − z2, r2 − r1)/2A, cyclic
    grads = np.empty((len(vertices), 3, 2))
    for k, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):
        grads[:, k, 0] = (vertices[:, a, 1] - vertices[:, b, 1]) / area2
        grads[:, k, 1] = (vertices[:, b, 0] - vertices[:, a, 0]) / area2
    return grads, 0.5 * area2


@dataclass(frozen=True)
class P2System:
    """Per-quadrature-point field matrices of a P2 mesh and the sparse scatter of element blocks."""

    p2: P2Mesh
    D: np.ndarray  # (nt, nq, 2, 6): (B_r, B_z) = D·a_e at the energy rule's points, 1/m
    weight: np.ndarray  # (nt, nq): 2π·r·area·w_q, m³ (the volume each point stands for)
    r_quad: np.ndarray  # (nt, nq) radius of each point, m
    free: np.ndarray  # (n_free,) nodes off the axis and the box
    local: np.ndarray  # (n,) free index of each node, −1 on the Dirichlet boundary
    entry_keep: np.ndarray  # (nt·36,) both nodes free
    entry_slot: np.ndarray  # (kept,) position in the CSR data
    pattern: sp.csc_matrix  # structure of the free-node matrix (data = 0)
    element_region: np.ndarray  # (nt,) region index, −1 background

    def load(self, element_density: np.ndarray) -> np.ndarray:
        """Free-node vector ∫N_i·j·2πr dA for a current density j constant per element (A/m², (nt,))."""
        corners = self.p2.mesh.vertices[self.p2.mesh.triangles]
        r = np.einsum("qk,ek->eq", _LOAD_L, corners[..., 0])
        weight = 2.0 * np.pi * r * self.p2.mesh.areas[:, None] * _LOAD_W[None, :]
        cell = np.einsum("eq,qi->ei", weight * element_density[:, None], shape_values(_LOAD_L))
        return self.scatter(cell)

    def scatter(self, element_vectors: np.ndarray) -> np.ndarray:
        """Free-node vector from per-element 6-vectors."""
        full = np.bincount(self.p2.elements.ravel(), weights=element_vectors.ravel(), minlength=len(self.p2.nodes))
        return full[self.free]

    def expand(self, a_free: np.ndarray) -> np.ndarray:
        """Nodal A (n,) with zeros on the Dirichlet boundary."""
        full = np.zeros(len(self.p2.nodes))
        full[self.free] = a_free
        return full


def p2_system(mesh: Mesh, box: tuple[float, float, float]) -> P2System:
    """Build the P2 field matrices of `mesh`; A = 0 on the axis and on the box edges `box` = (r_max, z_min, z_max)."""
    p2 = p2_numbering(mesh)
    corners = mesh.vertices[mesh.triangles]
    grads, area = barycentric_gradients(corners)
    if np.any(area <= 0):
        raise ValueError("the mesh has a triangle of zero or negative area")
    xy_q = np.einsum("qk,ekd->eqd", _QUAD_L, corners)  # (nt, nq, 2)
    r_q = xy_q[..., 0]
    n_q = shape_values(_QUAD_L)  # (nq, 6)
    dn_dl = shape_gradients_bary(_QUAD_L)  # (nq, 6, 3)
    grad_n = np.einsum("qik,ekd->eqid", dn_dl, grads)  # (nt, nq, 6, 2)
    D = np.empty((len(corners), len(_QUAD_W), 2, 6))
    D[:, :, 0, :] = -grad_n[..., 1]
    D[:, :, 1, :] = grad_n[..., 0] + n_q[None, :, :] / r_q[..., None]
    weight = 2.0 * np.pi * r_q * area[:, None] * _QUAD_W[None, :]

    r_max, z_min, z_max = box
    tol = 1e-9 * max(r_max, z_max - z_min)
    x, y = p2.nodes[:, 0], p2.nodes[:, 1]
    fixed = (x <= tol) | (x >= r_max - tol) | (y <= z_min + tol) | (y >= z_max - tol)
    free = np.flatnonzero(~fixed)
    local = np.full(len(p2.nodes), -1, dtype=np.int64)
    local[free] = np.arange(len(free))
    el = local[p2.elements]
    rows = np.repeat(el, 6, axis=1).ravel()
    cols = np.tile(el, (1, 6)).ravel()
    keep = (rows >= 0) & (cols >= 0)
    n_free = len(free)
    key = cols[keep] * n_free + rows[keep]  # column-major: CSC order
    unique, slot = np.unique(key, return_inverse=True)
    pattern = sp.csc_matrix((np.zeros(len(unique)), (unique % n_free, unique // n_free)), shape=(n_free, n_free))
    pattern.sort_indices()
    return P2System(p2, D, weight, r_q, free, local, keep, slot, pattern, mesh.region)


def field_operators(p2: P2Mesh, element: np.ndarray, lam: np.ndarray) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Sparse (m, n) operators from nodal A (n,) to B_r and B_z (T) at m points given by their element (m,)
    and barycentric coordinates (m, 3)."""
    corners = p2.mesh.vertices[p2.mesh.triangles[element]]
    grads, _ = barycentric_gradients(corners)
    r = np.einsum("mk,mk->m", lam, corners[..., 0])
    grad_n = np.einsum("mik,mkd->mid", shape_gradients_bary(lam), grads)  # (m, 6, 2)
    on_axis = r <= 0
    over_r = shape_values(lam) / np.where(on_axis, 1.0, r)[:, None]
    over_r[on_axis] = grad_n[on_axis, :, 0]  # A/r → ∂A/∂r on the axis
    rows = np.repeat(np.arange(len(element)), 6)
    cols = p2.elements[element].ravel()
    shape = (len(element), len(p2.nodes))
    op_r = sp.csr_matrix((-grad_n[..., 1].ravel(), (rows, cols)), shape=shape)
    op_z = sp.csr_matrix(((grad_n[..., 0] + over_r).ravel(), (rows, cols)), shape=shape)
    return op_r, op_z


def barycentric(p2: P2Mesh, element: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Barycentric coordinates (m, 3) of points xy (m, 2) in the given elements (m,)."""
    corners = p2.mesh.vertices[p2.mesh.triangles[element]]
    grads, _ = barycentric_gradients(corners)
    lam = np.einsum("mkd,md->mk", grads, xy - corners[:, 0, :])
    lam[:, 0] = 1.0 - lam[:, 1] - lam[:, 2]
    return lam
