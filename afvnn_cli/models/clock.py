"""When the network steps: every frame (the paper), or on its own clock (ours).

Eq. (1)-(14) delay every quantity by one *frame*, so the correlator's speed tuning is
in pixels per frame: the same approach filmed at 60 fps moves half as far per frame and
the medulla answers it later (docs/model.md). Stepping the network at a fixed rate,
and not on frames that repeat the last one it saw (15 fps content in a 30 fps file),
keeps its time step a fixed time; between steps its outputs are held, and the
detection mechanism still runs on every frame.
"""

from __future__ import annotations

import cv2
import numpy as np


class NetworkClock:
    """Decide, frame by frame, whether the network steps.

    Parameters
    ----------
    every
        Step on every ``every``-th frame (1: every frame).
    repeat_threshold
        A frame whose mean absolute difference from the last frame the network saw is
        below this, in gray levels, repeats it and is skipped; 0 never skips.
        With several streams a frame is skipped only when every stream repeats.
    fps
        The source's frame rate, for :meth:`step_rate`.

    Examples
    --------
    >>> clock = NetworkClock(every=2, repeat_threshold=0.0)
    >>> still = np.zeros((1, 4, 4), np.uint8)
    >>> [clock.ticks(still) for _ in range(5)]
    [True, False, True, False, True]
    """

    #: Steps of motion that :meth:`step_rate` judges on.
    RATE_STEPS = 8
    #: A longer gap between two steps is a still scene, not a slow one (seconds).
    LONGEST_GAP = 0.15
    #: A gap is a rate conversion's only if the frame after it changed by this many times
    #: ``repeat_threshold``: in a slow scene the change creeps past the threshold instead.
    CLEAR_CHANGE = 5.0

    def __init__(self, every: int, repeat_threshold: float, fps: float = 30.0):
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        self.every, self.repeat_threshold, self.fps = every, repeat_threshold, fps
        self._count = 0
        self._seen: np.ndarray | None = None
        self._last_step: int | None = None
        self._gaps: list[int] = []

    def ticks(self, frames: np.ndarray) -> bool:
        """Whether the network should step on ``frames`` ``(B, H, W)``."""
        index, self._count = self._count, self._count + 1
        if index % self.every:
            return False
        gap = None if self._last_step is None else index - self._last_step
        if self.repeat_threshold > 0:
            change = None if self._seen is None else self._change(frames)
            if change is not None and change < self.repeat_threshold:
                return False
            self._seen = frames.copy()
            if change is not None and change < self.CLEAR_CHANGE * self.repeat_threshold:
                gap = self.every
        counted = len(self._gaps) < self.RATE_STEPS
        if counted and gap is not None and gap <= self.LONGEST_GAP * self.fps:
            self._gaps.append(gap)
        self._last_step = index
        return True

    def step_rate(self) -> float | None:
        """The rate the network steps at while the scene moves; None until it is known.

        The median gap between its first :attr:`RATE_STEPS` steps that are at most
        :attr:`LONGEST_GAP` apart: frames that repeat (a rate conversion) lengthen the
        gaps, a still stretch makes longer ones, which do not count. A gap after which
        the frame changed by less than :attr:`CLEAR_CHANGE` times ``repeat_threshold``
        counts as ``every``: the content moved too slowly to tell a frame from the last.

        Examples
        --------
        >>> clock = NetworkClock(every=1, repeat_threshold=0.2, fps=30.0)
        >>> frames = [np.full((1, 4, 4), 10 * (i // 2), np.uint8) for i in range(20)]
        >>> [clock.ticks(f) for f in frames[:4]]
        [True, False, True, False]
        >>> clock.step_rate() is None
        True
        >>> _ = [clock.ticks(f) for f in frames[4:]]
        >>> clock.step_rate()
        15.0
        """
        if len(self._gaps) < self.RATE_STEPS:
            return None
        return self.fps / float(np.median(self._gaps))

    def _change(self, frames: np.ndarray) -> float:
        """The largest mean |difference| of a stream from the last frame the network saw."""
        assert self._seen is not None
        if self._seen.shape != frames.shape:
            return float("inf")
        return max(cv2.norm(now, seen, cv2.NORM_L1) / now.size
                   for now, seen in zip(frames, self._seen, strict=True))
