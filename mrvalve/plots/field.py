"""The FEMM-style field map: |B| over the half-section, flux lines, outlines and the gap |H| profile."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely

from ..geometry.model import Geometry
from ..magnetics.solution import FieldSolution
from .figure import pyplot


def field_map(geometry: Geometry, solution: FieldSolution, path: str | Path, zoom: bool = True) -> Path:
    """|B| colour map over the r–z half-section with flux lines, outlines and the gap profile.

    Flux lines are contours of ψ = r·Aφ (equal flux between neighbours);
    `zoom` crops the map to the valve instead of the whole solution box.
    """
    if solution.field is None:
        raise ValueError("this solution carries no field map (backend without grid output)")
    plt = pyplot()
    fm = solution.field
    fig, (ax, axp) = plt.subplots(1, 2, figsize=(12, 7), gridspec_kw={"width_ratios": [1.25, 1]})
    r_mm, z_mm = fm.r * 1e3, fm.z * 1e3
    mesh = ax.pcolormesh(r_mm, z_mm, fm.b, cmap="turbo", shading="flat", vmin=0.0,
                         vmax=max(float(np.percentile(fm.b, 99.9)), 1e-6))
    fig.colorbar(mesh, ax=ax, label="|B| (T)", shrink=0.85)
    levels = np.linspace(fm.psi.min(), fm.psi.max(), 26)[1:-1]
    if np.ptp(fm.psi) > 0:
        ax.contour(r_mm, z_mm, fm.psi, levels=levels, colors="k", linewidths=0.6)
    for _region, poly in geometry.effective_polygons():
        for part in getattr(poly, "geoms", [poly]):
            if part.is_empty or part.geom_type != "Polygon":
                continue
            xy = shapely.get_coordinates(part.exterior) * 1e3
            ax.plot(xy[:, 0], xy[:, 1], color="white", linewidth=0.8)
    for p in geometry.probes:
        ax.plot([p.r0 * 1e3, p.r1 * 1e3], [p.z0 * 1e3, p.z1 * 1e3], "m--", linewidth=1.0)
    if zoom:
        r_max, z_min, z_max = geometry.device_extent()
        pad = 0.08 * max(r_max, z_max - z_min) * 1e3
        ax.set_xlim(0, r_max * 1e3 + pad)
        ax.set_ylim(z_min * 1e3 - pad, z_max * 1e3 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("r (mm)")
    ax.set_ylabel("z (mm)")
    currents = ", ".join(f"{n} {i:.3g} A" for n, i in zip(solution.coil_names, solution.currents, strict=True))
    ax.set_title(f"{geometry.name}: |B| and flux lines ({currents})")

    for p in solution.probes:
        axp.plot(p.h / 1e3, p.z * 1e3, label=f"{p.name}: mean {p.mean_h / 1e3:.1f} kA/m")
        for s in p.segments:
            axp.axhspan(s.z0 * 1e3, s.z1 * 1e3, color="tab:orange", alpha=0.15)
            axp.plot([s.mean_h / 1e3] * 2, [s.z0 * 1e3, s.z1 * 1e3], "k:", linewidth=1)
    axp.set_xlabel("|H| along probe (kA/m)")
    axp.set_ylabel("z (mm)")
    axp.set_title("gap field (shaded: active segments, dotted: their mean)")
    axp.grid(alpha=0.3)
    axp.legend(loc="best", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
