"""Probe profiles of a P2 solution: the field along a straight line, by point location and quadrature.

The means are exact quadratures of the solver's field: the probe is cut at
every element edge it crosses and at the ends of its active segments, and
each piece gets `GAUSS_POINTS` Gauss–Legendre points, where B is the
element's own P2 field. Where the line runs along an element edge, each
side's element is evaluated and the two are averaged (B's tangential part
jumps there). The profile (the samples a table keeps and the hydraulics
integrate) is the same field at the midpoints of about `PROFILE_POINTS`
steps, cosine-spaced between the probe's and the active segments' ends (short
where the field crowds at the pole edges), so its size does not follow the
mesh; its own midpoint-rule mean agrees with the exact one to about 1e-4.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..geometry.model import Probe
from ..materials.library import Material
from .p2 import P2Mesh, barycentric, field_operators
from .solution import ProbeResult, SegmentResult

GAUSS_POINTS = 2
PROFILE_POINTS = 200
_GL_X, _GL_W = np.polynomial.legendre.leggauss(GAUSS_POINTS)


def crossings(p2: P2Mesh, p0: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Elements the segment p0 + t·d (0 ≤ t ≤ 1) runs through, with their (t_in, t_out)."""
    v = p2.mesh.vertices[p2.mesh.triangles]  # (nt, 3, 2), counter-clockwise
    lo = np.zeros(len(v))
    hi = np.ones(len(v))
    scale = float(np.hypot(*d))
    for k in range(3):
        a, b = v[:, k], v[:, (k + 1) % 3]
        e = b - a
        alpha = e[:, 0] * (p0[1] - a[:, 1]) - e[:, 1] * (p0[0] - a[:, 0])  # inside: α + t·β ≥ 0
        beta = e[:, 0] * d[1] - e[:, 1] * d[0]
        tol = 1e-10 * scale * np.hypot(e[:, 0], e[:, 1])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -alpha / beta
        lo = np.where(beta > tol, np.maximum(lo, t), lo)
        hi = np.where(beta < -tol, np.minimum(hi, t), hi)
        parallel_out = (np.abs(beta) <= tol) & (alpha < -tol)
        hi = np.where(parallel_out, -1.0, hi)
    hit = np.flatnonzero(hi - lo > 1e-12)
    return hit, lo[hit], hi[hit]


@dataclass(frozen=True)
class Points:
    """Points along a probe (m), the probe length each stands for (m), and per side of the line the sparse
    operators from nodal A (n,) to (B_r, B_z) there with each point's element."""

    r: np.ndarray
    z: np.ndarray
    weight: np.ndarray
    sides: tuple[tuple[sp.csr_matrix, sp.csr_matrix, np.ndarray], ...]

    def field(self, a: np.ndarray, material_index: np.ndarray, materials: Sequence[Material]
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(B_r, B_z in T, |H| in A/m) at the points from nodal A; H from each side's own B–H curve, sides ½ each."""
        br, bz, h = np.zeros(len(self.r)), np.zeros(len(self.r)), np.zeros(len(self.r))
        for op_r, op_z, element in self.sides:
            r_s, z_s = op_r @ a, op_z @ a
            b_s = np.hypot(r_s, z_s)
            mat = material_index[element]
            h_s = np.empty_like(b_s)
            for k in np.unique(mat):
                sel = mat == k
                h_s[sel] = materials[k].h_of_b(b_s[sel])
            br, bz, h = br + 0.5 * r_s, bz + 0.5 * z_s, h + 0.5 * h_s
        return br, bz, h


@dataclass(frozen=True)
class ProbeSampler:
    """Where a probe samples a mesh, fixed per mesh: the exact quadrature and the profile (module doc)."""

    probe: Probe
    exact: Points
    profile: Points


def probe_sampler(p2: P2Mesh, probe: Probe) -> ProbeSampler:
    """The sampler of `probe` on the P2 mesh (module doc)."""
    vertical = abs(probe.r1 - probe.r0) < 1e-12
    p0 = np.array([probe.r0, probe.z0])
    p1 = np.array([probe.r1, probe.z1])
    if (vertical and probe.z1 < probe.z0) or (not vertical and probe.r1 < probe.r0):
        p0, p1 = p1, p0  # samples run upward (vertical probes) or outward
    d = p1 - p0
    crossed = crossings(p2, p0, d)
    ends = [0.0, 1.0] + ([(z - p0[1]) / d[1] for seg in probe.active for z in seg] if vertical else [])
    breaks = _unique(np.concatenate([crossed[1], crossed[2], ends]))
    t0, t1 = breaks[:-1], breaks[1:]
    t = ((0.5 * (t0 + t1))[:, None] + 0.5 * (t1 - t0)[:, None] * _GL_X[None, :]).ravel()
    weight = ((0.5 * (t1 - t0))[:, None] * _GL_W[None, :]).ravel()
    exact = _points(p2, crossed, p0, d, t, np.repeat(0.5 * (t0 + t1), GAUSS_POINTS), weight * probe.length)
    spans = _unique(np.asarray(ends))
    edges = _unique(np.concatenate([_clustered(a, b, max(2, int(np.ceil((b - a) * PROFILE_POINTS))))
                                    for a, b in zip(spans[:-1], spans[1:], strict=True)]))
    mid = 0.5 * (edges[:-1] + edges[1:])
    profile = _points(p2, crossed, p0, d, mid, mid, np.diff(edges) * probe.length)
    return ProbeSampler(probe, exact, profile)


def _clustered(a: float, b: float, n: int) -> np.ndarray:
    """n steps from a to b, cosine-spaced: short at both ends, where the field crowds at pole edges."""
    return a + (b - a) * 0.5 * (1.0 - np.cos(np.pi * np.arange(n + 1) / n))


def _unique(t: np.ndarray) -> np.ndarray:
    t = np.unique(np.clip(t, 0.0, 1.0))
    return t[np.concatenate([[True], np.diff(t) > 1e-12])]


def _points(p2: P2Mesh, crossed, p0: np.ndarray, d: np.ndarray, t: np.ndarray, t_locate: np.ndarray,
            weight: np.ndarray) -> Points:
    """`Points` at parameters t of the line p0 + t·d, each located in the elements that hold t_locate."""
    xy = p0[None, :] + t[:, None] * d[None, :]
    normal = np.array([-d[1], d[0]]) / np.hypot(*d)
    sides = []
    for side in (-1.0, 1.0):
        element = _side_elements(p2, *crossed, t_locate, p0, side * normal)
        sides.append((*field_operators(p2, element, barycentric(p2, element, xy)), element))
    return Points(xy[:, 0], xy[:, 1], weight, tuple(sides))


def probe_result(sampler: ProbeSampler, a: np.ndarray, material_index: np.ndarray,
                 materials: Sequence[Material]) -> ProbeResult:
    """|H| and |B| along the sampler's probe from nodal A (n,): exact means, the profile's samples."""
    ex = sampler.exact
    h_exact = ex.field(a, material_index, materials)[2]
    segments = []
    for z0, z1 in sampler.probe.active:
        sel = (ex.z >= min(z0, z1)) & (ex.z <= max(z0, z1))
        if np.any(sel):
            segments.append(SegmentResult(z0, z1, float(np.sum(ex.weight[sel] * h_exact[sel])
                                                        / np.sum(ex.weight[sel]))))
    pr = sampler.profile
    br, bz, h = pr.field(a, material_index, materials)
    return ProbeResult(name=sampler.probe.name, r=pr.r, z=pr.z, weight=pr.weight, h=h, b=np.hypot(br, bz), br=br,
                       bz=bz, mean_h=float(np.sum(ex.weight * h_exact) / np.sum(ex.weight)),
                       segments=tuple(segments))


def _side_elements(p2: P2Mesh, elements, t_in, t_out, t_mid, p0, offset) -> np.ndarray:
    """For each parameter t_mid, the crossed element holding the point just beside the line, toward `offset`."""
    holds = (t_in[None, :] <= t_mid[:, None]) & (t_out[None, :] >= t_mid[:, None])  # (m, k)
    centroid = p2.mesh.vertices[p2.mesh.triangles[elements]].mean(axis=1)
    side = (centroid - p0[None, :]) @ offset  # how far toward `offset` each candidate lies
    return elements[np.argmax(np.where(holds, side[None, :], -np.inf), axis=1)]
