"""Shared fixtures: the shipped designs, their committed lookup tables and evaluations, built once per run.

Paths come from `shipped` (this folder's location), never from the working directory.
"""

from __future__ import annotations

import pytest
import shipped

from mrvalve.design.parser import load_design
from mrvalve.evaluation.evaluate import evaluate
from mrvalve.tables.store import load_table


@pytest.fixture(scope="session")
def dual_design():
    """The thesis' dual-coil valve with the 0.51 mm gap (configs/dual_coil_051.yaml)."""
    return load_design(shipped.DUAL)


@pytest.fixture(scope="session")
def dual_table():
    """Its committed lookup table (results/dual_coil_051)."""
    return load_table(shipped.DUAL_TABLE)


@pytest.fixture(scope="session")
def dual_evaluation(dual_design, dual_table):
    return evaluate(dual_design, dual_table)


@pytest.fixture(scope="session")
def wide_design():
    """The dual-coil valve opened to a 1.21 mm gap (configs/dual_coil_120.yaml)."""
    return load_design(shipped.WIDE)


@pytest.fixture(scope="session")
def wide_table():
    return load_table(shipped.WIDE_TABLE)


@pytest.fixture(scope="session")
def original_design():
    """Grobler's original single-coil valve (configs/original_single_coil.yaml)."""
    return load_design(shipped.ORIGINAL)


@pytest.fixture(scope="session")
def original_table():
    return load_table(shipped.ORIGINAL_TABLE)
