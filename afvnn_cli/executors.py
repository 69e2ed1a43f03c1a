"""Where the batch's per-video worker runs: a local process pool, or a Dask cluster.

Both executors run :func:`afvnn_cli.batch.evaluate_video` once per video and
yield its result (one :class:`~afvnn_cli.batch.VideoResult` per model) as each
video finishes, so the reports do not depend on the executor. A worker that
dies turns its video into error rows; the batch goes on.

``dask`` needs the optional ``distributed`` package (``pip install 'afvnn[dask]'``).
Its workers open the videos and write the outputs by path: on a cluster of
several machines those paths must be on storage every worker sees.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing as mp
import os
import queue
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any, Protocol

import cv2

from afvnn_cli import batch
from afvnn_cli.batch import Progress, VideoResult, VideoTask, evaluate_video, failed
from afvnn_cli.errors import AfvnnError
from afvnn_cli.processes import die_with_parent, start_method

EXECUTORS = ("local", "dask")
DASK_EXTRA = "pip install 'afvnn[dask]'"
# Seconds to wait for an existing Dask scheduler before giving up.
_CONNECT_TIMEOUT = "10s"
_progress_queue: Any = None


class Results(Protocol):
    """Each video's results as it finishes; ``close()`` stops what has not run yet."""

    def __iter__(self) -> Iterator[list[VideoResult]]: ...

    def __next__(self) -> list[VideoResult]: ...

    def close(self) -> None: ...


class ExecutorError(AfvnnError):
    """The executor cannot start: a missing optional package, an unreachable scheduler."""


def run_tasks(tasks: Sequence[VideoTask], jobs: int, progress: Progress | None = None,
              executor: str = "local", scheduler: str | None = None,
              dashboard: bool = False, announce: Callable[[str], None] | None = None) -> Results:
    """Yield each video's results as it finishes, on the chosen executor.

    On Ctrl-C pending videos are cancelled and :class:`KeyboardInterrupt` is
    raised after the results already yielded, so the caller can keep them; the
    local pool's results then also offer ``finish_running()`` and ``kill()``
    (see :func:`finish_after_interrupt`).

    Raises
    ------
    ExecutorError
        ``dask`` without the ``distributed`` package, or its scheduler unreachable.
    """
    if executor == "dask":
        return run_dask(tasks, jobs, scheduler, dashboard, announce)
    return run_local(tasks, jobs, progress)


# --- local: a process pool ---------------------------------------------------------------

def init_worker(progress_queue: Any = None, parent: int | None = None) -> None:
    """Process-pool initializer: one OpenCV thread per worker, Ctrl-C left to the parent.

    The worker exits when ``parent`` dies (:func:`die_with_parent`).
    """
    global _progress_queue
    die_with_parent(parent)
    cv2.setNumThreads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _progress_queue = progress_queue
    if progress_queue is not None:
        batch.worker_progress = _queue_progress


def _queue_progress(name: str, done: int) -> None:
    with contextlib.suppress(Exception):  # progress is cosmetic; never fail a video on it
        _progress_queue.put_nowait((name, done))


def run_local(tasks: Sequence[VideoTask], jobs: int, progress: Progress | None = None) -> Results:
    """A process pool of ``jobs`` workers; ``jobs == 1`` (or one video) runs in this process.

    ``jobs`` is the number of cores the batch may keep busy: ``--jobs 1`` runs one
    thread (a user passes it to leave the other cores free), while one video under
    ``jobs >= 2`` decodes ahead on a second thread instead of starting a pool.

    The workers start now, not at the first ``next``: with fork they must start
    before the caller starts threads of its own (a progress display), whose locks
    a forked child would inherit.
    """
    if jobs <= 1 or len(tasks) <= 1:
        return _run_here(tasks, progress, decode_ahead=jobs > 1)
    ctx = mp.get_context(start_method())
    q = ctx.Queue() if progress is not None else None
    pool = ProcessPoolExecutor(min(jobs, len(tasks)), mp_context=ctx,
                               initializer=init_worker, initargs=(q, os.getpid()))
    try:
        # The workers start on the first submit, with Ctrl-C ignored and OpenCV's pool
        # down to one thread: a forked child that resizes an inherited pool hangs.
        with sigint_ignored(), _opencv_threads(1):
            owner: dict[Future[list[VideoResult]], VideoTask] = {
                pool.submit(evaluate_video, t): t for t in tasks}
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    return _PoolResults(pool, owner, q, progress)


def finish_after_interrupt(results: Results,
                           record: Callable[[list[VideoResult]], None]) -> None:
    """After a Ctrl-C: ``record`` the results of the videos still running, as they finish.

    A second Ctrl-C meanwhile kills the workers. Executors with nothing running
    past a Ctrl-C (this process; Dask, whose tasks are cancelled) record nothing.
    """
    finish = getattr(results, "finish_running", None)
    if finish is None:
        return
    try:
        for result in finish():
            record(result)
    except KeyboardInterrupt:
        results.kill()  # type: ignore[attr-defined]


def _run_here(tasks: Sequence[VideoTask], progress: Progress | None,
              decode_ahead: bool) -> Results:
    for task in tasks:
        with _opencv_threads(1):  # one core each for the model and, if on, decode-ahead
            res = evaluate_video(task, progress, decode_ahead=decode_ahead)
        if any(r.interrupted for r in res):  # an unfinished video is not a result
            raise KeyboardInterrupt
        yield res


class _PoolResults(Iterator[list[VideoResult]]):
    """The results of a started pool, each video's as it finishes.

    ``close()`` stops the pool even before the first ``next`` (a generator that
    never started would ignore it, and the pool's exit handler would then run
    every queued video before the interpreter exits). After a Ctrl-C,
    :meth:`finish_running` yields the videos the workers are in the middle of,
    so that every video whose outputs are written is reported; :meth:`kill`
    stops the workers at once instead.
    """

    def __init__(self, pool: ProcessPoolExecutor,
                 owner: dict[Future[list[VideoResult]], VideoTask], q: Any,
                 progress: Progress | None):
        self._pool, self._owner, self._q, self._progress = pool, owner, q, progress
        self._pending = set(owner)
        self._ready: list[list[VideoResult]] = []

    def _result(self, fut: Future[list[VideoResult]]) -> list[VideoResult]:
        exc = fut.exception()
        if exc is None:
            return fut.result()
        # The worker died (a crashing decoder): an error row, not a lost batch.
        return failed(self._owner[fut], f"worker process failed: {type(exc).__name__}: {exc}")

    def __next__(self) -> list[VideoResult]:
        while not self._ready:
            if not self._pending:
                self._pool.shutdown()
                self.close()
                raise StopIteration
            done, _ = wait(self._pending, timeout=0.2, return_when=FIRST_COMPLETED)
            _drain(self._q, self._progress)
            for fut in sorted(done, key=lambda f: self._owner[f].name):
                self._ready.append(self._result(fut))
                self._pending.discard(fut)
        return self._ready.pop(0)

    def finish_running(self) -> Iterator[list[VideoResult]]:
        """Cancel the queued videos; yield those already running as they finish.

        (Workers ignore SIGINT, so a video a worker has started is finished and
        written whatever the parent does; reporting it keeps the reports and the
        files on disk in agreement.)
        """
        for fut in list(self._pending):
            if fut.cancel():
                self._pending.discard(fut)
        yield from self

    def kill(self) -> None:
        """Stop every worker now; their unfinished outputs stay temporary files."""
        for proc in list(getattr(self._pool, "_processes", {}).values()):
            with contextlib.suppress(OSError):
                proc.kill()
        self._pending.clear()
        self.close()

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        if self._q is not None:
            self._q.close()


@contextlib.contextmanager
def _opencv_threads(n: int) -> Iterator[None]:
    previous = cv2.getNumThreads()
    cv2.setNumThreads(n)
    try:
        yield
    finally:
        cv2.setNumThreads(previous)


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT while worker processes are started.

    A terminal's Ctrl-C reaches the whole process group; a spawned worker that
    inherits the ignored signal never raises KeyboardInterrupt, not even while
    it is still importing, so only the parent decides what an interrupt does.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _drain(q: Any, progress: Progress | None) -> None:
    if q is None or progress is None:
        return
    while True:
        try:
            name, done = q.get_nowait()
        except queue.Empty:
            return
        progress(name, done)


# --- dask: a distributed cluster -----------------------------------------------------------

def import_distributed() -> Any:
    """The ``distributed`` module, or an :class:`ExecutorError` naming the extra to install."""
    try:
        import distributed
    except ImportError:
        raise ExecutorError("--executor dask needs the optional package 'distributed': "
                            f"{DASK_EXTRA}") from None
    return distributed


def dask_worker(task: VideoTask) -> list[VideoResult]:
    """The Dask task of one video: :func:`evaluate_video` with one OpenCV thread."""
    cv2.setNumThreads(1)  # the worker has one thread; OpenCV's own pool would oversubscribe
    return evaluate_video(task)


def _client(distributed: Any, stack: contextlib.ExitStack, jobs: int, scheduler: str | None,
            dashboard: bool) -> Any:
    if scheduler:
        try:
            return stack.enter_context(distributed.Client(scheduler, timeout=_CONNECT_TIMEOUT))
        except (OSError, TimeoutError, ValueError) as exc:
            raise ExecutorError(f"cannot connect to the Dask scheduler at {scheduler}: "
                                f"{exc}") from None
    import dask

    # A video whose worker dies is tried on one more worker, then reported (the
    # scheduler's default would try it on four).
    with sigint_ignored(), dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        # Worker processes start with Ctrl-C ignored, as locally.
        cluster = stack.enter_context(distributed.LocalCluster(
            n_workers=jobs, threads_per_worker=1, processes=True,
            dashboard_address=":0" if dashboard else None,
            silence_logs=logging.ERROR))  # not the workers' warnings on a Ctrl-C
    client = stack.enter_context(distributed.Client(cluster))
    # Dask's workers watch their nanny, which lives in this process; the kernel's
    # parent-death signal makes sure they go with it when it is killed.
    client.run(die_with_parent)
    return client


def _dask_result(distributed: Any, fut: Any, task: VideoTask) -> list[VideoResult]:
    try:
        return fut.result()
    except distributed.KilledWorker as exc:  # its worker died on the first run and the retry
        first_sentence = str(exc).split(". ")[0]
        return failed(task, f"worker process failed (KilledWorker): {first_sentence}")
    except Exception as exc:  # e.g. afvnn not importable on a worker
        return failed(task, f"worker failed: {type(exc).__name__}: {exc}")


def run_dask(tasks: Sequence[VideoTask], jobs: int, scheduler: str | None = None,
             dashboard: bool = False, announce: Callable[[str], None] | None = None) -> Results:
    """One Dask task per video on a new LocalCluster of ``jobs`` workers, or at ``scheduler``.

    Each task is retried once on another worker when its worker dies. Progress
    is per video (workers do not report frames). ``announce`` is told the
    dashboard's address when ``dashboard`` is set.
    """
    distributed = import_distributed()
    with contextlib.ExitStack() as stack:
        client = _client(distributed, stack, jobs, scheduler, dashboard)
        if dashboard and announce is not None:
            announce(f"Dask dashboard: {client.dashboard_link}")
        owner = {client.submit(dask_worker, t, key=f"afvnn-video-{i}", retries=1, pure=False): t
                 for i, t in enumerate(tasks)}
        try:
            for fut in distributed.as_completed(owner):
                yield _dask_result(distributed, fut, owner[fut])
        except BaseException:
            client.cancel(list(owner))
            raise
