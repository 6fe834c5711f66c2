"""The one keyed disk store and the one atomic file write.

`atomic_write` writes a file so that a reader, or another writer of the same
file, never sees half of it: the content goes to a temporary file in the
target's folder whose name `tempfile.mkstemp` makes unique (to the process,
the thread and the call), is flushed to disk (fsync), and is then moved onto
the target with `os.replace`, which is atomic on POSIX and Windows. Two
processes writing the same file at once each move a complete file into place;
the last one wins.

`KeyedStore` maps a key to one file (or folder) below a folder:
``folder/<key><suffix>``, written with `atomic_write`. Keys are hex digests of
KEY_CHARS digits (`hash_key`, `key_of`); a few older keys keep the length that
names files already on disk (sweep point ids: 12, reconcile's digests: 16).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from contextlib import suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

KEY_CHARS = 20  # hex digits of a key naming its file (80 bits: no collision among any cache's entries)
_DEFAULT_UMASK = 0o022

T = TypeVar("T")


def hash_key(data: Any) -> str:
    """KEY_CHARS hex digits of the SHA-256 of `data`'s canonical JSON form (key order does not matter)."""
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:KEY_CHARS]


def parts_key(*parts: Any, chars: int = KEY_CHARS) -> str:
    """`chars` hex digits of the SHA-256 of `parts`: arrays by their bytes, anything else by its repr."""
    import numpy as np

    h = hashlib.sha256()
    for p in parts:
        h.update(np.asarray(p).tobytes() if isinstance(p, np.ndarray) else repr(p).encode())
        h.update(b"|")
    return h.hexdigest()[:chars]


def key_of(digest: str) -> str:
    """A longer hex digest (e.g. a full SHA-256) cut to the store's key length, KEY_CHARS."""
    return digest[:KEY_CHARS]


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call `write(tmp)` on a fresh temporary file beside `path`, fsync it, and move it onto `path`.

    The temporary name is unique (`tempfile.mkstemp`), hidden and ends in
    ``.tmp``, so no glob for the stored files (``*.npz``, ``*.json``) sees it;
    `write` must write that very file (give `numpy.savez` an open file, not
    the name, or it appends ``.npz``). It is removed if `write` fails. The file gets the mode a plain `open` would
    give it (0o666 less the umask), not mkstemp's 0o600.
    """
    path = Path(path)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with suppress(OSError):
            tmp.unlink()
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 text to `path` atomically (`atomic_write`)."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def savez(path: Path, **arrays: Any) -> None:
    """`numpy.savez` of `arrays` into exactly `path` (an `atomic_write` temporary name keeps no .npz suffix)."""
    import numpy as np

    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write bytes to `path` atomically (`atomic_write`)."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


def _umask() -> int:
    """The process' umask, read without changing it (Linux: /proc), else the usual 0o022."""
    with suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    return _DEFAULT_UMASK


@dataclass(frozen=True)
class KeyedStore:
    """Files (or folders, `suffix` "") by key below `folder`: ``folder/<key><suffix>``."""

    folder: Path
    suffix: str = ""

    def path(self, key: str) -> Path:
        """Where the entry of `key` lives."""
        return Path(self.folder) / f"{key}{self.suffix}"

    def has(self, key: str) -> bool:
        """Whether the entry of `key` is stored."""
        return self.path(key).exists()

    def read(self, key: str, load: Callable[[Path], T]) -> T | None:
        """`load(path)` of the entry of `key`, None when it is not stored."""
        path = self.path(key)
        return load(path) if path.exists() else None

    def write(self, key: str, write: Callable[[Path], object]) -> Path:
        """Store the entry of `key`: `write(tmp)` fills a temporary file, moved into place atomically."""
        path = self.path(key)
        path.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write(path, write)
