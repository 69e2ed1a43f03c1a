"""The second and further models of a pass, stepped in a forked child process.

A file's frames step in chunks of 16 (:data:`afvnn_cli.pipeline.CHUNK_FRAMES`),
each model over the whole chunk in turn. With two models on two cores the second
core did little beside the decoder process (~45 us a frame of 128x128) while the
first stepped AFVNN (~190 us) and then LGMD (~65 us). Here the other models live
in a child forked at the start of the pass: per chunk the parent writes the
chunk's gray frames (one ``(T, H, W)`` uint8 message) to a pipe, steps the first
model meanwhile, and then reads the child's rows of the chunk, the same Python
values :func:`step_columns` gives in-process (pickled: ints stay ints, every
float keeps its bits), debug columns included (docs/performance.md, round 9).

The child steps only what it is sent and answers every chunk before the next
comes, so it never gets ahead of the parent. It ignores Ctrl-C (the parent's
first Ctrl-C waits for the chunk's end, as in-process), dies with its parent,
and is killed and reaped when the pass ends, however it ends. A child that
fails (killed, an error in a model) ends the pass with :class:`ModelProcessError`
after the chunks already stored: never a hang, never rows of another model.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import pickle
import signal
import struct
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from afvnn_cli.decoder_process import core_free
from afvnn_cli.errors import EXIT_PROCESSING, AfvnnError
from afvnn_cli.processes import detach_child, read_into, start_method, write_all

#: A chunk's frames: (frames, height, width), then the uint8 pixels.
_CHUNK = struct.Struct("<III")
#: The child's answer: (kind, payload bytes), then the pickled payload.
_ANSWER = struct.Struct("<II")
_ROWS, _FAILED = 0, 1
#: Bytes a pipe may hold: a chunk of 16 frames of 128x128 (256 KiB) goes in one write.
_PIPE_BYTES = 1 << 20


class ModelProcessError(AfvnnError):
    """The process stepping the second and further models stopped during a pass.

    The outputs hold the frames every model stepped before it (exit 1, as a
    damaged video).
    """

    exit_code = EXIT_PROCESSING


def available() -> bool:
    """Whether a models' process can be forked here and would pay.

    Forking must be safe (:func:`~afvnn_cli.processes.start_method`: Linux, one
    thread in this process), and a core must be free
    (:func:`~afvnn_cli.decoder_process.core_free`): where every other core is
    busy the child's steps come out of the parent's time, plus the hand-overs.
    """
    return start_method() == "fork" and core_free()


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
    """A forked process stepping ``models`` (each with its ``outputs``) a chunk at a time."""

    #: Children forked by this process so far (the benchmark counts the runs using one).
    forked = 0

    def __init__(self, models: Sequence[Any], outputs: Sequence[Sequence[str]],
                 chunked: bool) -> None:
        self.names = ",".join(getattr(m, "name", type(m).__name__) for m in models)
        to_child, from_parent = os.pipe()[::-1]
        try:
            from_child, to_parent = os.pipe()
        except OSError:
            os.close(to_child)
            os.close(from_parent)
            raise
        for fd in (to_child, to_parent):
            with contextlib.suppress(OSError, AttributeError):  # Linux only; 64 KiB works too
                fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, _PIPE_BYTES)
        parent = os.getpid()
        # Ctrl-C ignored over the fork: the child starts ignoring it, and the parent's
        # own handler (between_frames) comes back before any step.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            with warnings.catch_warnings():
                # Python 3.12 warns of OpenBLAS's and OpenCV's idle pools' threads;
                # available() made sure that no Python thread holds a lock.
                warnings.simplefilter("ignore", DeprecationWarning)
                pid = os.fork()
            if pid == 0:
                _serve(parent, from_parent, to_parent, models, outputs, chunked)
        except BaseException:
            for fd in (to_child, from_parent, from_child, to_parent):
                os.close(fd)
            raise
        finally:
            signal.signal(signal.SIGINT, previous)
        os.close(from_parent)
        os.close(to_parent)
        LaneChild.forked += 1
        self.pid, self.to_child, self.from_child = pid, to_child, from_child

    def send(self, frames: np.ndarray) -> None:
        """Hand the child a chunk's gray frames ``(T, H, W)`` uint8."""
        try:
            write_all(self.to_child, _CHUNK.pack(*frames.shape),
                       np.ascontiguousarray(frames))
        except OSError:  # a broken pipe: the child is gone
            raise self._failed(None) from None

    def receive(self) -> list[list[list[Any]]]:
        """The child's answer to the last chunk: per model, its outputs' columns."""
        header = bytearray(_ANSWER.size)
        if read_into(self.from_child, header) < len(header):
            raise self._failed(None)
        kind, size = _ANSWER.unpack(header)
        payload = bytearray(size)
        if read_into(self.from_child, payload) < size:
            raise self._failed(None)
        if kind != _ROWS:
            raise self._failed(payload.decode("utf-8", "replace"))
        return pickle.loads(payload)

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
        """Kill and reap the child; close the pipes."""
        for fd in (self.to_child, self.from_child):
            with contextlib.suppress(OSError):
                os.close(fd)
        if self.pid:
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGKILL)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(self.pid, 0)
            self.pid = 0


def _serve(parent: int, read: int, write: int,
           models: Sequence[Any], outputs: Sequence[Sequence[str]], chunked: bool) -> None:
    """The child: step every chunk it is sent, answer, exit. Never returns into the parent."""
    code = 1
    try:
        detach_child(parent, read, write)
        header = bytearray(_CHUNK.size)
        while read_into(read, header) == len(header):
            shape = _CHUNK.unpack(header)
            frames = np.empty(shape, np.uint8)
            if read_into(read, frames) < frames.nbytes:
                break
            try:
                answer = pickle.dumps([step_columns(m, keys, frames, chunked)
                                       for m, keys in zip(models, outputs, strict=True)],
                                      pickle.HIGHEST_PROTOCOL)
                kind = _ROWS
            except Exception as exc:  # the parent says it in one line and stops
                answer, kind = f"{type(exc).__name__}: {exc}".encode(), _FAILED
            write_all(write, _ANSWER.pack(kind, len(answer)), answer)
            if kind == _FAILED:
                break
        code = 0
    except BaseException:  # a broken pipe (the parent went), anything: the parent reports it
        pass
    finally:
        os._exit(code)
