"""Child processes that must not outlive this one, when forking one is safe, and a
helper child forked to write into a pipe.

Shared by the batch's process pool (:mod:`afvnn_cli.executors`), the tuner's
evaluator, the decoder process (:mod:`afvnn_cli.decoder_process`) and the models'
process (:mod:`afvnn_cli.lane_process`).
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import gc
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable
from typing import Any

#: Anything with the buffer protocol (bytes, bytearray, a contiguous NumPy array).
Buffer = Any

#: ``prctl`` option: the signal a Linux process gets when its parent dies.
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int | None = None) -> None:
    """Make this worker process exit as soon as its parent (pid ``parent``) is gone.

    A parent killed by SIGKILL (a CI timeout, the OOM killer) cannot stop its
    workers, and a worker left behind finishes its video and then waits forever.
    On Linux the kernel sends SIGKILL with the parent's death (``PR_SET_PDEATHSIG``);
    elsewhere a thread looks at the parent pid twice a second. ``parent`` None
    means the current parent.
    """
    parent = os.getppid() if parent is None else parent
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0:
                if os.getppid() != parent:  # it died before the prctl
                    os._exit(1)
                return
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="afvnn-parent-watch").start()


def detach_child(parent: int, *keep: int) -> None:
    """Make a freshly forked child (of ``parent``) a quiet helper that owns only ``keep``.

    Ctrl-C is the parent's to handle (the child goes when the parent closes its
    pipe or kills it); the child dies with its parent; ``gc`` is off (the parent's
    garbage has the parent's finalizers); and nothing of the parent's stays open
    but the descriptors ``keep``: not its terminal, nor an output a reader waits
    to see closed.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    gc.disable()
    die_with_parent(parent)
    null = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):
        os.dup2(null, fd)
    low = 3
    for fd in sorted(keep):
        os.closerange(low, fd)
        low = fd + 1
    os.closerange(low, os.sysconf("SC_OPEN_MAX"))


def fork_writer(work: Callable[[int], int], pipe_bytes: int) -> tuple[int, int]:
    """Fork a helper child that runs ``work(write_fd)`` into a new pipe; (its pid, read end).

    The child is detached (:func:`detach_child`: only the pipe's write end stays
    open) and exits with the code ``work`` returns, or 1 if anything is raised (a
    broken pipe: the parent went); it never returns into the parent's code. The
    pipe holds ``pipe_bytes`` where the system lets it set that (Linux). The caller
    must have made sure that forking is safe (:func:`start_method`).

    Raises
    ------
    OSError
        No pipe or no process to be had (a limit on them, memory); nothing is left open.
    """
    read, write = os.pipe()
    with contextlib.suppress(OSError, AttributeError):  # Linux only; 64 KiB works too
        fcntl.fcntl(write, fcntl.F_SETPIPE_SZ, pipe_bytes)
    parent = os.getpid()
    try:
        with warnings.catch_warnings():
            # Python 3.12 warns of the threads of OpenBLAS's and OpenCV's idle pools;
            # start_method() made sure that no Python thread holds a lock the child needs.
            warnings.simplefilter("ignore", DeprecationWarning)
            pid = os.fork()
    except BaseException:
        os.close(read)
        os.close(write)
        raise
    if pid == 0:
        code = 1
        try:
            detach_child(parent, write)
            code = work(write)
        except BaseException:  # the parent reads the pipe's end and reports it
            pass
        finally:
            os._exit(code)
    os.close(write)
    return pid, read


def reap(pid: int) -> None:
    """Kill child ``pid`` and wait for it, whether it still runs or is gone already."""
    with contextlib.suppress(ProcessLookupError):
        os.kill(pid, signal.SIGKILL)
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, 0)


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


def start_method() -> str:
    """``"fork"`` on Linux when this process runs one thread, else ``"spawn"``.

    A forked worker starts in milliseconds with afvnn already imported; a spawned
    one spends ~0.5 s importing it, which on two cores cost ``--jobs 2`` a third of
    its gain on 8 short videos (docs/performance.md). But a child forked while
    another thread holds a lock (a Dask client's, a GUI's) can wait on it forever,
    and on macOS fork is unsafe, on Windows missing.
    """
    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return "fork"
    return "spawn"


def read_into(fd: int, buffer: Buffer) -> int:
    """Fill ``buffer`` from ``fd``; the bytes read, fewer at the end of the pipe."""
    view = memoryview(buffer)
    if not view.nbytes:
        return 0
    view = view.cast("B")
    done = 0
    while done < len(view):
        got = os.readv(fd, [view[done:]])
        if got == 0:
            break
        done += got
    return done


def write_all(fd: int, *parts: Buffer) -> None:
    """Write every byte of ``parts`` to ``fd``, in as few system calls as it takes."""
    views = [memoryview(p).cast("B") for p in parts]
    while views:
        done = os.writev(fd, views)
        while views and done >= len(views[0]):
            done -= len(views[0])
            views.pop(0)
        if views and done:
            views[0] = views[0][done:]
