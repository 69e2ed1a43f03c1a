"""A video's frames decoded in a forked child process, for small frames.

Decoding a 128x128 frame takes ~45 us, a quarter of an AFVNN step, but done on
the models' thread it evicts the model's data from the core's caches, and done
on a reader thread it costs more in GIL hand-overs than it saves
(docs/performance.md, rounds 5 and 7). A child process shares neither the GIL
nor the core: it opens the same video, decodes from the first frame with the
same code (:class:`~afvnn_cli.video.VideoSource`), and writes the gray frames at
the models' size, a batch at a time, to a pipe; the parent reads a batch with
one or two system calls.

The child is only an accelerator. :func:`relay` decodes on the caller's thread
until the child is ahead, then takes the child's frames; if the child fails
(killed, an unexpected error), the caller's own decoder, paused where it was,
catches up and goes on. The frames are the same either way. The child exits
when the pipe's reader is gone (it writes into a broken pipe), when its parent
dies (``PR_SET_PDEATHSIG``), and is killed when :func:`relay` ends, however it
ends. Like the rest of the video layer, this knows nothing of the model.
"""

from __future__ import annotations

import os
import select
import struct
from collections.abc import Callable, Generator, Iterator

import numpy as np

from afvnn_cli.errors import VideoError, VideoTruncatedError
from afvnn_cli.processes import fork_writer, read_into, reap, start_method, write_all
from afvnn_cli.video import Frame, VideoSource

#: Message kinds on the pipe: a batch of frames, the video's end, a video error.
_FRAMES, _END, _ERROR = 0, 1, 2
#: (kind, payload bytes) before every message.
_HEADER = struct.Struct("<II")
#: The errors the child reports as such; the parent raises them with the same text.
_ERRORS: dict[str, type[Exception]] = {"VideoError": VideoError,
                                       "VideoTruncatedError": VideoTruncatedError}
#: Bytes a pipe may hold: two batches in flight, so the child rarely waits.
_PIPE_BYTES = 1 << 20
#: Gray bytes the child sends at once: 32 frames of 128x128.
_BATCH_BYTES = 1 << 19


def available(source: object) -> bool:
    """Whether a decoder process can decode ``source`` and would pay.

    ``source`` must be a regular file: the child opens the video again, which a
    pipe or a device would not survive. Forking must be safe: a child forked while
    another thread holds a lock could wait on it forever
    (:func:`~afvnn_cli.processes.start_method`: Linux, one thread), and a spawned
    one would spend ~0.3 s importing afvnn, half of what 3,000 small frames take.
    And a core must be free: where other processes keep every other core busy,
    the child takes its time from the models (docs/performance.md).
    """
    return (isinstance(source, str) and os.path.isfile(source)
            and start_method() == "fork" and core_free())


def core_free(samples: int = 3) -> bool:
    """Whether fewer tasks want a core than there are cores, this process included.

    ``/proc/loadavg``'s fourth field counts the tasks running or ready to run at
    this instant; the least of a few readings (~20 us each) leaves out a task that
    only passed by. True where the count cannot be read.
    """
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    try:
        running = min(_runnable() for _ in range(samples))
    except (OSError, ValueError, IndexError):
        return True
    return running < (cores or 1)


def _runnable() -> int:
    with open("/proc/loadavg", encoding="ascii") as f:
        return int(f.read().split()[3].split("/")[0])


def relay(video: VideoSource, open_video: Callable[[], VideoSource]
          ) -> Generator[Frame, None, None]:
    """The frames of ``video`` (in gray), decoded by a child process once it is ahead.

    Parameters
    ----------
    video
        The video, opened here: it decodes the first frames, until the child is
        ahead, and all the rest should the child fail. Released when this ends.
    open_video
        Opens the same video anew (in the child), at the same size, in gray.

    Raises
    ------
    VideoError, VideoTruncatedError
        As ``video`` would, with the same message, after the same frames.
    """
    local = video.frames(video.images())
    try:
        child = _Child(open_video, (video.size[1], video.size[0]))
    except OSError:  # no process to be had (a limit on processes, memory): decode here
        yield from local
        return
    index = 0  # the next frame to yield
    try:
        while not child.ahead(index):
            frame = next(local, None)
            if frame is None:
                return
            yield frame
            index += 1
        paused = index  # where ``local`` stopped
        for image in child.frames(index):
            yield Frame(index, video.time_of(index), image)
            index += 1
        if child.failed:
            # The child stopped before the video's end or error: catch up here and go on.
            for _ in range(index - paused):
                next(local)
            yield from local
    finally:
        child.close()
        local.close()


class _Child:
    """The decoder process and the parent's end of its pipe."""

    def __init__(self, open_video: Callable[[], VideoSource], shape: tuple[int, int]) -> None:
        self.shape = shape  # (height, width) of a frame
        self.received = 0  # frames read from the pipe, kept or skipped
        self.waiting: list[np.ndarray] = []
        self.ended = self.failed = False
        self.error: Exception | None = None
        # The child decodes, sends, exits; should it fail, the parent decodes on.
        pid, read = fork_writer(lambda write: _send_frames(write, open_video()), _PIPE_BYTES)
        self.pid, self.fd = pid, read
        self.poll = select.poll()
        self.poll.register(read, select.POLLIN)

    @property
    def done(self) -> bool:
        """Nothing more will come: the video's end or error was read, or the child failed."""
        return self.ended or self.failed or self.error is not None

    def ahead(self, index: int) -> bool:
        """Whether the child has sent frame ``index``; reads only what already waits.

        A child done before frame ``index`` (the video's end or error met here
        first, or a failure) counts as failed: the caller decodes on.
        """
        while not self.waiting and not self.done and self.poll.poll(0):
            self._read(index)
        if self.done and not self.waiting:
            self.failed = True
        return bool(self.waiting)

    def frames(self, index: int) -> Iterator[np.ndarray]:
        """The child's frames from ``index`` on, as they come; then its video's error.

        Ends early, with :attr:`failed` set, if the child stops without either.
        """
        while True:
            yield from self.waiting
            index += len(self.waiting)
            self.waiting = []
            if self.error is not None:
                raise self.error
            if self.done:
                return
            self._read(index)

    def _read(self, index: int) -> None:
        """Read one message; keep its frames from ``index`` on."""
        header = bytearray(_HEADER.size)
        if read_into(self.fd, header) < len(header):
            self.failed = True
            return
        kind, size = _HEADER.unpack(header)
        payload = np.empty(size, np.uint8)
        if read_into(self.fd, payload) < size:
            self.failed = True
        elif kind == _FRAMES:
            batch = payload.reshape(-1, *self.shape)
            self.waiting.extend(batch[max(0, index - self.received):])
            self.received += len(batch)
        elif kind == _END:
            self.ended = True
        else:
            name, _, message = payload.tobytes().decode("utf-8", "replace").partition("\n")
            if name in _ERRORS:
                self.error = _ERRORS[name](message)
            else:
                self.failed = True

    def close(self) -> None:
        os.close(self.fd)
        reap(self.pid)


def _send_frames(write: int, video: VideoSource) -> int:
    """The child's work: ``video``'s frames in batches, then its end or error; exit 0."""
    width, height = video.size
    batch = np.empty((max(1, _BATCH_BYTES // (width * height)), height, width), np.uint8)
    count = 0

    def flush() -> None:
        nonlocal count
        write_all(write, _HEADER.pack(_FRAMES, count * width * height), batch[:count])
        count = 0

    try:
        for frame in video:
            batch[count] = frame.gray
            count += 1
            if count == len(batch):
                flush()
    except (VideoError, VideoTruncatedError) as exc:
        flush()
        message = f"{type(exc).__name__}\n{exc}".encode()
        write_all(write, _HEADER.pack(_ERROR, len(message)) + message)
        return 0
    flush()
    write_all(write, _HEADER.pack(_END, 0))
    return 0
