"""The one CSV table reader: rows with their source lines, the separator rule, one error type with its place."""

from __future__ import annotations

import pytest

from mrvalve.io.csvtable import CsvError, read_csv_table
from mrvalve.reconcile.measured import DataError
from mrvalve.system.roads import RoadError, road_from_csv


def _write(tmp_path, text: str | bytes, name: str = "p.csv"):
    path = tmp_path / name
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    return path


def test_rows_keep_their_source_lines(tmp_path):
    tab = read_csv_table(_write(tmp_path, "# rig 3\r\nt_s; z_mm\r\n\r\n0;1,5\r# gap\r1; 2\n"))
    assert tab.header == ("t_s", "z_mm") and tab.header_line == 2
    assert tab.rows == (("0", "1,5"), ("1", "2")) and tab.lines == (4, 6)
    assert tab.decimal_comma
    assert tab.where(1, 1) == f"{tab.path}:6: column 2 (z_mm): "


def test_one_error_type_with_file_line_and_column(tmp_path):
    tab = read_csv_table(_write(tmp_path, "t_s,z_mm\n0,0\n1,2,3\n"))
    with pytest.raises(CsvError) as info:
        tab.check_widths()
    assert (info.value.path, info.value.line, info.value.column) == (tab.path, 3, None)
    assert str(info.value).endswith(":3: the row has 3 cells but the header on line 1 names 2 columns; "
                                    "give every row one cell per column")
    error = tab.error("bad", 0, 1)
    assert (error.line, error.column, str(error)) == (2, 2, f"{tab.path}:2: column 2 (z_mm): bad")
    with pytest.raises(CsvError, match=r"latin\.csv:2: the file is not UTF-8"):
        read_csv_table(_write(tmp_path, b"t_s,z_mm\n0,\xe9\n", "latin.csv"))
    with pytest.raises(CsvError, match="gone.csv: file not found"):
        read_csv_table(tmp_path / "gone.csv")


def test_both_readers_use_it(tmp_path):
    """Road profiles and rig data report the same mistake in the same words (each in its own error type)."""
    path = _write(tmp_path, "t_s,z_mm\n0,0\n0.1,1,2\n")
    with pytest.raises(RoadError) as road:
        road_from_csv(path)
    from mrvalve.reconcile.measured import read_measurement

    with pytest.raises(DataError) as data:
        read_measurement(path, ("small", "large"))
    assert isinstance(data.value, CsvError)
    words = "p.csv:3: the row has 3 cells but the header on line 1 names 2 columns"
    assert words in str(road.value) and words in str(data.value)
