"""Many designs: one design point as a unit of work, parallel maps, sweeps and the optimiser.

>>> from mrvalve.studies import load_sweep
>>> len(load_sweep("configs/sweeps/dual_coil_gap_turns.yaml").points)  # 3 gaps × 3 small-coil turns
9
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "run_sweep": "sweep", "SweepResult": "sweep",
    "load_sweep": "sweepspec", "SweepSpec": "sweepspec",
    "evaluate_point": "point", "PointResult": "point",
    "parallel_map": "parallel",
    "run_optimisation": "optimise", "OptimisationResult": "optimise",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "evaluate_point", "load_sweep", "OptimisationResult", "parallel_map", "PointResult", "run_optimisation",
    "run_sweep", "SweepResult", "SweepSpec",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .optimise import OptimisationResult, run_optimisation
    from .parallel import parallel_map
    from .point import PointResult, evaluate_point
    from .sweep import SweepResult, run_sweep
    from .sweepspec import SweepSpec, load_sweep
