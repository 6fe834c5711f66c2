"""Unit factors: multiply a value in the named unit to get SI, divide to display it.

mrvalve computes in SI throughout; these are the only conversions, used at the
config boundary (mm) and in reports (bar, L/s, kA/m, ms).
"""

MM = 1e-3  # m per mm
MM2 = 1e-6  # m² per mm²
MS = 1e-3  # s per ms
BAR = 1e5  # Pa per bar
LPS = 1e-3  # m³/s per L/s
KAPM = 1e3  # A/m per kA/m
MU0 = 1.25663706127e-6
"""Vacuum permeability (H/m): CODATA 2022, the value of scipy.constants.mu_0 (written out so that
importing mrvalve does not import scipy.constants); not the pre-2019 defined 4e-7·π (5e-10 apart)."""
