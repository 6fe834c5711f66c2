"""Progress on stderr: a live bar on a terminal, plain timestamped lines when stderr is piped (CI, nohup, tee)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TextIO

PLAIN_INTERVAL = 15.0  # s between plain progress lines


def _clock(seconds: float) -> str:
    """h:mm:ss or m:ss."""
    minutes, s = divmod(int(round(seconds)), 60)
    h, m = divmod(minutes, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class PlainProgress:
    """`callback(done, total)` printing `label: done/total (pct), elapsed, ETA` at most every `interval` s.

    The first report and the last (done == total) are always printed.
    """

    def __init__(self, label: str, stream: TextIO, interval: float = PLAIN_INTERVAL,
                 clock: Callable[[], float] = time.monotonic):
        self.label, self.stream, self.interval, self.clock = label, stream, interval, clock
        self.start = clock()
        self.last: float | None = None

    def __call__(self, done: int, total: int) -> None:
        now = self.clock()
        if self.last is not None and done < total and now - self.last < self.interval:
            return
        self.last = now
        elapsed = now - self.start
        line = f"{self.label}: {done}/{total}"
        if total:
            line += f" ({100 * done / total:.0f} %)"
        line += f", {_clock(elapsed)} elapsed"
        if 0 < done < total:
            line += f", ETA {_clock(elapsed * (total - done) / done)}"
        print(line, file=self.stream, flush=True)


class PlainStatus:
    """`callback(stage)` printing `label: stage (elapsed)` once per new stage."""

    def __init__(self, label: str, stream: TextIO, clock: Callable[[], float] = time.monotonic):
        self.label, self.stream, self.clock = label, stream, clock
        self.start = clock()
        self.stage: str | None = None

    def __call__(self, stage: str) -> None:
        if stage == self.stage:
            return
        self.stage = stage
        print(f"{self.label}: {stage}, {_clock(self.clock() - self.start)} elapsed", file=self.stream, flush=True)


@contextmanager
def progress(label: str, stream: TextIO | None = None) -> Iterator[Callable[[int, int], None]]:
    """A progress callback(done, total) on stderr: a bar with ETA on a terminal, plain lines otherwise."""
    stream = stream or sys.stderr
    if not stream.isatty():
        yield PlainProgress(label, stream)
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                  console=Console(file=stream), transient=True) as bar:
        task = None

        def advance(done: int, total: int) -> None:
            nonlocal task
            if task is None:
                task = bar.add_task("", total=total)
            bar.update(task, completed=done)

        yield advance


@contextmanager
def status(label: str, first: str, stream: TextIO | None = None) -> Iterator[Callable[[str], None]]:
    """A one-line status callback(stage) on stderr: a spinner on a terminal, one plain line per stage otherwise."""
    stream = stream or sys.stderr
    if not stream.isatty():
        plain = PlainStatus(label, stream)
        plain(first)
        yield plain
        return
    from rich.console import Console

    with Console(file=stream).status(f"{label}: {first}") as spinner:
        yield lambda stage: spinner.update(f"{label}: {stage}")
