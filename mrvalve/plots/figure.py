"""The one place matplotlib is loaded (headless, on first use) and figures are finished and saved."""

from __future__ import annotations

from pathlib import Path


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend, imported on first use."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


DPI = 130  # of every figure the package saves


def finish_figure(plt, fig, axes, path: str | Path, *, layout: bool = True) -> Path:
    """Grid and legend on every axis in `axes` (none: the figure is decorated already), the tight layout
    (unless `layout` is False: the caller laid it out), then save at DPI and close. The one save of a figure."""
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    if layout:
        fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
