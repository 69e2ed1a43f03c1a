"""Run one setting over many in-memory clips, on a pool of processes that hold the frames.

The clips are handed to the workers once, when the pool starts (inherited by
fork on Linux, pickled once per worker otherwise); a trial then sends only the
parameter table and the clip indices, and gets back each clip's alarm regions.
The model runs frame by frame exactly as in ``afvnn batch``
(:func:`afvnn_cli.pipeline.run_frames_multi` feeds it ``frame[None]`` of the same
uint8 frames), so the regions are the ones ``afvnn batch`` finds.
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Sequence
from typing import Any

import cv2
import numpy as np

from afvnn_cli.evaluation.metrics import VideoScore, score_video
from afvnn_cli.executors import sigint_ignored, start_method
from afvnn_cli.models import make_model
from afvnn_cli.models.base import tell_frame_rate
from afvnn_cli.regions import regions_from_flags
from afvnn_cli.tuning.clips import Clip, Region

_clips: Sequence[Clip] = ()


def alarm_regions(model: str, params: Any, frames: np.ndarray,
                  fps: float | None) -> list[Region]:
    """Collision regions of ``model`` with table ``params`` over ``frames`` ``(N, H, W)``.

    ``fps`` is the clip's frame rate, given to the model as the pipeline gives it
    (a model whose windows run in seconds needs it).
    """
    m = make_model(model, params)
    tell_frame_rate(m, fps)
    flags = np.empty(len(frames), dtype=bool)
    for i, frame in enumerate(frames):
        flags[i] = m.step(frame[None])["alarm"][0]
    return regions_from_flags(flags)


def _init(clips: Sequence[Clip]) -> None:
    global _clips
    import signal

    cv2.setNumThreads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _clips = clips


def _run(args: tuple[str, Any, int]) -> list[Region]:
    model, params, index = args
    clip = _clips[index]
    return alarm_regions(model, params, clip.frames, clip.fps)


class Evaluator:
    """Score a setting on a subset of ``clips``; ``jobs > 1`` runs the clips on a pool.

    Use as a context manager (the pool is closed on exit). Results do not depend
    on ``jobs``: each clip runs whole in one process, and the results come back
    in the order asked.
    """

    def __init__(self, clips: Sequence[Clip], model: str, tolerance: int, jobs: int = 1):
        self.clips = list(clips)
        self.model = model
        self.tolerance = tolerance
        self.pool: Any = None
        if jobs > 1 and len(self.clips) > 1:
            ctx = mp.get_context(start_method())
            previous = cv2.getNumThreads()
            # A forked child that resizes an inherited OpenCV pool hangs: fork with one thread.
            cv2.setNumThreads(1)
            try:
                with sigint_ignored():
                    self.pool = ctx.Pool(min(jobs, len(self.clips)), _init, (self.clips,))
            finally:
                cv2.setNumThreads(previous)

    def regions(self, params: Any, indices: Sequence[int]) -> list[list[Region]]:
        """The alarm regions of each clip of ``indices``, in that order."""
        if self.pool is None:
            return [alarm_regions(self.model, params, self.clips[i].frames, self.clips[i].fps)
                    for i in indices]
        # Longest clips first, so that no worker is left with a long one at the end.
        order = sorted(indices, key=lambda i: -len(self.clips[i].frames))
        done = dict(zip(order, self.pool.map(_run, [(self.model, params, i) for i in order],
                                             chunksize=1), strict=True))
        return [done[i] for i in indices]

    def scores(self, params: Any, indices: Sequence[int]) -> list[VideoScore]:
        """Each clip of ``indices`` scored as ``afvnn batch --tolerance`` scores it."""
        return [score_video(list(self.clips[i].truth), regions, len(self.clips[i].frames),
                            self.clips[i].fps, self.tolerance)
                for i, regions in zip(indices, self.regions(params, indices), strict=True)]

    def close(self) -> None:
        if self.pool is not None:
            self.pool.terminate()
            self.pool.join()
            self.pool = None

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
