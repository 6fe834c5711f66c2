"""The valve geometry: regions, coils, probes (model.py) and the parametric templates (templates.py).

>>> from mrvalve.design import load_design
>>> geometry = load_design("configs/dual_coil_051.yaml").geometry  # built by its template
>>> [region.name for region in geometry.regions][:4], [probe.name for probe in geometry.probes]
(['core', 'gap', 'pole_lower', 'pole_upper'], ['gap'])
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "Geometry": "model", "Region": "model", "Coil": "model", "Winding": "model", "Probe": "model",
    "CoilHeating": "model",
    "Outline": "outline", "build_outline": "outline",
    "Template": "templates",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "build_outline", "Coil", "CoilHeating", "Geometry", "Outline", "Probe", "Region", "Template", "Winding",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .model import Coil, CoilHeating, Geometry, Probe, Region, Winding
    from .outline import Outline, build_outline
    from .templates import Template
