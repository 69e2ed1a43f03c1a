"""Ctrl-C at frame boundaries, so that a run never stops halfway through writing a frame."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from types import FrameType
from typing import TypeVar

T = TypeVar("T")


@contextlib.contextmanager
def _sigint_held() -> Iterator[Callable[[], bool]]:
    """While the block runs, a first SIGINT is only noted and a second raises at once.

    Yields a callable that says whether a SIGINT was noted. The second raises
    KeyboardInterrupt at once, for a call that blocks (a stalled stream, an output
    FIFO that no reader has opened). Outside the main thread, or when SIGINT does
    not raise KeyboardInterrupt (ignored in batch workers, or a handler of the
    caller's), nothing changes and no SIGINT is ever noted. The previous handler
    is restored at the end.
    """
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield lambda: False
        return
    pending = False

    def note(signum: int, frame: FrameType | None) -> None:
        nonlocal pending
        if pending:
            raise KeyboardInterrupt
        pending = True

    previous = signal.signal(signal.SIGINT, note)
    try:
        yield lambda: pending
    finally:
        signal.signal(signal.SIGINT, previous)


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
    with _sigint_held() as pending:
        for item in frames:
            yield item
            if pending():
                raise KeyboardInterrupt
        if pending():
            raise KeyboardInterrupt


@contextlib.contextmanager
def held_until_done() -> Iterator[None]:
    """Hold a Ctrl-C until the block has finished, then raise KeyboardInterrupt.

    For work that must not stop halfway: a writer opening its output creates a
    temporary file before the caller holds the writer, so a KeyboardInterrupt in
    between would leave the file where no abort can reach it. As in
    :func:`between_frames`, a second Ctrl-C raises at once (an output FIFO waits
    in its open until a reader comes), and outside the main thread or with a
    handler of the caller's nothing is held.
    """
    with _sigint_held() as pending:
        yield
    if pending():
        raise KeyboardInterrupt
