"""Files in and out: YAML configs with their line numbers, the one key-path grammar, atomic writes, CSV series."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..exports import lazy_exports

_WHERE = {  # public name → the module of this package that defines it
    "load_design": "config", "design_from_dict": "config",
    "load_yaml": "yamlsource", "parse_yaml": "yamlsource", "Section": "yamlsource", "Source": "yamlsource",
    "get_key": "keypath", "set_key": "keypath", "delete_key": "keypath",
    "atomic_write": "files", "atomic_write_text": "files", "folder_lock": "files",
}
__all__ = [  # = the keys of _WHERE (tests/test_architecture.py checks)
    "atomic_write", "atomic_write_text", "delete_key", "design_from_dict", "folder_lock", "get_key", "load_design",
    "load_yaml", "parse_yaml", "Section", "set_key", "Source",
]
__getattr__, __dir__ = lazy_exports(__name__, _WHERE)

if TYPE_CHECKING:  # for type checkers and IDEs; at run time each name loads on first use
    from .config import design_from_dict, load_design
    from .files import atomic_write, atomic_write_text, folder_lock
    from .keypath import delete_key, get_key, set_key
    from .yamlsource import Section, Source, load_yaml, parse_yaml
