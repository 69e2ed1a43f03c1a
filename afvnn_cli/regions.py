"""Collision regions: maximal runs of alarmed frames."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


def regions_from_flags(flags: Iterable[Any]) -> list[tuple[int, int]]:
    """Maximal runs of truthy flags as 0-based inclusive ``(start, end)`` frame pairs.

    >>> regions_from_flags([0, 1, 1, 0, 1])
    [(1, 2), (4, 4)]
    """
    regions: list[tuple[int, int]] = []
    start = None
    last = -1
    for i, flag in enumerate(flags):
        last = i
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            regions.append((start, i - 1))
            start = None
    if start is not None:
        regions.append((start, last))
    return regions


def collision_regions(df: Any, column: str = "alarm") -> list[tuple[int, int]]:
    """Collision regions of a per-frame table (a DataFrame from :func:`afvnn_cli.detect`).

    Frame numbers are taken from the ``frame`` column, so a table that does not
    start at frame 0 still gives true frame numbers.
    """
    flags = df[column].to_numpy()
    frames = df["frame"].to_numpy()
    return [(int(frames[a]), int(frames[b])) for a, b in regions_from_flags(flags)]
