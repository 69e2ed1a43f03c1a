"""Per-frame CSV, written atomically."""

from __future__ import annotations

import csv
import os
from typing import Any

from afvnn_cli.atomic import AtomicFile, check_writable
from afvnn_cli.writers.base import RunInfo


def format_cell(value: Any) -> str:
    """Integers as integers; floats with ``repr`` so that they read back exactly."""
    if isinstance(value, float):
        return repr(value) if value != 0.0 else "0.0"
    return str(value)


class CSVWriter:
    """Writes ``frame,time_s,<model columns>`` one row per frame.

    The file appears under its name only when the run closes; a partial run
    (Ctrl-C, damaged video) still commits the rows it has, and the caller
    reports it as partial.
    """

    def __init__(self, path: str | os.PathLike[str]):
        self.path = check_writable(path)
        self._file: AtomicFile | None = None

    def open(self, info: RunInfo) -> None:
        self.columns = info.columns
        self._file = AtomicFile(self.path, "w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file.file, lineterminator="\n")
        self._writer.writerow(self.columns)

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        self._writer.writerow([format_cell(record[c]) for c in self.columns])

    def close(self, partial: bool = False) -> None:
        if self._file is not None:
            self._file.commit()

    def abort(self) -> None:
        if self._file is not None:
            self._file.abort()
