"""Fixtures of the system tests: the shipped MR4S4 strut config and its valve's committed table."""

from __future__ import annotations

import pytest
import shipped

from mrvalve.design.parser import load_design


@pytest.fixture(scope="session")
def design():
    """configs/system/mr4s4.yaml: the 1.21 mm dual-coil valve, the reconstructed strut, the thesis' quarter car."""
    return load_design(shipped.MR4S4)


@pytest.fixture(scope="session")
def table(wide_table):
    """Its valve's committed lookup table (results/dual_coil_120: the same magnetics)."""
    return wide_table
