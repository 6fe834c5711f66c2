"""YAML loading that remembers where each key was written, for error messages.

`Section` wraps a mapping or list of the parsed file together with its key
path, so validation code can say ``valve.yaml:12: coils[0].turns: must be > 0``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..base.errors import ConfigError
from .keypath import child

_MISSING = object()
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when installed: same result, faster


def _to_python(node: yaml.Node, path: str, marks: dict[str, int],
               scalars: yaml.constructor.SafeConstructor) -> Any:
    """Turn a composed YAML node into plain Python, recording line numbers (scalars as `yaml.safe_load` reads them)."""
    marks.setdefault(path, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Any] = {}
        for key_node, value_node in node.value:
            key = scalars.construct_object(key_node, deep=True)
            sub = child(path, str(key))
            marks[sub] = key_node.start_mark.line + 1
            if str(key) in out:
                raise ConfigError(sub, "key given twice; keep only one of them")
            out[str(key)] = _to_python(value_node, sub, marks, scalars)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_to_python(item, child(path, i), marks, scalars) for i, item in enumerate(node.value)]
    return scalars.construct_object(node, deep=True)


def load_yaml(path: str | Path) -> Section:
    """Parse a YAML file into a root `Section`; syntax errors name the line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError("(file)", f"cannot read config: {exc.strerror}", str(path)) from None
    except UnicodeDecodeError as exc:
        raise ConfigError("(file)", f"cannot read config: not UTF-8 text (byte {exc.start})", str(path)) from None
    return parse_yaml(text, str(path))


def _compose(text: str) -> yaml.Node | None:
    """The YAML node tree of `text`: libyaml's parser when installed; on a syntax error, PyYAML's own
    parser again, so the message is the same on every machine."""
    try:
        return yaml.compose(text, Loader=SAFE_LOADER)
    except yaml.YAMLError:
        return yaml.compose(text, Loader=yaml.SafeLoader)


def parse_yaml(text: str, filename: str = "<config>") -> Section:
    """Parse YAML text into a root `Section` (see `load_yaml`)."""
    try:
        node = _compose(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{filename}:{mark.line + 1}" if mark else filename
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError("(syntax)", f"invalid YAML: {problem}", where) from None
    marks: dict[str, int] = {}
    try:
        data = {} if node is None else _to_python(node, "", marks, yaml.constructor.SafeConstructor())
    except ConfigError as exc:  # a duplicate key: _to_python knows the line, not the file
        raise ConfigError(exc.key, exc.message, f"{filename}:{marks[exc.key]}") from None
    return Section(data=data, path="", source=Source(filename, marks))


@dataclass(frozen=True)
class Source:
    filename: str
    marks: dict[str, int] = field(default_factory=dict)

    def where(self, path: str) -> str:
        """``file:line`` of `path`, or of its nearest ancestor written in the file."""
        while path not in self.marks and path:
            path = _parent(path)
        line = self.marks.get(path)
        return f"{self.filename}:{line}" if line else self.filename


def _parent(path: str) -> str:
    """The key path one level up (``a.b[2]`` → ``a.b`` → ``a`` → ``""``)."""
    parent = re.sub(r"(\.[^.\[]*|\[\d+\])$", "", path)
    return "" if parent == path else parent


@dataclass(frozen=True)
class Section:
    """A mapping or list from a config file, with its key path for errors."""

    data: Any
    path: str
    source: Source

    # -- navigation ------------------------------------------------------
    def error(self, message: str, key: str | int | None = None) -> ConfigError:
        """A `ConfigError` at this section (or at its child `key`)."""
        path = self.path if key is None else child(self.path, key)
        return ConfigError(path or "(top level)", message, self.source.where(path))

    def has(self, key: str) -> bool:
        return isinstance(self.data, dict) and key in self.data

    def key_names(self) -> list[str]:
        return list(self.data) if isinstance(self.data, dict) else []

    def child(self, key: str | int) -> Section:
        """The sub-section at `key`; a clear error when absent."""
        if isinstance(key, int):
            return Section(self.data[key], child(self.path, key), self.source)
        if not isinstance(self.data, dict) or key not in self.data:
            raise self.error("is required but missing", key)
        return Section(self.data[key], child(self.path, key), self.source)

    def mapping(self, key: str, default: Any = _MISSING) -> Section:
        """Child that must be a mapping."""
        if default is not _MISSING and not self.has(key):
            return Section(default, child(self.path, key), self.source)
        sub = self.child(key)
        if not isinstance(sub.data, dict):
            raise sub.error(f"must be a mapping, got {type(sub.data).__name__}")
        return sub

    def items(self, key: str, default: Any = _MISSING) -> list[Section]:
        """Child that must be a list; returns one `Section` per element."""
        if default is not _MISSING and not self.has(key):
            return []
        sub = self.child(key)
        if not isinstance(sub.data, list):
            raise sub.error(f"must be a list, got {type(sub.data).__name__}")
        return [sub.child(i) for i in range(len(sub.data))]

    def __iter__(self) -> Iterator[Section]:
        if isinstance(self.data, list):
            return (self.child(i) for i in range(len(self.data)))
        raise self.error("must be a list")

    # -- typed values ----------------------------------------------------
    def number(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        unit: str = "",
    ) -> float:
        """A real number, optionally required to be > 0 or >= 0."""
        if default is not _MISSING and not self.has(key):
            return default
        value = _as_number(self.child(key).data)
        if value is None:
            raise self.error(f"must be a number{_unit(unit)}, got {self.child(key).data!r}", key)
        if not math.isfinite(value):
            raise self.error(f"must be a finite number{_unit(unit)}, got {value:g}", key)
        if positive and not value > 0:
            raise self.error(f"must be > 0{_unit(unit)}, got {value:g}", key)
        if nonnegative and value < 0:
            raise self.error(f"must be >= 0{_unit(unit)}, got {value:g}", key)
        return value

    def integer(self, key: str, default: Any = _MISSING, *, positive: bool = False) -> int:
        """An integer, optionally required to be > 0."""
        if default is not _MISSING and not self.has(key):
            return default
        value = self.child(key).data
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(f"must be an integer, got {value!r}", key)
        if positive and value <= 0:
            raise self.error(f"must be > 0, got {value}", key)
        return value

    def string(self, key: str, default: Any = _MISSING, choices: tuple[str, ...] = ()) -> str:
        """A string, optionally one of `choices`."""
        if default is not _MISSING and not self.has(key):
            return default
        value = self.child(key).data
        if not isinstance(value, str):
            raise self.error(f"must be a string, got {value!r}", key)
        if choices and value not in choices:
            raise self.error(f"must be one of {', '.join(choices)}; got {value!r}", key)
        return value

    def numbers(self, key: str, length: int | None = None, unit: str = "") -> list[float]:
        """A list of numbers, optionally of a fixed length."""
        sub = self.child(key)
        value = sub.data
        if not isinstance(value, list) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value
        ):
            raise sub.error(f"must be a list of numbers{_unit(unit)}, got {value!r}")
        if length is not None and len(value) != length:
            raise sub.error(f"must have {length} numbers{_unit(unit)}, got {len(value)}")
        return [float(v) for v in value]

    def reject_unknown(self, allowed: tuple[str, ...] | set[str]) -> None:
        """Fail on keys this section does not know, suggesting the closest one."""
        import difflib

        for key in self.key_names():
            if key not in allowed:
                close = difflib.get_close_matches(key, list(allowed), n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise self.error(f"unknown key{hint} (known: {', '.join(sorted(allowed))})", key)


def _as_number(value: Any) -> float | None:
    """A float from a YAML scalar; YAML 1.1 reads ``6.3e6`` (no sign) as a string."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return None


def _unit(unit: str) -> str:
    return f" ({unit})" if unit else ""
