"""A 20,000-frame stream runs in constant memory and writes output linear in its length.

The pipeline keeps one tuple of Python scalars per frame for the result table
(linear, ~0.6 KB a frame); everything else, frames included, must be released
frame by frame. Memory is traced with tracemalloc in two windows of 1,000 frames,
early and late (tracing the whole run would slow it several times): allocations
still alive at the end of a window are that window's growth.
"""

from __future__ import annotations

import csv
import gc
import tracemalloc
import weakref
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from helpers import looming_frames

import afvnn_cli
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import Params
from afvnn_cli.pipeline import run_frames
from afvnn_cli.video import Frame
from afvnn_cli.writers.base import RunInfo
from afvnn_cli.writers.csv_writer import CSVWriter

pytestmark = pytest.mark.slow
N = 20_000
SIZE = 64  # a retained 64x64 frame (4 KB) would stand out against the 0.6 KB record
FPS = 25.0
WINDOW = 1_000
EARLY, LATE = 2_000, N - WINDOW
MAX_GROWTH_PER_FRAME = 2_048  # bytes: the record store, with room to spare
MAX_ROW_BYTES = 300  # ten columns of integers and repr()'d floats


@dataclass
class Window:
    """What tracemalloc saw over one window of frames."""

    growth: int = 0  # bytes allocated in the window and still alive at its end
    transient: int = 0  # peak above that: the working memory of a step


class Stream:
    """Endless approaches (a looming disc every 40 frames) as fresh frames, traced in windows."""

    def __init__(self) -> None:
        self.cycle = looming_frames(40, size=SIZE)
        self.windows = {EARLY: Window(), LATE: Window()}
        self.watched: list[weakref.ref[np.ndarray]] = []
        self.alive_at: dict[int, int] = {}

    def __iter__(self) -> Iterator[Frame]:
        for i in range(N):
            self._trace(i)
            gray = self.cycle[i % len(self.cycle)].copy()
            if i < 10:
                self.watched.append(weakref.ref(gray))
            if i in (WINDOW, N - 1):
                gc.collect()
                self.alive_at[i] = sum(r() is not None for r in self.watched)
            yield Frame(i, i / FPS, gray)
        self._trace(N)

    def _trace(self, i: int) -> None:
        if i in self.windows:
            tracemalloc.start()
        elif i - WINDOW in self.windows:
            current, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            self.windows[i - WINDOW] = Window(growth=current, transient=peak - current)


def test_twenty_thousand_frames_in_constant_memory(tmp_path: Path) -> None:
    params = Params(width=SIZE, height=SIZE)
    model = AFVNNModel(params)
    info = RunInfo("synthetic", FPS, SIZE, SIZE, None, model.name, params.to_dict(),
                   ("frame", "time_s", *model.columns), model.debug_columns,
                   afvnn_cli.__version__)
    stream = Stream()
    out = tmp_path / "long.csv"
    result = run_frames(stream, info, model, [CSVWriter(out)])
    assert result.frames == N and not result.partial
    assert result.table["spike"].sum() >= N // 40  # every approach makes the lobula spike

    early, late = stream.windows[EARLY], stream.windows[LATE]
    for w in (early, late):
        assert 0 < w.growth / WINDOW < MAX_GROWTH_PER_FRAME, w
    # The same growth late as early (the store's list doubling adds a little), and no
    # more working memory: nothing accumulates beyond the record store.
    assert late.growth < early.growth + 256 * 1024, (early, late)
    assert late.transient < early.transient + 64 * 1024, (early, late)
    # Frames are released once processed.
    assert stream.alive_at == {WINDOW: 0, N - 1: 0}

    with out.open(newline="") as f:
        header, *rows = list(csv.reader(f))
    assert len(rows) == N and rows[-1][0] == str(N - 1)
    lengths = [len(",".join(r)) + 1 for r in rows]
    assert max(lengths) <= MAX_ROW_BYTES
    assert out.stat().st_size == len(",".join(header)) + 1 + sum(lengths)
    # Constant bytes per row: the late rows cost about what the early ones do.
    first, last = np.mean(lengths[:WINDOW]), np.mean(lengths[-WINDOW:])
    assert 0.8 < last / first < 1.25
