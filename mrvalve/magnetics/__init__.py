"""Field solutions of the valve: the built-in finite-difference (reluctance-network) solver, the FEMM
backend, the transient eddy-current solver, and the report of a solution. Imports only maths, geometry and
materials.

>>> from mrvalve.magnetics import SolverSettings
>>> SolverSettings().backend  # the built-in P2 finite elements
'fe'
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "FieldSolution": "solution", "ProbeResult": "solution", "SolverInfo": "solution",
    "SolverSettings": "settings",
    "summary_text": "report",
    "TransientResult": "transient", "SwitchOff": "transient", "transient_model": "transient",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "FieldSolution", "ProbeResult", "SolverInfo", "SolverSettings", "summary_text", "SwitchOff", "transient_model",
    "TransientResult",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .report import summary_text
    from .settings import SolverSettings
    from .solution import FieldSolution, ProbeResult, SolverInfo
    from .transient import SwitchOff, TransientResult, transient_model
