"""Per-frame CSV, written atomically."""

from __future__ import annotations

import csv
import operator
import os
import sys
from pathlib import Path
from typing import IO, Any

from afvnn_cli.atomic import AtomicFile, check_writable
from afvnn_cli.writers.base import RunInfo


def format_cell(value: Any) -> str:
    """Integers as integers; floats with ``repr`` so that they read back exactly."""
    if isinstance(value, float):
        return repr(value) if value != 0.0 else "0.0"
    return str(value)


def _format_column(values: tuple[Any, ...]) -> list[str] | None:
    """:func:`format_cell` of each value, for a column of plain ``int`` or ``float``.

    ``None`` for anything else (a bool, a NumPy scalar, text that may need quoting).
    """
    kinds = set(map(type, values))
    if kinds == {int}:
        return list(map(str, values))
    if kinds == {float}:
        cells = list(map(repr, values))
        if "-0.0" in cells:  # format_cell writes every zero as 0.0
            cells = ["0.0" if c == "-0.0" else c for c in cells]
        return cells
    return None


def format_rows(rows: list[tuple[Any, ...]]) -> str | None:
    """CSV lines of ``rows``, byte for byte what ``csv.writer`` writes of their
    :func:`format_cell` cells, formatted a column at a time (~3x faster); ``None``
    when a column holds other than plain ints or floats.
    """
    columns = []
    for values in zip(*rows, strict=True):
        cells = _format_column(values)
        if cells is None:
            return None
        columns.append(cells)
    return "".join(f"{line}\n" for line in map(",".join, zip(*columns, strict=True)))


#: The path that means standard output (``--csv -``).
STDOUT = "-"
#: Rows a file CSV formats and writes at once (~35 KB of text: memory stays flat).
_ROWS_AT_ONCE = 64


class CSVWriter:
    """Writes ``frame,time_s,<model columns>`` one row per frame.

    The file appears under its name only when the run closes; a partial run
    (Ctrl-C, damaged video) still commits the rows it has, and the caller
    reports it as partial. The path ``-`` writes to standard output instead,
    row by row (a pipe has no name to commit under).
    """

    def __init__(self, path: str | os.PathLike[str]):
        self.to_stdout = os.fspath(path) == STDOUT
        self.path = Path(STDOUT) if self.to_stdout else check_writable(path)
        self._file: AtomicFile | None = None

    def open(self, info: RunInfo) -> None:
        self.columns = info.columns
        self._values = operator.itemgetter(*self.columns)
        self._rows: list[tuple[Any, ...]] = []
        if self.to_stdout:
            stream: IO[str] = sys.stdout
        else:
            self._file = AtomicFile(self.path, "w", newline="", encoding="utf-8")
            stream = self._file.file
        self._stream = stream
        self._writer = csv.writer(stream, lineterminator="\n")
        self._writer.writerow(self.columns)

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        self._rows.append(self._values(record))  # a tuple: frame, time_s and more
        if self.to_stdout or len(self._rows) >= _ROWS_AT_ONCE:
            self._flush()

    def _flush(self) -> None:
        text = format_rows(self._rows) if self._rows else ""
        if text is None:
            self._writer.writerows([format_cell(v) for v in row] for row in self._rows)
        else:
            self._stream.write(text)
        self._rows.clear()

    def close(self, partial: bool = False) -> None:
        self._flush()
        if self._file is not None:
            self._file.commit()
        elif self.to_stdout:
            self._stream.flush()

    def abort(self) -> None:
        if self._file is not None:
            self._file.abort()
