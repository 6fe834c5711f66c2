"""The FEMM-style field map: |B| over the half-section, flux lines, outlines, labels and the gap |H| profile.

Draws either field a backend returns: a tensor-grid `FieldMap` (|B| per
cell) or a P2 `MeshFieldMap` (|B| smoothed to the nodes within each region,
so the jump at a steel/fluid interface stays sharp).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry.polygon import orient

from ..geometry.model import Geometry
from ..magnetics.p2 import _QUAD_L
from ..magnetics.solution import FieldMap, FieldSolution, MeshFieldMap
from .figure import finish_figure, pyplot

FLUX_LINES = 26  # contour levels of ψ spanning its range (the two extremes are not drawn)
# each P2 triangle (vertices 0-2, midpoints 3-5 of edges 01, 12, 20) as four linear ones
_SUB_TRIANGLES = np.array([[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]])
# vertex values from the quadrature values: least-squares linear fit in barycentric coordinates
_QUAD_TO_VERTICES = np.linalg.pinv(_QUAD_L)
_VERTICES_TO_NODES = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [.5, .5, 0], [0, .5, .5], [.5, 0, .5]])


def field_map(geometry: Geometry, solution: FieldSolution, path: str | Path, zoom: bool = True,
              mesh: bool = False) -> Path:
    """|B| colour map over the r–z half-section with flux lines, outlines, labels and the gap profile.

    Flux lines are contours of ψ = r·Aφ (equal flux between neighbours);
    `zoom` crops the map to the valve instead of the whole solution box;
    `mesh` overlays the triangle edges of a mesh solution.
    """
    fm = solution.field
    if fm is None:
        raise ValueError("this solution carries no field map (backend without field output)")
    plt = pyplot()
    fig, (ax, axp) = plt.subplots(1, 2, figsize=(12, 7), gridspec_kw={"width_ratios": [1.25, 1]})
    image = _draw_mesh_field(ax, fm, geometry, mesh) if isinstance(fm, MeshFieldMap) else _draw_grid_field(ax, fm)
    fig.colorbar(image, ax=ax, label="|B| (T)", shrink=0.85)
    _draw_outlines(ax, geometry)
    _frame(ax, geometry, zoom)
    currents = ", ".join(f"{n} {i:.3g} A" for n, i in zip(solution.coil_names, solution.currents, strict=True))
    ax.set_title(f"{geometry.name}: |B| and flux lines ({currents})")
    _gap_profile(axp, solution)
    fig.tight_layout()
    _label_regions(ax, geometry)  # after the layout: the labels sit on the laid-out map
    return finish_figure(plt, fig, (), path, layout=False)


def _gap_profile(axp, solution: FieldSolution) -> None:
    """|H| along each probe with its active segments shaded and their mean dotted."""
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


def _colour_limit(b: np.ndarray, weight: np.ndarray) -> float:
    """Top of the |B| scale: its weighted 99.9 % quantile, so a singular corner does not wash the map out."""
    order = np.argsort(b, axis=None)
    cum = np.cumsum(weight.ravel()[order])
    return max(float(b.ravel()[order][np.searchsorted(cum, 0.999 * cum[-1])]), 1e-6)


def _draw_grid_field(ax, fm: FieldMap):
    """|B| per grid cell and the flux lines of a tensor-grid solution; returns the colour image."""
    r_mm, z_mm = fm.r * 1e3, fm.z * 1e3
    image = ax.pcolormesh(r_mm, z_mm, fm.b, cmap="turbo", shading="flat", vmin=0.0,
                          vmax=max(float(np.percentile(fm.b, 99.9)), 1e-6))
    if np.ptp(fm.psi) > 0:
        ax.contour(r_mm, z_mm, fm.psi, levels=_flux_levels(fm.psi), colors="k", linewidths=0.6)
    return image


def _draw_mesh_field(ax, fm: MeshFieldMap, geometry: Geometry, mesh: bool):
    """Smooth |B| and the flux lines of a P2 mesh solution, optionally its triangles; returns the colour image."""
    r_mm, z_mm = fm.nodes[:, 0] * 1e3, fm.nodes[:, 1] * 1e3
    device = fm.region >= 0  # the scale follows the valve, not the air box around it
    vmax = _colour_limit(fm.b[device], np.repeat(_areas(fm.nodes, fm.triangles[device]), fm.b.shape[1]))
    visible = [poly for _region, poly in geometry.effective_polygons()]
    for k in np.unique(fm.region):  # background (−1) first: the regions are drawn over it, clipped
        nodes, sub, values = _region_node_field(fm, k)
        image = ax.tripcolor(r_mm[nodes], z_mm[nodes], sub, values, shading="gouraud", cmap="turbo",
                             vmin=0.0, vmax=vmax, rasterized=True)
        image.set_in_layout(False)  # tight_layout would turn every triangle into a path
        if k >= 0:  # Agg's gouraud triangles spill a fraction of a pixel: keep each region's colour inside it
            image.set_clip_path(_polygon_path(visible[k]), ax.transData)
    if np.ptp(fm.psi) > 0:
        ax.tricontour(r_mm, z_mm, fm.elements[:, _SUB_TRIANGLES].reshape(-1, 3), fm.psi,
                      levels=_flux_levels(fm.psi), colors="k", linewidths=0.6)
    if mesh:
        ax.triplot(r_mm, z_mm, fm.triangles, color="k", linewidth=0.15, alpha=0.4)
    return image


def _region_node_field(fm: MeshFieldMap, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """|B| at the P2 nodes of region `k`, averaged over that region's elements only.

    Each element's six quadrature values are fitted linearly and evaluated at
    its nodes. Returns the region's node indices, its linear sub-triangles
    (four per element, indexing those nodes) and the node |B| (T).
    """
    sel = fm.region == k
    per_element = np.clip(fm.b[sel] @ (_VERTICES_TO_NODES @ _QUAD_TO_VERTICES).T, 0.0, None)  # (ne, 6)
    nodes, local = np.unique(fm.elements[sel], return_inverse=True)
    local = local.reshape(-1, 6)
    values = np.bincount(local.ravel(), per_element.ravel()) / np.bincount(local.ravel())
    return nodes, local[:, _SUB_TRIANGLES].reshape(-1, 3), values


def _areas(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area of each triangle (m²)."""
    (r0, z0), (r1, z1), (r2, z2) = np.moveaxis(nodes[triangles], 1, 0).transpose(0, 2, 1)
    return 0.5 * np.abs((r1 - r0) * (z2 - z0) - (r2 - r0) * (z1 - z0))


def _polygon_path(poly: shapely.Geometry):
    """A matplotlib path (mm) of a (multi)polygon, holes included (exteriors counter-clockwise, holes clockwise)."""
    from matplotlib.path import Path as MplPath

    rings = [ring for part in getattr(poly, "geoms", [poly]) if part.geom_type == "Polygon"
             for ring in (orient(part).exterior, *orient(part).interiors)]
    return MplPath.make_compound_path(*(MplPath(shapely.get_coordinates(r) * 1e3, closed=True) for r in rings))


def _flux_levels(psi: np.ndarray) -> np.ndarray:
    return np.linspace(psi.min(), psi.max(), FLUX_LINES)[1:-1]


def _draw_outlines(ax, geometry: Geometry) -> None:
    """The exact outline of each visible region part and the probe lines (mm)."""
    for _label, part in _visible_parts(geometry):
        for ring in [part.exterior, *part.interiors]:
            xy = shapely.get_coordinates(ring) * 1e3
            ax.plot(xy[:, 0], xy[:, 1], color="white", linewidth=0.8)
    for p in geometry.probes:
        ax.plot([p.r0 * 1e3, p.r1 * 1e3], [p.z0 * 1e3, p.z1 * 1e3], "m--", linewidth=1.0)


def _visible_parts(geometry: Geometry) -> list[tuple[str, shapely.Polygon]]:
    """(label, polygon) of every non-empty polygon of the regions' visible parts."""
    return [(f"{region.name}\n{region.material}", part)
            for region, poly in geometry.effective_polygons()
            for part in getattr(poly, "geoms", [poly])
            if not part.is_empty and part.geom_type == "Polygon"]


def _frame(ax, geometry: Geometry, zoom: bool) -> None:
    """Axis limits (cropped to the valve when `zoom`), equal aspect and labels."""
    if zoom:
        r_max, z_min, z_max = geometry.device_extent()
        pad = 0.08 * max(r_max, z_max - z_min) * 1e3
        ax.set_xlim(0, r_max * 1e3 + pad)
        ax.set_ylim(z_min * 1e3 - pad, z_max * 1e3 + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("r (mm)")
    ax.set_ylabel("z (mm)")


def _label_regions(ax, geometry: Geometry) -> None:
    """Name and material at each part's representative point, upright or turned along a tall thin part.

    Needs the final layout: a label is kept only where its box lies inside
    its part and the view.
    """
    from matplotlib import patheffects

    renderer = ax.figure.canvas.get_renderer()
    to_data = ax.transData.inverted()
    (r0, r1), (z0, z1) = ax.get_xlim(), ax.get_ylim()
    view = shapely.box(r0, z0, r1, z1)
    halo = [patheffects.withStroke(linewidth=1.5, foreground="white")]
    for label, part in _visible_parts(geometry):
        part_mm = affinity.scale(part, 1e3, 1e3, origin=(0, 0))
        where = part_mm.representative_point()
        for text, rotation in ((label, 0), (label.replace("\n", " · "), 90)):
            t = ax.text(where.x, where.y, text, rotation=rotation, fontsize=6, ha="center", va="center",
                        path_effects=halo, clip_on=True)
            (x0, y0), (x1, y1) = to_data.transform(t.get_window_extent(renderer).get_points())
            box = shapely.box(x0, y0, x1, y1)
            if part_mm.contains(box) and view.contains(box):
                break
            t.remove()
