"""The foundations every layer stands on: SI unit factors (units), the error and warning types (errors),
the version, one-thread BLAS sections (threads), rise-time levels (risetime), monotone Hermite curves
(hermite) and lazy public names (exports). Nothing here imports another mrvalve package.

>>> from mrvalve.base import MM, BAR
>>> round(3.5 * MM, 6), 40 * BAR  # a 3.5 mm gap in m, 40 bar in Pa
(0.0035, 4000000.0)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "MM": "units", "MS": "units", "BAR": "units", "LPS": "units", "KAPM": "units", "MU0": "units",
    "MrvalveError": "errors", "ConfigError": "errors", "MrvalveWarning": "errors",
    "__version__": "version", "one_thread": "threads", "first_crossing": "risetime",
    "HermiteCurve": "hermite", "pchip_slopes": "hermite", "lazy_exports": "exports",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "__version__", "BAR", "ConfigError", "first_crossing", "HermiteCurve", "KAPM", "lazy_exports", "LPS", "MM",
    "MrvalveError", "MrvalveWarning", "MS", "MU0", "one_thread", "pchip_slopes",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .errors import ConfigError, MrvalveError, MrvalveWarning
    from .hermite import HermiteCurve, pchip_slopes
    from .risetime import first_crossing
    from .threads import one_thread
    from .units import BAR, KAPM, LPS, MM, MS, MU0
    from .version import __version__
