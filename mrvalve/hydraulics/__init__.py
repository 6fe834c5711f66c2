"""Fluid mechanics of the valve: MR-fluid rheology, the annular-gap pressure drop, and the pressure build-up lags.

>>> from mrvalve.hydraulics.annulus import Annulus, viscous_drop
>>> gap = Annulus(gap=1e-3, mean_radius=0.02, length=0.05)  # m
>>> round(float(viscous_drop(1e-4, gap, 0.1)))  # Pa at 0.1 L/s and 0.1 Pa·s: 12 η L Q / (w g³)
47746
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "Annulus": "annulus", "PressureDrop": "annulus", "pressure_drop": "annulus",
    "YieldStress": "rheology", "Viscosity": "rheology", "carlson_yield_stress": "rheology",
    "first_order_lag": "dynamics", "pressure_build_up": "dynamics",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "Annulus", "carlson_yield_stress", "first_order_lag", "pressure_build_up", "pressure_drop", "PressureDrop",
    "Viscosity", "YieldStress",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .annulus import Annulus, PressureDrop, pressure_drop
    from .dynamics import first_order_lag, pressure_build_up
    from .rheology import Viscosity, YieldStress, carlson_yield_stress
