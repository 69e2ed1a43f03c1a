"""Per-frame CSV, written atomically."""

from __future__ import annotations

import csv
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


#: The path that means standard output (``--csv -``).
STDOUT = "-"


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
        if self.to_stdout:
            stream: IO[str] = sys.stdout
        else:
            self._file = AtomicFile(self.path, "w", newline="", encoding="utf-8")
            stream = self._file.file
        self._stream = stream
        self._writer = csv.writer(stream, lineterminator="\n")
        self._writer.writerow(self.columns)

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        self._writer.writerow([format_cell(record[c]) for c in self.columns])

    def close(self, partial: bool = False) -> None:
        if self._file is not None:
            self._file.commit()
        elif self.to_stdout:
            self._stream.flush()

    def abort(self) -> None:
        if self._file is not None:
            self._file.abort()
