"""FEMM's results: the file ``valve.lua`` writes, read into the `FieldSolution` the built-in solver returns.

The file holds lengths in mm (FEMM's units); the `FieldSolution` holds metres.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ...base.errors import MrvalveError
from ...geometry.model import Geometry, Probe
from ...materials.library import Material
from ..fields import part_saturation
from ..solution import FieldSolution, PartSaturation, ProbeResult, SegmentResult, SolverInfo
from .problem import MM

SENTINEL = "END mrvalve"
RESULTS_HEADER = "mrvalve-femm-results 1"
FEMM_PRECISION = 1e-8  # mi_probdef's solver precision in valve.lua (the smallest FEMM accepts)


@dataclass(frozen=True)
class FemmResults:
    """The results file as read, before it is matched to a geometry (FEMM's units)."""

    names: dict[str, str]  # tag → coil / probe / part name
    solves: dict[str, dict[str, tuple[float, float, float]]]  # solve tag → circuit tag → (I A, V V, λ Wb)
    energy: float  # J
    coenergy: float  # J
    mesh_nodes: int  # 0 where FEMM did not tell
    samples: dict[str, np.ndarray]  # probe/part tag → (n, 7): r, z (mm), weight, B_r, B_z (T), H_r, H_z (A/m)
    mesh_elements: int = 0  # triangles, 0 where FEMM did not tell


def read_results(text: str) -> FemmResults:
    """Read a results file written by ``valve.lua``; it must end with the sentinel line."""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    if not lines or not lines[0].startswith(RESULTS_HEADER):
        raise MrvalveError("the FEMM results file does not start with the mrvalve header; it is not valve.lua's")
    if lines[-1] != SENTINEL:
        raise MrvalveError(
            f"the FEMM results file stops after {len(lines)} lines without its {SENTINEL!r} line: "
            "FEMM stopped part-way (a script or solver error)"
        )
    names: dict[str, str] = {}
    solves: dict[str, dict[str, tuple[float, float, float]]] = {}
    samples: dict[str, list[list[float]]] = {}
    energy = coenergy = math.nan
    mesh, elements = 0, 0
    current = None
    for n, line in enumerate(lines[1:-1], start=2):
        key, _, rest = line.partition(" ")
        try:
            if key == "NAME":
                tag, _, name = rest.partition(" ")
                names[tag] = name
            elif key == "SOLVE":
                current = solves.setdefault(rest, {})
            elif key == "CIRCUIT" and current is not None:
                tag, *vals = rest.split()
                current[tag] = tuple(_floats(vals, 3))
            elif key == "ENERGY":
                energy, coenergy = _floats(rest.split(), 2)
            elif key == "MESH":
                counts = rest.split()
                mesh = int(_floats(counts[:1], 1)[0])
                elements = int(_floats(counts[1:2], 1)[0]) if len(counts) > 1 else 0
            elif key in ("PROBE", "PART"):
                tag, *vals = rest.split()
                samples.setdefault(tag, []).append(_floats(vals, 7))
            else:
                raise ValueError(key)
        except ValueError:
            raise MrvalveError(f"line {n} of the FEMM results file is malformed: {line[:80]!r}") from None
    if "base" not in solves:
        raise MrvalveError("the FEMM results file has no base solution")
    return FemmResults(names, solves, energy, coenergy, mesh,
                       {tag: np.array(rows, dtype=float) for tag, rows in samples.items()}, elements)


def _floats(tokens: list[str], n: int) -> list[float]:
    if len(tokens) != n:
        raise ValueError("field count")
    return [float(t) for t in tokens]


def parse_results(
    text: str, geometry: Geometry, materials: Mapping[str, Material], wall_time: float = 0.0
) -> FieldSolution:
    """The `FieldSolution` of a results file written by the script for `geometry`.

    Probes and saturation come from FEMM's field at the sample points (H from
    FEMM's own B–H curves); the incremental inductance from central
    differences of the stepped solves. `SolverInfo.iterations` counts FEMM
    solves, `unknowns` FEMM's mesh nodes (0 where the build does not tell),
    and `residual` is FEMM's solver precision; `wall_time` (s) is the run's.
    """
    res = read_results(text)
    coils = [c.name for c in geometry.coils]
    for k, name in enumerate(coils):
        if res.names.get(f"c{k + 1}") != name:
            raise MrvalveError(f"the FEMM results do not belong to this valve (no coil {name!r} in them)")
    base = res.solves["base"]
    tags = [f"c{k + 1}" for k in range(len(coils))]
    currents = np.array([_circuit(base, t)[0] for t in tags])
    flux = np.array([_circuit(base, t)[2] for t in tags])
    return FieldSolution(
        coil_names=tuple(coils),
        currents=currents,
        flux_linkage=flux,
        inductance_incremental=_inductance(res, tags),
        energy=res.energy,
        coenergy=res.coenergy,
        probes=tuple(_probe(res, f"p{k + 1}", p) for k, p in enumerate(geometry.probes)),
        saturation=_saturation(res, geometry, materials),
        solver=SolverInfo(
            backend="femm",
            grid_shape=(0, 0),
            unknowns=res.mesh_nodes,
            iterations=len(res.solves),
            residual=FEMM_PRECISION,
            wall_time=wall_time,
            converged=True,
            elements=res.mesh_elements,
        ),
        field=None,
    )


def _circuit(solve: dict, tag: str) -> tuple[float, float, float]:
    if tag not in solve or not all(math.isfinite(v) for v in solve[tag]):
        raise MrvalveError(f"the FEMM results lack the current or flux linkage of circuit {tag}")
    return solve[tag]


def _inductance(res: FemmResults, tags: list[str]) -> np.ndarray:
    """∂λ_j/∂I_k by central differences of the stepped solves."""
    n = len(tags)
    out = np.empty((n, n))
    for k, tag in enumerate(tags):
        up, down = res.solves.get(f"{tag}+"), res.solves.get(f"{tag}-")
        if up is None or down is None:
            raise MrvalveError(f"the FEMM results lack the stepped solves of circuit {tag}")
        d_i = _circuit(up, tag)[0] - _circuit(down, tag)[0]
        for j, other in enumerate(tags):
            out[j, k] = (_circuit(up, other)[2] - _circuit(down, other)[2]) / d_i
    return out


def _samples(res: FemmResults, tag: str, what: str) -> np.ndarray:
    rows = res.samples.get(tag)
    if rows is None or not len(rows):
        raise MrvalveError(f"the FEMM results have no samples of {what}")
    bad = ~np.all(np.isfinite(rows), axis=1)
    if np.any(bad):
        r, z = rows[np.argmax(bad), :2]
        raise MrvalveError(f"{what}: FEMM has no field at ({r:g}, {z:g}) mm, outside its mesh")
    return rows


def _probe(res: FemmResults, tag: str, probe: Probe) -> ProbeResult:
    rows = _samples(res, tag, f"probe {probe.name!r}")
    r, z, weight = rows[:, 0] * MM, rows[:, 1] * MM, rows[:, 2] * MM
    br, bz = rows[:, 3], rows[:, 4]
    h = np.hypot(rows[:, 5], rows[:, 6])
    segments = []
    for z0, z1 in probe.active:
        sel = (z >= z0) & (z <= z1)
        if np.any(sel):
            segments.append(SegmentResult(z0, z1, float(np.sum(weight[sel] * h[sel]) / np.sum(weight[sel]))))
    return ProbeResult(
        name=probe.name, r=r, z=z, weight=weight, h=h, b=np.hypot(br, bz), br=br, bz=bz,
        mean_h=float(np.sum(weight * h) / np.sum(weight)), segments=tuple(segments),
    )


def _saturation(
    res: FemmResults, geometry: Geometry, materials: Mapping[str, Material]
) -> tuple[PartSaturation, ...]:
    out = []
    for k, reg in enumerate(geometry.regions):
        tag = f"s{k + 1}"
        if tag not in res.names:
            continue
        rows = _samples(res, tag, f"steel part {reg.name!r}")
        b2 = rows[:, 3] ** 2 + rows[:, 4] ** 2
        out.append(part_saturation(reg.name, materials[reg.material], b2, rows[:, 2] * MM**3))
    return tuple(out)

