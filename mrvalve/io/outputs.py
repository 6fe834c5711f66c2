"""Output destinations, checked before any work is done, and rescued if a write still fails after it."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from ..base.errors import MrvalveError

# what matplotlib's Agg canvas can save (figure.canvas.get_supported_filetypes())
FIGURE_FORMATS = frozenset({"png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp",
                            "pgf", "raw", "rgba"})

T = TypeVar("T")


def figure_path(path: Path, option: str) -> Path:
    """The file a figure goes to: `path`, with ``.png`` added when it has no extension."""
    if not path.suffix:
        return path.with_name(path.name + ".png")
    if path.suffix[1:].lower() not in FIGURE_FORMATS:
        raise MrvalveError(f"{option} {path}: cannot write a {path.suffix} figure; use one of "
                           + ", ".join(sorted(FIGURE_FORMATS)))
    return path


def writable_file(path: Path, option: str) -> Path:
    """`path` if a file can be written there; its missing parent folders are created. MrvalveError if not."""
    if path.is_dir():
        raise MrvalveError(f"{option} {path}: is a folder; give a file name")
    _probe(path.parent, path, option)
    return path


def writable_folder(path: Path, option: str) -> Path:
    """`path` if files can be written into it; it is created when missing. MrvalveError if not."""
    if path.exists() and not path.is_dir():
        raise MrvalveError(f"{option} {path}: is a file; give a folder")
    _probe(path, path, option)
    return path


def _probe(folder: Path, target: Path, option: str) -> None:
    """Create `folder` if needed and write and remove a scratch file in it."""
    blocker = next((p for p in (folder, *folder.parents) if p.exists()), None)
    if blocker is not None and not blocker.is_dir():
        raise MrvalveError(f"{option} {target}: {blocker} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        handle, name = tempfile.mkstemp(dir=folder, prefix=".mrvalve-probe-")
        os.close(handle)
        os.unlink(name)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise MrvalveError(f"{option} {target}: cannot write there ({reason})") from None


def write_or_rescue(path: Path, write: Callable[[Path], T], option: str) -> T:
    """`write(path)`; if that fails with an OSError, write to a fresh temporary place and say where.

    The result of long work is never lost to a destination that went away
    (or filled up) after the check: the MrvalveError names the rescue copy.
    """
    try:
        return write(path)
    except OSError as exc:
        spare = Path(tempfile.mkdtemp(prefix="mrvalve-rescue-")) / path.name
        write(spare)
        reason = exc.strerror or type(exc).__name__
        raise MrvalveError(f"{option} {path}: writing failed ({reason}); the result is kept in {spare}") from None
