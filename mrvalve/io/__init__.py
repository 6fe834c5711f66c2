"""Files in and out, below every physical layer: YAML with line numbers (yamlsource), the one key-path
grammar (keypath), the one atomic write and keyed disk store (store), the one CSV table reader and writer
(csvtable), folder locks and output paths (files, outputs).

>>> from mrvalve.io import get_key, set_key
>>> config = {"coils": [{"name": "small", "turns": 200}]}
>>> get_key(set_key(config, "coils[0].turns", 150), "coils[0].turns"), get_key(config, "coils[0].turns")
(150, 200)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..base.exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "load_yaml": "yamlsource", "parse_yaml": "yamlsource", "Section": "yamlsource", "Source": "yamlsource",
    "get_key": "keypath", "set_key": "keypath", "delete_key": "keypath",
    "folder_lock": "files",
    "atomic_write": "store", "atomic_write_text": "store", "KeyedStore": "store",
    "read_csv_table": "csvtable", "CsvError": "csvtable",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "atomic_write", "atomic_write_text", "CsvError", "delete_key", "folder_lock", "get_key",
    "KeyedStore", "load_yaml", "parse_yaml", "read_csv_table", "Section", "set_key", "Source",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .csvtable import CsvError, read_csv_table
    from .files import folder_lock
    from .keypath import delete_key, get_key, set_key
    from .store import KeyedStore, atomic_write, atomic_write_text
    from .yamlsource import Section, Source, load_yaml, parse_yaml
