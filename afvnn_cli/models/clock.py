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

    Examples
    --------
    >>> clock = NetworkClock(every=2, repeat_threshold=0.0)
    >>> still = np.zeros((1, 4, 4), np.uint8)
    >>> [clock.ticks(still) for _ in range(5)]
    [True, False, True, False, True]
    """

    def __init__(self, every: int, repeat_threshold: float):
        if every < 1:
            raise ValueError(f"every must be >= 1, got {every}")
        self.every, self.repeat_threshold = every, repeat_threshold
        self._count = 0
        self._seen: np.ndarray | None = None

    def ticks(self, frames: np.ndarray) -> bool:
        """Whether the network should step on ``frames`` ``(B, H, W)``."""
        index, self._count = self._count, self._count + 1
        if index % self.every:
            return False
        if self.repeat_threshold > 0:
            if self._seen is not None and self._repeats(frames):
                return False
            self._seen = frames.copy()
        return True

    def _repeats(self, frames: np.ndarray) -> bool:
        assert self._seen is not None
        if self._seen.shape != frames.shape:
            return False
        for now, seen in zip(frames, self._seen, strict=True):
            if cv2.norm(now, seen, cv2.NORM_L1) / now.size >= self.repeat_threshold:
                return False
        return True
