"""The CSV writer's column-at-a-time formatting against csv.writer of format_cell cells."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
from helpers import scripted_info

from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.writers.csv_writer import CSVWriter, format_cell, format_rows


def _reference(rows: list[tuple]) -> str:
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows([format_cell(v) for v in r] for r in rows)
    return out.getvalue()


def test_format_rows_is_csv_writer_of_format_cell_byte_for_byte():
    rng = np.random.default_rng(0)
    floats = [float(x) for x in rng.normal(0, 1e3, 300)]
    odd = [0.0, -0.0, math.nan, math.inf, -math.inf, 1e-300, 5e-324, -1e17, 0.1, 1 / 3,
           2.0**60, -123.5, 1e16]
    floats[7 : 7 * len(odd) + 1 : 7] = odd
    rows = [(i, i / 30, f, int(f) if math.isfinite(f) else -1, -f)
            for i, f in enumerate(floats)]
    text = format_rows(rows)
    assert text == _reference(rows)
    assert "-0.0" not in text.split(",") and ",0.0," in text


def test_format_rows_leaves_other_values_to_csv_writer():
    for odd in (True, np.float64(1.5), np.int64(3), "a,b"):
        assert format_rows([(1, 0.5, odd)]) is None


def test_writer_output_equals_the_reference_across_flushes(tmp_path: Path):
    info = scripted_info(AFVNNModel(), 600)
    rng = np.random.default_rng(1)
    records = []
    for i in range(600):  # several batches of rows, and a partial last one
        values = [float(x) for x in rng.normal(size=len(info.columns) - 2)]
        if i % 50 == 0:
            values[0] = -0.0
        records.append(dict(zip(info.columns, [i, i / 25, *values], strict=True)))
    records[300][info.columns[3]] = True  # one batch falls back to csv.writer
    path = tmp_path / "out.csv"
    writer = CSVWriter(path)
    writer.open(info)
    for record in records:
        writer.write(record)
    assert not path.exists()  # atomic: nothing under the name before close
    writer.close()
    header = ",".join(info.columns) + "\n"
    assert path.read_text() == header + _reference(
        [tuple(r[c] for c in info.columns) for r in records])
