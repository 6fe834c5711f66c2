"""The valve as designed: the `Design` every later stage takes (model), its parser from a YAML config with
file:line errors (parser, with the region shapes of explicit geometry in shapes), and `solve_design`, the
field solution of one design on the backend its config names (solve).

The flow is config → `load_design` → `Design` → `solve_design` → `FieldSolution`; lookup tables
(`mrvalve.tables`) solve a design over a grid of coil currents.

>>> from mrvalve.design import load_design
>>> design = load_design("configs/dual_coil_051.yaml")  # paths from the repository root
>>> [coil.name for coil in design.geometry.coils], round(design.geometry.coils[0].resistance, 2)
(['small', 'large'], 20.27)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "Design": "model", "config_hash": "model", "magnetics_hash": "model", "with_currents": "model",
    "load_design": "parser", "design_from_dict": "parser",
    "solve_design": "solve", "point_solver": "solve",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "config_hash", "Design", "design_from_dict", "load_design", "magnetics_hash", "point_solver", "solve_design",
    "with_currents",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .model import Design, config_hash, magnetics_hash, with_currents
    from .parser import design_from_dict, load_design
    from .solve import point_solver, solve_design
