"""mrvalve: axisymmetric magnetics, lookup tables and design tools for MR valves.

SI units inside the package; millimetres appear only in config files.
"""

__version__ = "0.1.0"
