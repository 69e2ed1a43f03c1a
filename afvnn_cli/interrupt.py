"""Ctrl-C at frame boundaries, so that a run never stops halfway through writing a frame."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterable, Iterator
from types import FrameType
from typing import TypeVar

T = TypeVar("T")


def between_frames(frames: Iterable[T]) -> Iterator[T]:
    """Yield ``frames``; a Ctrl-C meanwhile raises KeyboardInterrupt before the next frame.

    While the caller processes a frame (every model steps, every sink writes it)
    the first SIGINT is only noted, so that all outputs hold the same frames and
    no writer is left mid-record; KeyboardInterrupt is raised when the caller asks
    for the next frame, or at the end if the SIGINT came during the last one. A
    second SIGINT raises at once, for a source that blocks (a stalled stream).

    Outside the main thread, or when SIGINT does not raise KeyboardInterrupt
    (ignored in batch workers, or a handler of the caller's), the frames pass
    through untouched. The previous handler is restored when the iteration ends.
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield from frames
        return
    pending = False

    def note(signum: int, frame: FrameType | None) -> None:
        nonlocal pending
        if pending:
            raise KeyboardInterrupt
        pending = True

    previous = signal.signal(signal.SIGINT, note)
    try:
        for item in frames:
            yield item
            if pending:
                raise KeyboardInterrupt
        if pending:
            raise KeyboardInterrupt
    finally:
        signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def held_until_done() -> Iterator[None]:
    """Hold a Ctrl-C until the block has finished, then raise KeyboardInterrupt.

    For work that must not stop halfway: a writer opening its output creates a
    temporary file before the caller holds the writer, so a KeyboardInterrupt in
    between would leave the file where no abort can reach it. Passes through where
    :func:`between_frames` would (outside the main thread, or with a handler of the
    caller's).
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    pending = False

    def note(signum: int, frame: FrameType | None) -> None:
        nonlocal pending
        pending = True

    previous = signal.signal(signal.SIGINT, note)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if pending:
        raise KeyboardInterrupt
