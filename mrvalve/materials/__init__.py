"""What the valve is made of: magnetic materials and their B-H curves (library, from the bundled
data/materials.yaml or a config's own), and winding wires with their resistance and fill (wires).

>>> from mrvalve.materials import load_library
>>> library = load_library()
>>> library["en3a"].kind, library["aluminium"].kind
('steel', 'nonmagnetic')
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "Material": "library", "load_library": "library", "material_from_spec": "library",
    "Wire": "wires", "wire_from_spec": "wires", "resistance": "wires", "turns_that_fit": "wires",
    "copper_resistivity": "wires",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "copper_resistivity", "load_library", "Material", "material_from_spec", "resistance", "turns_that_fit", "Wire",
    "wire_from_spec",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .library import Material, load_library, material_from_spec
    from .wires import Wire, copper_resistivity, resistance, turns_that_fit, wire_from_spec
