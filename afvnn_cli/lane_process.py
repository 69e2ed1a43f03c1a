"""The second and further models of a pass, stepped in a forked child that also decodes.

A file's frames step in chunks of 16 (:data:`afvnn_cli.pipeline.CHUNK_FRAMES`),
each model over the whole chunk in turn. With two models on two cores the second
core did little beside the decoder process (~45 us a frame of 128x128) while the
first stepped AFVNN (~190 us) and then LGMD (~65 us). Here a child forked at the
start of the pass opens the same video, decodes it with the same code
(:class:`~afvnn_cli.video.VideoSource`, gray at the models' size) and steps the
other models over each chunk; it writes the chunk's frames and the models' rows
to a pipe, one message a chunk. The rows are the Python values
:func:`step_columns` gives in-process (pickled: ints stay ints, every float keeps
its bits), debug columns included. The parent steps the first model over the
frames and stores both (docs/performance.md, round 9): two processes, one a core.

The child runs ahead as far as the pipe lets it. A damaged video's error comes
over the pipe after the frames before it, as decoding here would raise it. The
child ignores Ctrl-C (the parent's first Ctrl-C waits for the chunk's end, as
in-process), dies with its parent, and is killed and reaped when the pass ends,
however it ends. A child that fails (killed, an error in a model) ends the pass
with :class:`ModelProcessError` after the chunks already stepped: never a hang,
never rows of other frames. Like the decoder process, it needs a regular file.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import struct
from collections import deque
from collections.abc import Callable, Generator, Sequence
from typing import Any

import numpy as np

from afvnn_cli.decoder_process import core_free
from afvnn_cli.errors import EXIT_PROCESSING, AfvnnError, VideoError, VideoTruncatedError
from afvnn_cli.processes import fork_writer, read_into, reap, start_method, write_all
from afvnn_cli.video import Frame, VideoSource

#: Message kinds: a chunk (frames, then the models' pickled columns), the video's end,
#: a video error (its class name and text), a model's failure (its text).
_CHUNK, _END, _VIDEO_ERROR, _FAILED = 0, 1, 2, 3
#: (kind, frames, payload bytes after the frames) before every message.
_HEADER = struct.Struct("<III")
_VIDEO_ERRORS: dict[str, type[Exception]] = {"VideoError": VideoError,
                                             "VideoTruncatedError": VideoTruncatedError}
#: Bytes a pipe may hold: a few chunks of 16 frames of 128x128 (256 KiB each).
_PIPE_BYTES = 1 << 20


class ModelProcessError(AfvnnError):
    """The process stepping the second and further models stopped during a pass.

    The outputs hold the frames every model stepped before it (exit 1, as a
    damaged video).
    """

    exit_code = EXIT_PROCESSING


def available(source: object) -> bool:
    """Whether a models' process can decode ``source`` and would pay.

    ``source`` must be a regular file (the child opens it again); forking must be
    safe (:func:`~afvnn_cli.processes.start_method`: Linux, one thread in this
    process); and a core must be free (:func:`~afvnn_cli.decoder_process.core_free`):
    where every other core is busy the child's work comes out of the parent's time.
    """
    return (isinstance(source, str) and os.path.isfile(source)
            and start_method() == "fork" and core_free())


def step_columns(model: Any, outputs: Sequence[str], frames: np.ndarray,
                 chunked: bool) -> list[list[Any]]:
    """Step ``model`` over ``frames`` ``(T, H, W)``; the ``outputs`` as lists of Python scalars.

    ``chunked``: with the model's own ``step_chunk`` where it has one, else frame
    by frame, as :func:`afvnn_cli.pipeline._step_chunk` steps it.
    """
    step_chunk = getattr(model, "step_chunk", None) if chunked else None
    if step_chunk is not None:
        out = step_chunk(frames)
        return [out[k].tolist() for k in outputs]
    outs = [model.step(image[None]) for image in frames]
    return [[o[k].item() for o in outs] for k in outputs]


class LaneChild:
    """A forked process decoding a video and stepping ``models`` over it, ``chunk`` frames a time.

    :meth:`frames` yields the frames as they come; :meth:`receive` then gives the
    models' columns of the chunk just yielded.
    """

    #: Children forked by this process so far (the benchmark counts the runs using one).
    forked = 0

    def __init__(self, open_video: Callable[[], VideoSource], models: Sequence[Any],
                 outputs: Sequence[Sequence[str]], chunk: int) -> None:
        self.names = ",".join(getattr(m, "name", type(m).__name__) for m in models)
        self.waiting: deque[tuple[int, int, list[list[list[Any]]]]] = deque()
        # Ctrl-C ignored over the fork: the child starts ignoring it, and the parent's
        # own handler (between_frames) comes back before any step.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            pid, read = fork_writer(
                lambda write: _serve(write, open_video(), models, outputs, chunk), _PIPE_BYTES)
        finally:
            signal.signal(signal.SIGINT, previous)
        LaneChild.forked += 1
        self.pid, self.fd = pid, read

    def frames(self, video: VideoSource) -> Generator[Frame, None, None]:
        """The frames of ``video`` as the child decoded them; then its video's error.

        Raises
        ------
        VideoError, VideoTruncatedError
            As ``video`` would, with the same message, after the same frames.
        ModelProcessError
            The child stopped before the video's end.
        """
        height, width = video.size[1], video.size[0]
        index = 0
        header = bytearray(_HEADER.size)
        while True:
            if read_into(self.fd, header) < len(header):
                raise self._failed(None)
            kind, count, size = _HEADER.unpack(header)
            images = np.empty((count, height, width), np.uint8)
            payload = bytearray(size)
            if read_into(self.fd, images) < images.nbytes or read_into(self.fd, payload) < size:
                raise self._failed(None)
            if kind == _END:
                return
            text = payload.decode("utf-8", "replace")
            if kind == _VIDEO_ERROR:
                name, _, message = text.partition("\n")
                raise _VIDEO_ERRORS.get(name, VideoError)(message)
            if kind != _CHUNK:
                raise self._failed(text)
            self.waiting.append((index, count, pickle.loads(payload)))
            for image in images:
                yield Frame(index, video.time_of(index), image)
                index += 1

    def receive(self, first: int, count: int) -> list[list[list[Any]]]:
        """Per model, its outputs' columns over frames ``first`` to ``first + count - 1``."""
        if not self.waiting or self.waiting[0][:2] != (first, count):
            raise ModelProcessError(f"the process stepping {self.names} sent the rows of "
                                    "other frames than those stepped here")
        return self.waiting.popleft()[2]

    def _failed(self, why: str | None) -> ModelProcessError:
        if why is None:
            with contextlib.suppress(ChildProcessError):
                _, status = os.waitpid(self.pid, 0)
                self.pid = 0
                why = (f"killed by signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status)
                       else f"exit status {os.WEXITSTATUS(status)}")
        return ModelProcessError(f"the process stepping {self.names} stopped ({why}); "
                                 "outputs hold the frames every model stepped before it")

    def close(self) -> None:
        """Kill and reap the child; close the pipe."""
        with contextlib.suppress(OSError):
            os.close(self.fd)
        if self.pid:
            reap(self.pid)
            self.pid = 0


def _serve(write: int, video: VideoSource, models: Sequence[Any],
           outputs: Sequence[Sequence[str]], chunk: int) -> int:
    """The child's work: decode, step, send; the exit code (1: a model failed)."""
    width, height = video.size
    frames = np.empty((chunk, height, width), np.uint8)
    count = 0

    def flush() -> bool:
        """Send the chunk so far; False if a model failed (said to the parent)."""
        nonlocal count
        try:
            answer = pickle.dumps([step_columns(m, keys, frames[:count], chunked=True)
                                   for m, keys in zip(models, outputs, strict=True)],
                                  pickle.HIGHEST_PROTOCOL)
        except Exception as exc:  # the parent says it in one line and stops
            message = f"{type(exc).__name__}: {exc}".encode()
            write_all(write, _HEADER.pack(_FAILED, 0, len(message)), message)
            return False
        write_all(write, _HEADER.pack(_CHUNK, count, len(answer)), frames[:count], answer)
        count = 0
        return True

    try:
        for frame in video:
            frames[count] = frame.gray
            count += 1
            if count == chunk and not flush():
                return 1
    except (VideoError, VideoTruncatedError) as exc:
        if count and not flush():
            return 1
        message = f"{type(exc).__name__}\n{exc}".encode()
        write_all(write, _HEADER.pack(_VIDEO_ERROR, 0, len(message)), message)
        return 0
    if count and not flush():
        return 1
    write_all(write, _HEADER.pack(_END, 0, 0))
    return 0
