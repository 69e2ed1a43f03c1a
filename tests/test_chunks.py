"""Models step a file's frames in chunks; a live feed and a sink reading a model step per frame."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from helpers import drifting_square

from afvnn_cli import pipeline
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.lgmd import LgmdModel
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import Params
from afvnn_cli.pipeline import CHUNK_FRAMES, frames_from_arrays, run_frames_multi, run_live
from afvnn_cli.writers.base import RunInfo
from benchmarks.camera import paced

FPS = 30.0
SIDE = 32


class _Log:
    """A sink recording what it was given, in one event list shared with the models."""

    def __init__(self, events: list[tuple[str, int]], name: str, reads_model: bool = False):
        self.events, self.name, self.reads_model = events, name, reads_model
        self.records: list[dict[str, Any]] = []

    def open(self, info: RunInfo) -> None: ...

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        self.records.append(dict(record))
        self.events.append((f"write {self.name}", int(record["frame"])))

    def close(self, partial: bool = False) -> None: ...

    def abort(self) -> None: ...


def _logged(model: Any, events: list[tuple[str, int]], name: str) -> Any:
    """Wrap ``model.step`` (and ``step_chunk``, a frame an event) so that each step is an event."""
    step, step_chunk, count = model.step, getattr(model, "step_chunk", None), [0]

    def tick(frames: int) -> None:
        for _ in range(frames):
            events.append((f"step {name}", count[0]))
            count[0] += 1

    def logged(frames: np.ndarray) -> dict[str, np.ndarray]:
        tick(1)
        return step(frames)

    def logged_chunk(frames: np.ndarray) -> dict[str, np.ndarray]:
        tick(len(frames))
        return step_chunk(frames)

    model.step = logged
    if step_chunk is not None:
        model.step_chunk = logged_chunk
    return model


def _run(n: int, reads_model: bool = False, chunk: int | None = None,
         monkeypatch: pytest.MonkeyPatch | None = None):
    if chunk is not None and monkeypatch is not None:
        monkeypatch.setattr(pipeline, "CHUNK_FRAMES", chunk)
    events: list[tuple[str, int]] = []
    models = [_logged(AFVNNModel(Params(width=SIDE, height=SIDE)), events, "afvnn"),
              _logged(LgmdModel(LgmdParams(width=SIDE, height=SIDE)), events, "lgmd")]
    infos = [RunInfo("mem", FPS, SIDE, SIDE, n, m.name, {}, ("frame", "time_s", *m.columns),
                     getattr(m, "debug_columns", ())) for m in models]
    sinks = [_Log(events, "afvnn", reads_model), _Log(events, "lgmd")]
    results = run_frames_multi(frames_from_arrays(drifting_square(n), FPS), infos, models,
                               [[sinks[0]], [sinks[1]]])
    return results, sinks, events


def test_chunks_give_the_rows_of_frame_by_frame_stepping(monkeypatch: pytest.MonkeyPatch) -> None:
    n = 2 * CHUNK_FRAMES + 5  # two whole chunks and a short one
    chunked, chunked_sinks, events = _run(n)
    # Each model stepped a whole chunk before the other started it.
    assert [e for e in events if e[0].startswith("step")][:2 * CHUNK_FRAMES] == (
        [("step afvnn", i) for i in range(CHUNK_FRAMES)]
        + [("step lgmd", i) for i in range(CHUNK_FRAMES)])
    single, single_sinks, _ = _run(n, chunk=1, monkeypatch=monkeypatch)
    for a, b in zip(chunked, single, strict=True):
        assert a.rows == b.rows and len(a.rows) == n
        assert [row[0] for row in a.rows] == list(range(n))
    for a, b in zip(chunked_sinks, single_sinks, strict=True):
        assert a.records == b.records
        assert [r["frame"] for r in a.records] == list(range(n))
    alarms = [row[single[0].columns.index("membrane_potential")] for row in single[0].rows]
    assert np.ptp(alarms) > 0  # the comparison is of outputs that move


def test_a_sink_reading_the_model_gets_each_frame_before_the_next_step() -> None:
    _, _, events = _run(CHUNK_FRAMES + 3, reads_model=True)
    afvnn = [e for e in events if e[0].endswith("afvnn")]
    assert afvnn[:6] == [("step afvnn", 0), ("write afvnn", 0), ("step afvnn", 1),
                         ("write afvnn", 1), ("step afvnn", 2), ("write afvnn", 2)]


def test_a_live_feed_steps_and_writes_frame_by_frame() -> None:
    events: list[tuple[str, int]] = []
    model = _logged(AFVNNModel(Params(width=SIDE, height=SIDE)), events, "afvnn")
    sink = _Log(events, "afvnn")
    images = drifting_square(CHUNK_FRAMES + 3)
    # Room for every frame, so that a loaded machine's stall drops none: what is tested
    # is the order of steps and writes, not the pace (once flaky at the default depth).
    (result,) = run_live(paced(images, 100.0), [model], [[sink]], fps=FPS,
                         depth=len(images))
    assert len(result.rows) == CHUNK_FRAMES + 3 and result.dropped == 0
    assert events[:4] == [("step afvnn", 0), ("write afvnn", 0), ("step afvnn", 1),
                          ("write afvnn", 1)]
