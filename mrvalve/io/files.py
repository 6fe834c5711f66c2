"""A lock on an output folder; the atomic file writes (`atomic_write`, `atomic_write_text`) are `mrvalve.io.store`'s."""

from __future__ import annotations

import datetime as _dt
import json
import os
import socket
import sys
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from ..base.errors import MrvalveError, MrvalveWarning
from .store import atomic_write, atomic_write_text

__all__ = ["LOCK_NAME", "atomic_write", "atomic_write_text", "folder_lock"]

LOCK_NAME = ".lock"
_UNREADABLE_WAIT = 2.0  # s: how long a lock file may stay empty while its creator writes it


# -- the folder lock -------------------------------------------------------------------------------
@contextmanager
def folder_lock(folder: str | Path, config: str | Path | None = None) -> Iterator[Path]:
    """Hold ``folder/.lock`` while the block runs, so that no second run writes into `folder` meanwhile.

    The lock is created atomically (O_CREAT | O_EXCL) and holds this run's pid,
    host name, start time (UTC), command line and `config`. While another live
    run holds it, this raises one `MrvalveError` line naming the holder. A lock
    left by a killed run on this host (its pid no longer alive) is taken over,
    with a `MrvalveWarning`. The lock is removed on leaving the block.
    """
    path = Path(folder) / LOCK_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    mine = _holder_text(config)
    _acquire(path, mine)
    try:
        yield path
    finally:
        _release(path, mine)


def _holder_text(config: str | Path | None) -> str:
    return json.dumps({
        "pid": os.getpid(), "host": socket.gethostname(),
        "since": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "command": " ".join(sys.argv), "config": None if config is None else str(config),
    })


def _acquire(path: Path, text: str) -> None:
    """Create the lock file with `text`, taking over a stale one; raise while a live run holds it."""
    while True:
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _read_holder(path)
            if holder is None:
                continue  # it went away meanwhile: try again
            if not _stale(holder):
                raise MrvalveError(_refusal(path, holder)) from None
            _take_over(path, holder)
            continue
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        return


def _read_holder(path: Path) -> dict | None:
    """The holder recorded in the lock file (None when the file is gone); waits briefly while it is being written."""
    deadline = time.monotonic() + _UNREADABLE_WAIT
    while True:
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        try:
            holder = json.loads(text)
            if isinstance(holder, dict):
                return holder
        except json.JSONDecodeError:
            pass
        if time.monotonic() > deadline:
            return {"unreadable": text[:200]}
        time.sleep(0.05)


def _stale(holder: dict) -> bool:
    """Whether the holder is a run on this host that is no longer alive (other hosts cannot be checked)."""
    pid = holder.get("pid")
    if holder.get("host") != socket.gethostname() or not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False  # alive, another user's
    return False


def _take_over(path: Path, holder: dict) -> None:
    """Remove a stale lock file (only if it still is the one read), with a warning."""
    aside = path.with_name(f"{path.name}.stale.{os.getpid()}")
    try:
        os.replace(path, aside)
    except FileNotFoundError:
        return  # another run took it over first
    if _read_holder(aside) != holder:  # a live run's fresh lock, moved by mistake: put it back
        with suppress(FileExistsError):
            os.link(aside, path)
        aside.unlink(missing_ok=True)
        return
    aside.unlink(missing_ok=True)
    warnings.warn(f"{path.parent}: taking over the lock of a run that is no longer alive "
                  f"({_describe(holder)})", MrvalveWarning, stacklevel=4)


def _release(path: Path, mine: str) -> None:
    with suppress(FileNotFoundError):
        if path.read_text(encoding="utf-8") == mine:
            path.unlink()


def _describe(holder: dict) -> str:
    if "unreadable" in holder:
        return f"unreadable lock file: {holder['unreadable']!r}"
    return (f"pid {holder.get('pid')} on {holder.get('host')} since {holder.get('since')}, "
            f"config {holder.get('config')}")


def _refusal(path: Path, holder: dict) -> str:
    return (f"{path.parent} is in use by another run ({_describe(holder)}): wait for it to finish, "
            f"or choose another --out; if that run is gone, remove {path}")
