"""Key paths into a config: ``geometry.gap``, ``coils[1].wire.diameter_mm``. The one grammar.

A path is names joined by dots, each optionally followed by list indices in
brackets. Sweeps, the optimiser, reconciliation and the config's own error
messages all read and write config values through these functions.
"""

from __future__ import annotations

import copy
import re
from typing import Any

from ..base.errors import MrvalveError

PATTERN = re.compile(r"[A-Za-z_]\w*(?:\[\d+\])*(?:\.[A-Za-z_]\w*(?:\[\d+\])*)*")
_PART = re.compile(r"[^.\[\]]+|\[\d+\]")


def is_key_path(path: str) -> bool:
    """Whether `path` is well formed (``a.b[2].c``), whatever the config holds.

    >>> is_key_path("coils[0].turns"), is_key_path("coils.[0]")
    (True, False)
    """
    return PATTERN.fullmatch(path) is not None


def parts(path: str) -> list[str]:
    """``a.b[2].c`` → ["a", "b", "[2]", "c"].

    >>> parts("coils[1].wire.awg")
    ['coils', '[1]', 'wire', 'awg']
    """
    return _PART.findall(path)


def joined(parts_: list[str]) -> str:
    """The inverse of `parts`.

    >>> joined(["coils", "[1]", "turns"])
    'coils[1].turns'
    """
    return "".join(p if p.startswith("[") else f".{p}" for p in parts_).lstrip(".")


def child(path: str, key: str | int) -> str:
    """The path of `key` (a name, or an int list index) below `path` ("" for the top)."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


def get_key(raw: dict, path: str) -> Any:
    """The value at key path `path` of config `raw`, or None where it is not written."""
    node: Any = raw
    for part in parts(path):
        if part.startswith("[") and isinstance(node, list) and int(part[1:-1]) < len(node):
            node = node[int(part[1:-1])]
        elif not part.startswith("[") and isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return None
    return node


def set_key(raw: dict, path: str, value: Any) -> dict:
    """Copy of config `raw` with the value at key path `path` replaced (missing mappings are added)."""
    out = copy.deepcopy(raw)
    keys = parts(path)
    if not keys:
        raise MrvalveError(f"empty key path {path!r}")
    node: Any = out
    for part in keys[:-1]:
        try:
            node = node[int(part[1:-1])] if part.startswith("[") else node.setdefault(part, {})
        except (IndexError, TypeError, AttributeError):
            raise MrvalveError(f"key path {path!r}: {part!r} does not exist in the config") from None
    last = keys[-1]
    try:
        if last.startswith("["):
            node[int(last[1:-1])] = value
        else:
            node[last] = value
    except (IndexError, TypeError):
        raise MrvalveError(f"key path {path!r}: {last!r} does not exist in the config") from None
    return out


def delete_key(raw: dict, path: str) -> None:
    """Remove the key at `path` from `raw` in place; nothing happens where it is not written."""
    node: Any = raw
    *parents, last = parts(path)
    for part in parents:
        try:
            node = node[int(part[1:-1])] if part.startswith("[") else node[part]
        except (KeyError, IndexError, TypeError):
            return
    if isinstance(node, dict):
        node.pop(last, None)
