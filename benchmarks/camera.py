"""A simulated camera: images delivered at a fixed rate, each delivery time recorded.

Used by the live case of benchmarks/bench.py and by tests/test_live.py.
"""

from __future__ import annotations

import time
from collections.abc import Generator, Iterable

import numpy as np


def paced(images: Iterable[np.ndarray], fps: float,
          delivered: dict[int, float] | None = None) -> Generator[np.ndarray, None, None]:
    """Yield ``images`` at ``fps``, on schedule whether or not the caller keeps up.

    ``delivered``, when given, receives each image's ``time.perf_counter()`` at
    delivery, by frame number: where its latency starts.
    """
    interval = 1.0 / fps
    start = time.perf_counter()
    for index, image in enumerate(images):
        delay = start + index * interval - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        if delivered is not None:
            delivered[index] = time.perf_counter()
        yield image
