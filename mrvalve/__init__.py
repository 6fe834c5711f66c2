"""mrvalve: axisymmetric magnetics, lookup tables and design tools for MR valves.

SI units inside the package; millimetres appear only in config files.

The public API follows the data's one-way flow::

    design = mrvalve.load_design("configs/dual_coil_051.yaml")      # config → Design
    solution = mrvalve.solve_design(design)                           # → FieldSolution
    table = mrvalve.build_table(design, mrvalve.point_solver(design)) # → Table over coil currents
    evaluation = mrvalve.evaluate(design, table)                      # → ΔP(Q), responses, requirements
    case = mrvalve.load_case("configs/system/mr4s4.yaml")           # config → Design and every spec, once

and on to `run_sweep`, `run_optimisation` and `run_reconcile`. Each name loads its
module on first use, so ``import mrvalve`` (and the command line) stays fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .base.exports import lazy_exports
from .base.version import __version__

_WHERE = {  # public name → the module that defines it
    "MrvalveError": "base.errors", "ConfigError": "base.errors", "MrvalveWarning": "base.errors",
    "Design": "design.model", "with_currents": "design.model",
    "Case": "case", "load_case": "case", "case_from_dict": "case",
    "load_design": "design.parser", "design_from_dict": "design.parser",
    "Geometry": "geometry.model",
    "Material": "materials.library", "load_library": "materials.library",
    "FieldSolution": "magnetics.solution",
    "solve_design": "design.solve", "point_solver": "design.solve",
    "Table": "tables.table", "build_table": "tables.build", "current_axes": "tables.grid",
    "load_table": "tables.store", "save_table": "tables.store", "cached_table": "tables.store",
    "EvalSpec": "evaluation.spec", "eval_spec": "evaluation.spec",
    "Evaluation": "evaluation.evaluate", "evaluate": "evaluation.evaluate",
    "evaluation_summary": "evaluation.report",
    "simulate_step": "evaluation.transient", "eddy_current_model": "evaluation.transient",
    "TransientResult": "magnetics.transient", "SwitchOff": "magnetics.transient",
    "run_sweep": "studies.sweep", "load_sweep": "studies.sweepspec",
    "run_optimisation": "studies.optimise",
    "read_measurements": "reconcile.measured", "run_reconcile": "reconcile.fit",
    "Reconciliation": "reconcile.fit",
}

__all__ = [
    "__version__", "Case", "ConfigError", "Design", "EvalSpec", "Evaluation", "FieldSolution", "Geometry", "Material",
    "MrvalveError", "MrvalveWarning", "Reconciliation", "SwitchOff", "Table", "TransientResult", "build_table",
    "cached_table", "case_from_dict", "current_axes", "design_from_dict", "eddy_current_model", "eval_spec",
    "evaluate", "evaluation_summary", "load_case", "load_design", "load_library", "load_sweep", "load_table",
    "point_solver", "read_measurements", "run_optimisation", "run_reconcile", "run_sweep", "save_table",
    "simulate_step",
    "solve_design", "with_currents",
]  # = __version__ and the keys of _WHERE (tests/test_architecture.py checks)
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time the names load lazily
    from .base.errors import ConfigError, MrvalveError, MrvalveWarning
    from .case import Case, case_from_dict, load_case
    from .design.model import Design, with_currents
    from .design.parser import design_from_dict, load_design
    from .design.solve import point_solver, solve_design
    from .evaluation.evaluate import Evaluation, evaluate
    from .evaluation.report import evaluation_summary
    from .evaluation.spec import EvalSpec, eval_spec
    from .evaluation.transient import eddy_current_model, simulate_step
    from .geometry.model import Geometry
    from .magnetics.solution import FieldSolution
    from .magnetics.transient import SwitchOff, TransientResult
    from .materials.library import Material, load_library
    from .reconcile.fit import Reconciliation, run_reconcile
    from .reconcile.measured import read_measurements
    from .studies.optimise import run_optimisation
    from .studies.sweep import run_sweep
    from .studies.sweepspec import load_sweep
    from .tables.build import build_table
    from .tables.grid import current_axes
    from .tables.store import cached_table, load_table, save_table
    from .tables.table import Table
