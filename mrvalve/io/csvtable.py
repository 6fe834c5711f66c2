"""The one reader of measured CSV tables (rig data, road profiles): header, rows, source lines, one error type.

A table file is UTF-8 (a byte-order mark is dropped), lines end in ``\\n``,
``\\r\\n`` or ``\\r``; blank lines and lines starting with ``#`` are skipped.
The first kept line is the header. The separator is ``,``, or, when the
header holds no comma, ``;`` or a tab (such files may write decimal commas,
`CsvTable.decimal_comma`; `mrvalve.io.cells.cell_number` reads them). Cells
are stripped of surrounding blanks. Every row keeps its 1-based source line,
so that a mistake found later names ``file:line: column N (name): ...``.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..base.errors import MrvalveError
from .store import atomic_write_text

DELIMITERS = (",", ";", "\t")  # in order of preference, as the header shows them


class CsvError(MrvalveError):
    """A CSV file's mistake; the message starts with its place, ``file:line: column N (name): ``.

    `path` is the file as shown, `line` the 1-based source line and `column`
    the 1-based column, each None when the mistake has no such place.
    """

    def __init__(self, message: str, path: str | None = None, line: int | None = None, column: int | None = None):
        super().__init__(message)
        self.path, self.line, self.column = path, line, column


@dataclass(frozen=True)
class CsvTable:
    """A CSV file's header and data rows (cells as text) with the source line of each."""

    path: str  # the file as messages show it
    header_line: int  # 1-based
    header: tuple[str, ...]
    lines: tuple[int, ...]  # 1-based source line of each data row
    rows: tuple[tuple[str, ...], ...]
    decimal_comma: bool  # the separator is not a comma, so cells may write 1,5

    def column_label(self, column: int) -> str:
        """``column N (name)`` of the 0-based `column`."""
        name = self.header[column] if column < len(self.header) else ""
        return f"column {column + 1} ({name})"

    def where(self, row: int | None = None, column: int | None = None, *, line: int | None = None) -> str:
        """The place prefix ``file:line: column N (name): `` of data row `row` (0-based; None: the header) or of
        source `line`, and the 0-based `column` (None: the whole line)."""
        at = line if line is not None else self.header_line if row is None else self.lines[row]
        return f"{self.path}:{at}: " + ("" if column is None else f"{self.column_label(column)}: ")

    def error(self, detail: str, row: int | None = None, column: int | None = None, *,
              line: int | None = None) -> CsvError:
        """A CsvError at data row `row` (None: the header) or source `line`, and `column` (0-based)."""
        at = line if line is not None else self.header_line if row is None else self.lines[row]
        return CsvError(self.where(row, column, line=line) + detail, self.path, at,
                        None if column is None else column + 1)

    def width_error(self, row: int) -> CsvError | None:
        """The error of data row `row` when it has not one cell per header column, else None."""
        cells = self.rows[row]
        if len(cells) == len(self.header):
            return None
        return self.error(f"the row has {len(cells)} cells but the header on line {self.header_line} names "
                          f"{len(self.header)} columns; give every row one cell per column", row)

    def check_widths(self) -> None:
        """Raise the first row's `width_error`."""
        for row in range(len(self.rows)):
            error = self.width_error(row)
            if error is not None:
                raise error


def read_csv_table(path: str | Path, example: str = "t_s,z_mm") -> CsvTable:
    """Read the CSV table at `path` (see the module text); `example` is a header the no-header error suggests.

    Raises CsvError: file not found or unreadable, not UTF-8 (at its line),
    no header row, a line that is not valid CSV (at its line). Row widths are
    not checked here (`CsvTable.check_widths`).
    """
    shown = str(path)
    text = _read_text(Path(path), shown).replace("\r\n", "\n").replace("\r", "\n")
    kept = [(n, s) for n, s in enumerate(text.split("\n"), 1) if s.strip() and not s.lstrip().startswith("#")]
    if not kept:
        raise CsvError(f"{shown}: the file has no header row; start it with the column names, e.g. {example}", shown)
    (header_line, header_text), body = kept[0], kept[1:]
    delim = next((d for d in DELIMITERS if d in header_text), ",")
    header = _cells(shown, header_line, header_text, delim)
    rows = tuple(_cells(shown, n, s, delim) for n, s in body)
    return CsvTable(shown, header_line, header, tuple(n for n, _ in body), rows, delim != ",")


def _read_text(path: Path, shown: str) -> str:
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CsvError(f"{shown}: file not found; check the path", shown) from None
    except OSError as exc:
        raise CsvError(f"{shown}: cannot be read ({exc.strerror}); check the path and its permissions", shown) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise CsvError(f"{shown}:{line}: the file is not UTF-8 text; save it as UTF-8 CSV", shown, line) from None


def _cells(shown: str, line: int, text: str, delim: str) -> tuple[str, ...]:
    try:
        return tuple(c.strip() for c in next(csv.reader([text], delimiter=delim, skipinitialspace=True)))
    except csv.Error as exc:
        raise CsvError(f"{shown}:{line}: the line is not valid CSV ({exc}); check its quotes", shown, line) from None


def csv_text(header: Sequence[str], rows: Iterable[Sequence[object]], newline: str = "\r\n") -> str:
    """The CSV text of a header and rows of cells (each written as `str` gives it; quoted where needed)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator=newline)
    writer.writerow(header)
    writer.writerows(rows)
    return buf.getvalue()


def write_rows(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[object]],
               newline: str = "\r\n") -> Path:
    """Write a CSV file of cells atomically: a reader sees the old file or the new one, never a part."""
    return atomic_write_text(path, csv_text(header, rows, newline))


def write_csv_table(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[float]]) -> Path:
    """Write a numeric table as CSV (10 significant digits), atomically (`write_rows`)."""
    return write_rows(path, header, ([f"{float(v):.10g}" for v in row] for row in rows))


def dict_rows(lines: Iterable[str]) -> list[dict[str, str]]:
    """The rows of CSV lines whose first is the header, as dicts keyed by the header's names."""
    return list(csv.DictReader(lines))
