"""Probe profiles of a P2 solution: the field along a straight line, by point location and quadrature.

The probe is cut at every element edge it crosses and at the ends of its
active segments; each piece gets `GAUSS_POINTS` Gauss–Legendre points, where
B is the element's own P2 field. Where the line runs along an element edge,
each side's element is evaluated and the two are averaged (B's tangential
part jumps there). The mean over the probe, and over each active segment, is
then that quadrature of the piecewise-smooth |H|.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..geometry.model import Probe
from ..materials import Material
from .p2 import P2Mesh, barycentric, field_operators
from .solution import ProbeResult, SegmentResult

GAUSS_POINTS = 2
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
class ProbeSampler:
    """Where a probe samples a mesh, fixed per mesh: points, weights, and per side of the line the sparse
    operators from nodal A (n,) to (B_r, B_z) at the points, with each point's element."""

    probe: Probe
    r: np.ndarray  # (m,) m
    z: np.ndarray  # (m,) m
    weight: np.ndarray  # (m,) m of probe length each point stands for
    sides: tuple[tuple[sp.csr_matrix, sp.csr_matrix, np.ndarray], ...]  # (B_r op, B_z op, element) per side


def probe_sampler(p2: P2Mesh, probe: Probe) -> ProbeSampler:
    """Cut `probe` at the mesh's edges and its active segments' ends; Gauss points on each piece (module doc)."""
    vertical = abs(probe.r1 - probe.r0) < 1e-12
    p0 = np.array([probe.r0, probe.z0])
    p1 = np.array([probe.r1, probe.z1])
    if (vertical and probe.z1 < probe.z0) or (not vertical and probe.r1 < probe.r0):
        p0, p1 = p1, p0  # samples run upward (vertical probes) or outward
    d = p1 - p0
    elements, t_in, t_out = crossings(p2, p0, d)
    cuts = [t_in, t_out, [0.0, 1.0]]
    if vertical:
        cuts.append([(z - p0[1]) / d[1] for seg in probe.active for z in seg])
    breaks = np.unique(np.clip(np.concatenate([np.ravel(c) for c in cuts]), 0.0, 1.0))
    breaks = breaks[np.concatenate([[True], np.diff(breaks) > 1e-12])]
    t0, t1 = breaks[:-1], breaks[1:]
    t = ((0.5 * (t0 + t1))[:, None] + 0.5 * (t1 - t0)[:, None] * _GL_X[None, :]).ravel()
    weight = ((0.5 * (t1 - t0))[:, None] * _GL_W[None, :] * probe.length).ravel()
    xy = p0[None, :] + t[:, None] * d[None, :]
    normal = np.array([-d[1], d[0]]) / np.hypot(*d)
    mid = np.repeat(0.5 * (t0 + t1), GAUSS_POINTS)
    sides = []
    for side in (-1.0, 1.0):
        element = _side_elements(p2, elements, t_in, t_out, mid, p0, side * normal)
        sides.append((*field_operators(p2, element, barycentric(p2, element, xy)), element))
    return ProbeSampler(probe, xy[:, 0], xy[:, 1], weight, tuple(sides))


def probe_result(sampler: ProbeSampler, a: np.ndarray, material_index: np.ndarray,
                 materials: Sequence[Material]) -> ProbeResult:
    """|H| and |B| along the sampler's probe from nodal A (n,); H from each element's own B–H curve,
    each side of the line weighted ½ (they are one element where the line crosses an element's inside)."""
    br = np.zeros(len(sampler.r))
    bz = np.zeros(len(sampler.r))
    h = np.zeros(len(sampler.r))
    for op_r, op_z, element in sampler.sides:
        r_s, z_s = op_r @ a, op_z @ a
        b_s = np.hypot(r_s, z_s)
        mat = material_index[element]
        h_s = np.empty_like(b_s)
        for k in np.unique(mat):
            sel = mat == k
            h_s[sel] = materials[k].h_of_b(b_s[sel])
        br += 0.5 * r_s
        bz += 0.5 * z_s
        h += 0.5 * h_s
    weight, z = sampler.weight, sampler.z
    segments = []
    for z0, z1 in sampler.probe.active:
        sel = (z >= min(z0, z1)) & (z <= max(z0, z1))
        if np.any(sel):
            segments.append(SegmentResult(z0, z1, float(np.sum(weight[sel] * h[sel]) / np.sum(weight[sel]))))
    return ProbeResult(name=sampler.probe.name, r=sampler.r, z=z, weight=weight, h=h, b=np.hypot(br, bz), br=br,
                       bz=bz, mean_h=float(np.sum(weight * h) / np.sum(weight)), segments=tuple(segments))


def _side_elements(p2: P2Mesh, elements, t_in, t_out, t_mid, p0, offset) -> np.ndarray:
    """For each parameter t_mid, the crossed element holding the point just beside the line, toward `offset`."""
    holds = (t_in[None, :] <= t_mid[:, None]) & (t_out[None, :] >= t_mid[:, None])  # (m, k)
    centroid = p2.mesh.vertices[p2.mesh.triangles[elements]].mean(axis=1)
    side = (centroid - p0[None, :]) @ offset  # how far toward `offset` each candidate lies
    return elements[np.argmax(np.where(holds, side[None, :], -np.inf), axis=1)]
