"""Lookup tables of gap field and coil flux linkage / inductance over a grid of coil currents.

`Table` (table.py) is the type and its interpolation, `build_table` (build.py)
solves a design on its current grid (grid.py: `span_axis`, the one axis rule),
key.py is a table's identity (`table_key`, the one key of every cache that
keeps tables), and store.py reads and writes table folders and keeps the cache.

>>> from mrvalve.tables import load_table
>>> table = load_table("results/dual_coil_051")  # the committed table (paths from the repository root)
>>> table.coil_names, table.shape
(('small', 'large'), (11, 11))
"""

from .build import build_table
from .grid import current_axes
from .store import cached_table, check_table, load_table, save_table
from .table import Table

__all__ = ["Table", "build_table", "cached_table", "check_table", "current_axes", "load_table", "save_table"]
