"""Child processes that must not outlive this one, and when forking one is safe.

Shared by the batch's process pool (:mod:`afvnn_cli.executors`), the tuner's
evaluator and the decoder process (:mod:`afvnn_cli.decoder_process`).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time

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
