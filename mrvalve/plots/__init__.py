"""Figures, one module per stage; matplotlib loads on first use (`figure.pyplot`).

>>> from mrvalve.plots.figure import DPI
>>> DPI  # every figure is saved by finish_figure, at one resolution
130
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "finish_figure": "figure", "pyplot": "figure",
    "field_map": "field",
    "evaluation_plots": "evaluation",
    "sweep_plot": "sweep",
    "strut_plots": "system", "ride_plots": "system",
    "reconcile_plots": "reconcile",
    "write_optimisation_figures": "optimise",
    "plot_transient": "transient",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "evaluation_plots", "field_map", "finish_figure", "plot_transient", "pyplot", "reconcile_plots", "ride_plots",
    "strut_plots", "sweep_plot", "write_optimisation_figures",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .evaluation import evaluation_plots
    from .field import field_map
    from .figure import finish_figure, pyplot
    from .optimise import write_optimisation_figures
    from .reconcile import reconcile_plots
    from .sweep import sweep_plot
    from .system import ride_plots, strut_plots
    from .transient import plot_transient
