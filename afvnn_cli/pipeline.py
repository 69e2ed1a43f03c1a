"""One pass over a video: frames -> model -> records -> sinks.

This is the only place where video input, the model and the writers meet.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from afvnn_cli.errors import OutputError, VideoTruncatedError
from afvnn_cli.models import make_model
from afvnn_cli.params import Params
from afvnn_cli.regions import regions_from_flags
from afvnn_cli.version import __version__
from afvnn_cli.video import Frame, VideoSource
from afvnn_cli.writers.base import RunInfo, Sink

Progress = Callable[[int, "int | None"], None]


@dataclass
class RunResult:
    """What a run produced.

    ``table`` holds one row per processed frame with the CSV columns and the
    model's debug columns. ``partial`` is true when the run stopped early
    (``interrupted`` by Ctrl-C, or ``error`` set by a damaged video).
    """

    info: RunInfo
    table: pd.DataFrame
    seconds: float
    partial: bool = False
    interrupted: bool = False
    error: str | None = None
    regions: list[tuple[int, int]] = field(default_factory=list)

    @property
    def frames(self) -> int:
        return len(self.table)


def _columns(model: Any) -> tuple[str, ...]:
    return ("frame", "time_s", *model.columns)


def run_frames(
    frames: Iterable[Frame],
    info: RunInfo,
    model: Any,
    sinks: Sequence[Sink] = (),
    progress: Progress | None = None,
) -> RunResult:
    """Drive ``model`` with ``frames`` and feed every record to ``sinks``.

    Sinks are opened before the first frame and closed after the last. On Ctrl-C
    or a damaged video they are closed with ``partial=True`` so that the frames
    already processed are kept; on any other failure they are aborted.
    """
    keys = (*info.columns, *info.debug_columns)
    store: dict[str, list[Any]] = {k: [] for k in keys}
    interrupted, error = False, None
    start = time.perf_counter()
    opened: list[Sink] = []
    try:
        for sink in sinks:
            sink.open(info)
            opened.append(sink)
        try:
            for frame in frames:
                out = model.step(frame.gray[None])
                record: dict[str, Any] = {"frame": frame.index, "time_s": frame.time_s}
                for k in keys[2:]:
                    record[k] = out[k][0].item()
                for k in keys:
                    store[k].append(record[k])
                for sink in opened:
                    sink.write(record, frame.gray)
                if progress is not None:
                    progress(frame.index + 1, info.frame_count)
        except KeyboardInterrupt:
            interrupted = True
        except VideoTruncatedError as exc:
            error = str(exc)
        partial = interrupted or error is not None
        for sink in opened:
            sink.close(partial=partial)
    except BaseException as exc:
        for sink in opened:
            sink.abort()
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write output: {exc.strerror or exc}") from None
        raise
    table = pd.DataFrame(store, columns=list(keys))
    return RunResult(
        info=info,
        table=table,
        seconds=time.perf_counter() - start,
        partial=partial,
        interrupted=interrupted,
        error=error,
        regions=regions_from_flags(table["alarm"].to_numpy()) if "alarm" in table else [],
    )


def run(
    source: str | int | os.PathLike[str],
    params: Params | None = None,
    sinks: Sequence[Sink] = (),
    progress: Progress | None = None,
    model: str = "afvnn",
) -> RunResult:
    """Run collision detection over ``source`` (a path, camera index or URL)."""
    params = params or Params()
    m = make_model(model, params)
    video = VideoSource(source, (params.width, params.height))
    info = RunInfo(
        source=video.name,
        fps=video.fps,
        width=video.input_width,
        height=video.input_height,
        frame_count=video.frame_count,
        model=m.name,
        params=params.to_dict(),
        columns=_columns(m),
        debug_columns=m.debug_columns,
        version=__version__,
    )
    # Peek the first frame so that an empty video fails before any output is opened.
    it = iter(video)
    first = next(it)
    return run_frames(_chain(first, it), info, m, sinks, progress)


def _chain(first: Frame, rest: Iterable[Frame]) -> Iterable[Frame]:
    yield first
    yield from rest


def detect(source: str | int | os.PathLike[str], params: Params | None = None) -> pd.DataFrame:
    """Per-frame signals of the paper's system for a video, as a DataFrame.

    Columns: ``frame, time_s, membrane_potential, threshold, spike, direction_h,
    direction_v, direction_ok, spike_ok, alarm`` (the last four are 0/1: I_D, I_P
    and C of Eq. 15-17). Raises :class:`~afvnn_cli.errors.VideoError` when the
    source cannot be read.
    """
    result = run(source, params)
    if result.interrupted:
        raise KeyboardInterrupt
    return result.table[list(result.info.columns)].copy()


def frames_from_arrays(images: Iterable[np.ndarray], fps: float | None = None) -> Iterable[Frame]:
    """Wrap in-memory gray frames (already at model size) as :class:`Frame` objects."""
    for i, img in enumerate(images):
        yield Frame(i, i / fps if fps else float(i), img)
