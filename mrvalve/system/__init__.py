"""The suspension system around the valve: the MR4S4 strut (two valves, two accumulators) and the quarter car.

Layer 8: it uses the evaluator's valve model (lookup table → τy(H(z)) → rheology)
and is used by the studies (sweeps, optimiser) for ride figures.

>>> from mrvalve.case import load_case
>>> case = load_case("configs/system/mr4s4.yaml")  # the thesis' strut on its quarter car
>>> case.system.vehicle.sprung_mass  # kg
497.0
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "Strut": "strut", "StrutLaw": "strut", "strut_characterisation": "strut", "StrutCharacterisation": "strut",
    "ride": "quarter_car", "Ride": "quarter_car", "RideFigures": "quarter_car", "ride_with_error": "quarter_car",
    "ride_case": "quarter_car",
    "system_spec": "spec", "SystemSpec": "spec", "VehicleSpec": "spec", "StrutSpec": "spec",
    "ride_spec": "ridespec", "RideSpec": "ridespec",
    "Road": "roads", "named_road": "roads", "iso8608_road": "roads", "road_from_csv": "roads",
    "weighted_rms": "comfort",
    "Skyhook": "control",
    "StopSpec": "stops",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "iso8608_road", "named_road", "ride", "Ride", "ride_case", "ride_spec", "ride_with_error", "RideFigures",
    "RideSpec", "Road", "road_from_csv", "Skyhook", "StopSpec", "Strut", "strut_characterisation",
    "StrutCharacterisation", "StrutLaw", "StrutSpec", "system_spec", "SystemSpec", "VehicleSpec", "weighted_rms",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .comfort import weighted_rms
    from .control import Skyhook
    from .quarter_car import Ride, RideFigures, ride, ride_case, ride_with_error
    from .ridespec import RideSpec, ride_spec
    from .roads import Road, iso8608_road, named_road, road_from_csv
    from .spec import StrutSpec, SystemSpec, VehicleSpec, system_spec
    from .stops import StopSpec
    from .strut import Strut, StrutCharacterisation, StrutLaw, strut_characterisation
