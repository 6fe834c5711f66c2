"""Settings of the magnetostatic solvers: which backend, its discretisation and Newton's controls."""

from __future__ import annotations

from dataclasses import dataclass, field

from .grid import GridSettings
from .mesh import MeshSettings
from .newton import NewtonSettings

BACKENDS = ("fe", "fd", "femm")


@dataclass(frozen=True)
class SolverSettings:
    """`backend` fe (P2 on a body-fitted mesh, the default), fd (tensor grid) or femm.

    `grid` discretises for fd (and the transient eddy-current solver), `mesh`
    for fe (and femm's mesh size). `tolerance`, when set, is the largest
    estimated relative discretisation error of any probe mean or flux linkage
    (fe): the mesh is refined where the estimate points until it is met.
    """

    backend: str = "fe"
    grid: GridSettings = field(default_factory=GridSettings)
    mesh: MeshSettings = field(default_factory=MeshSettings)
    newton: NewtonSettings = field(default_factory=NewtonSettings)
    tolerance: float | None = None
