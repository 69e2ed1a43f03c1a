"""The labels format shared by every command that reads or writes ground truth.

A CSV with at least ``video,start_frame,end_frame`` (other columns are ignored).
One row per collision region; frames are 0-based and inclusive. A row with empty
start and end marks the video as a negative, with no collision region.
"""

from __future__ import annotations

import codecs
import csv
import io
import os
from collections.abc import Mapping
from pathlib import Path

from afvnn_cli.atomic import atomic_write
from afvnn_cli.errors import LabelsError
from afvnn_cli.limits import read_bounded, show

REQUIRED = ("video", "start_frame", "end_frame")
#: Most bytes read from a labels file (~40 bytes a row: some 25,000 regions).
MAX_FILE_BYTES = 1 << 20

Region = tuple[int, int]
Labels = dict[str, list[Region]]


def _frame(text: str, column: str, where: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise LabelsError(f"{where}: {column} must be a whole frame number, "
                          f"got {show(text)}") from None
    if value < 0:
        raise LabelsError(f"{where}: {column} must be >= 0, got {value}")
    return value


def read_labels(path: str | os.PathLike[str]) -> Labels:
    """Read a labels CSV into ``{video: [(start, end), ...]}``; negatives map to ``[]``.

    Raises
    ------
    LabelsError
        Missing file or columns, or a malformed row (the message names its line).
    """
    path = Path(path)
    raw = read_bounded(path, MAX_FILE_BYTES, "labels file", LabelsError)
    try:
        with io.StringIO(raw.decode("utf-8-sig"), newline="") as f:
            reader = csv.DictReader(f)
            header = reader.fieldnames or []
            missing = [c for c in REQUIRED if c not in header]
            if missing:
                raise LabelsError(f"{path}: missing column(s) {', '.join(missing)}")
            labels: Labels = {}
            negative: set[str] = set()
            # A row given twice would count its region twice: refused, naming both lines.
            lines: dict[tuple[str, int, int] | str, int] = {}

            def once(key: tuple[str, int, int] | str, row_text: str) -> None:
                first = lines.setdefault(key, reader.line_num)
                if first != reader.line_num:
                    raise LabelsError(f"{path}:{reader.line_num}: the row {row_text} is given "
                                      f"twice (also line {first})")

            for row in reader:
                where = f"{path}:{reader.line_num}"
                video = (row["video"] or "").strip()
                start = (row["start_frame"] or "").strip()
                end = (row["end_frame"] or "").strip()
                if not video:
                    raise LabelsError(f"{where}: empty video name")
                if not start and not end:
                    if labels.get(video):
                        raise LabelsError(f"{where}: {video} is listed both with and without "
                                          "collision regions")
                    once(video, f"{video},,")
                    labels.setdefault(video, [])
                    negative.add(video)
                    continue
                if not start or not end:
                    raise LabelsError(f"{where}: give both start_frame and end_frame, or neither")
                a, b = _frame(start, "start_frame", where), _frame(end, "end_frame", where)
                if b < a:
                    raise LabelsError(f"{where}: end_frame {b} is before start_frame {a}")
                if video in negative:
                    raise LabelsError(f"{where}: {video} is listed both with and without "
                                      "collision regions")
                once((video, a, b), f"{video},{a},{b}")
                labels.setdefault(video, []).append((a, b))
    except (UnicodeDecodeError, csv.Error) as exc:
        raise LabelsError(f"cannot read labels file {path}: {exc}") from None
    for regions in labels.values():
        regions.sort()
    return labels


def write_labels(path: str | os.PathLike[str], labels: Mapping[str, list[tuple[int, int]]]) -> None:
    """Write ``{video: regions}`` in the labels format, atomically, videos in sorted order."""
    with atomic_write(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(REQUIRED)
        for video in sorted(labels):
            regions = labels[video]
            if not regions:
                w.writerow([video, "", ""])
            for a, b in regions:
                w.writerow([video, a, b])


def merged_labels(path: str | os.PathLike[str], new: Mapping[str, list[Region]]) -> str:
    """The text of the labels file at ``path`` with the rows of the videos in ``new`` replaced.

    Every other row, and every column (in the header's order), stays as it was, so
    a file's own columns (source, licence, notes) survive. A replaced video's rows
    take the other columns from its first old row and stand where it stood; videos
    new to the file are appended. The byte-order mark and line ends are kept. A
    missing file gives the bare format.

    Raises
    ------
    LabelsError
        The existing file is malformed (:func:`read_labels`): nothing is merged.
    """
    path = Path(path)
    header, rows, bom, eol = list(REQUIRED), [], "", "\n"
    if path.exists():
        read_labels(path)
        raw = read_bounded(path, MAX_FILE_BYTES, "labels file", LabelsError)
        text = raw.decode("utf-8-sig")
        bom = "\ufeff" if raw.startswith(codecs.BOM_UTF8) else ""
        eol = "\r\n" if "\r\n" in text else "\n"
        header, *rows = [r for r in csv.reader(io.StringIO(text, newline="")) if r]
    col = {c: header.index(c) for c in REQUIRED}

    def rows_of(video: str, template: list[str]) -> list[list[str]]:
        made = []
        regions: list[tuple[int, int] | None] = [*new[video]] or [None]
        for region in regions:
            row = template + [""] * (len(header) - len(template))
            row[col["video"]] = video
            row[col["start_frame"]], row[col["end_frame"]] = (
                ("", "") if region is None else (str(region[0]), str(region[1])))
            made.append(row)
        return made

    out: list[list[str]] = []
    placed: set[str] = set()
    for row in rows:
        video = row[col["video"]].strip() if len(row) > col["video"] else ""
        if video not in new:
            out.append(row)
        elif video not in placed:
            placed.add(video)
            out += rows_of(video, row)
    for video in new:
        if video not in placed:
            out += rows_of(video, [])
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator=eol)
    writer.writerow(header)
    writer.writerows(out)
    return bom + buf.getvalue()
