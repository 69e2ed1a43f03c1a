"""Many videos: find them, match them to labels, run detection in worker processes.

The worker, :func:`evaluate_video`, is a plain top-level function of picklable
arguments and result, so any executor (process pool today, Dask later) can run it.

Matching rule: a label naming a relative path (``sub/clip.mp4``) matches that
path under the folder (which wins over same-named files deeper down); a bare
name otherwise matches the file of that name anywhere under it, and it is an
error when two files share it. A video under the folder with no
label is still run (status ``unlabelled``: regions and outputs, no score); a
labelled video absent from the folder becomes an error row (status ``missing``).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import queue
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2

from afvnn_cli.errors import AfvnnError, LabelsError, VideoError
from afvnn_cli.evaluation.metrics import VideoScore, score_video
from afvnn_cli.evaluation.reports import score_to_dict
from afvnn_cli.labels import Labels
from afvnn_cli.params import Params
from afvnn_cli.pipeline import run
from afvnn_cli.writers.csv_writer import CSVWriter
from afvnn_cli.writers.mcap_writer import MCAPWriter
from afvnn_cli.writers.plot import PlotWriter

VIDEO_EXTENSIONS = frozenset(
    (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".mpg", ".mpeg", ".wmv", ".webm")
)
#: Per-video outputs the batch can write into ``--out``, and their file suffix.
OUTPUT_SUFFIX = {"csv": ".csv", "mcap": ".mcap", "plot": ".png"}

OK, ERROR, MISSING, UNLABELLED = "ok", "error", "missing", "unlabelled"

# Frames between two progress messages from a worker: often enough for a smooth
# bar, rare enough that the queue costs nothing next to the model.
_PROGRESS_EVERY = 10
_progress_queue: Any = None
# "spawn" gives each worker a fresh interpreter: no OpenCV thread pool or rich
# console state inherited from the parent, and the same start-up on every OS.
_START_METHOD = "spawn"


@dataclass(frozen=True)
class VideoTask:
    """One unit of work: which video, with what, and where its outputs go."""

    name: str
    path: str
    params: Params
    out_stem: str | None = None
    outputs: tuple[str, ...] = ()
    model: str = "afvnn"
    truth: list[tuple[int, int]] | None = None  # shaded in the plot


@dataclass
class VideoResult:
    """What a worker sends back: regions and counts, never per-frame data."""

    name: str
    path: str
    frames: int = 0
    fps: float | None = None
    frame_count: int | None = None
    regions: list[tuple[int, int]] = field(default_factory=list)
    seconds: float = 0.0
    outputs: dict[str, str] = field(default_factory=dict)
    error: str | None = None
    interrupted: bool = False


@dataclass(frozen=True)
class Entry:
    """A video of the batch: its file (None when missing) and its labels (None if unlabelled)."""

    name: str
    path: Path | None
    truth: list[tuple[int, int]] | None


def find_videos(folder: str | Path) -> list[Path]:
    """Video files under ``folder`` (recursive, extension case-insensitive), sorted by path.

    Raises
    ------
    VideoError
        ``folder`` is missing or not a directory.
    """
    folder = Path(folder)
    if not folder.is_dir():
        what = "not a directory" if folder.exists() else "folder not found"
        raise VideoError(f"{what}: {folder}")
    try:
        found = [p for p in folder.rglob("*")
                 if p.suffix.lower() in VIDEO_EXTENSIONS and p.is_file()]
    except OSError as exc:
        raise VideoError(f"cannot list {folder}: {exc.strerror or exc}") from None
    return sorted(found, key=lambda p: p.relative_to(folder).as_posix())


def match_labels(folder: str | Path, videos: Sequence[Path], labels: Labels) -> list[Entry]:
    """Pair videos with labels; see the module docstring for the rule.

    Returns one entry per video found plus one per labelled video not found,
    sorted by name.

    Raises
    ------
    LabelsError
        A bare label name matches more than one file.
    """
    folder = Path(folder)
    by_rel = {p.relative_to(folder).as_posix(): p for p in videos}
    by_name: dict[str, list[str]] = {}
    for rel, p in by_rel.items():
        by_name.setdefault(p.name, []).append(rel)
    claimed: dict[str, str] = {}
    entries: list[Entry] = []
    for key, truth in labels.items():
        rel = key.strip("/").removeprefix("./")
        if rel not in by_rel:
            hits = by_name.get(rel, []) if "/" not in rel else []
            if len(hits) > 1:
                raise LabelsError(f"label {key!r} matches several videos: {', '.join(hits)}; "
                                  "name it by its path under the folder")
            rel = hits[0] if hits else rel
        if rel in by_rel:
            if rel in claimed:
                raise LabelsError(f"labels {claimed[rel]!r} and {key!r} name the same video")
            claimed[rel] = key
            entries.append(Entry(rel, by_rel[rel], list(truth)))
        else:
            entries.append(Entry(key, None, list(truth)))
    entries += [Entry(rel, p, None) for rel, p in by_rel.items() if rel not in claimed]
    return sorted(entries, key=lambda e: e.name)


def output_stems(names: Sequence[str], out: Path) -> dict[str, str]:
    """Where each video's outputs go: ``out/<path under the folder without extension>``.

    Videos that would share a stem (``clip.mp4`` and ``clip.avi``) keep their
    extension in it instead (``clip.mp4.csv``), so no output overwrites another.
    """
    stems = {name: Path(name).with_suffix("").as_posix() for name in names}
    taken: dict[str, int] = {}
    for stem in stems.values():
        taken[stem] = taken.get(stem, 0) + 1
    return {name: str(out / (stem if taken[stem] == 1 else name)) for name, stem in stems.items()}


def init_worker(progress_queue: Any = None) -> None:
    """Process-pool initializer: one OpenCV thread per worker, Ctrl-C left to the parent."""
    global _progress_queue
    cv2.setNumThreads(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _progress_queue = progress_queue


def _sinks(task: VideoTask) -> tuple[list[Any], dict[str, str]]:
    sinks: list[Any] = []
    written: dict[str, str] = {}
    if task.out_stem is None:
        return sinks, written
    Path(task.out_stem).parent.mkdir(parents=True, exist_ok=True)
    for kind in task.outputs:
        path = task.out_stem + OUTPUT_SUFFIX[kind]
        if kind == "csv":
            sinks.append(CSVWriter(path))
        elif kind == "mcap":
            sinks.append(MCAPWriter(path))
        else:
            sinks.append(PlotWriter(path, task.truth))
        written[kind] = path
    return sinks, written


def evaluate_video(task: VideoTask,
                   progress: Callable[[str, int], None] | None = None) -> VideoResult:
    """Run detection over one video; never raises for a bad video (``error`` is set).

    ``progress(name, frames_done)`` is called every few frames; in a pool worker
    set up by :func:`init_worker` the counts go to the parent through its queue.
    """
    result = VideoResult(task.name, task.path)
    if progress is None and _progress_queue is not None:
        progress = _queue_progress
    start = time.perf_counter()

    def tick(done: int, total: int | None) -> None:
        if progress is not None and (done % _PROGRESS_EVERY == 0 or done == total):
            progress(task.name, done)

    try:
        sinks, written = _sinks(task)
        run_result = run(task.path, task.params, sinks, tick, model=task.model)
    except AfvnnError as exc:
        result.error = str(exc)
    except OSError as exc:
        result.error = f"cannot write outputs: {exc.strerror or exc}"
    except Exception as exc:  # one broken video must not stop the batch
        result.error = f"internal error: {type(exc).__name__}: {exc}"
    else:
        result.frames = run_result.frames
        result.fps = run_result.info.fps
        result.frame_count = run_result.info.frame_count
        result.regions = [(int(a), int(b)) for a, b in run_result.regions]
        result.outputs = written
        result.error = run_result.error
        result.interrupted = run_result.interrupted
    result.seconds = time.perf_counter() - start
    return result


def _queue_progress(name: str, done: int) -> None:
    with contextlib.suppress(Exception):  # progress is cosmetic; never fail a video on it
        _progress_queue.put_nowait((name, done))


def run_tasks(tasks: Sequence[VideoTask], jobs: int,
              progress: Callable[[str, int], None] | None = None) -> Iterator[VideoResult]:
    """Yield results as videos finish; ``jobs == 1`` runs in this process.

    On Ctrl-C pending videos are cancelled and :class:`KeyboardInterrupt` is
    raised after the results already yielded, so the caller can keep them.
    """
    if jobs <= 1 or len(tasks) <= 1:
        for task in tasks:
            res = evaluate_video(task, progress)
            if res.interrupted:  # an unfinished video is not a result
                raise KeyboardInterrupt
            yield res
        return
    ctx = mp.get_context(_START_METHOD)
    q = ctx.Queue() if progress is not None else None
    pool = ProcessPoolExecutor(min(jobs, len(tasks)), mp_context=ctx,
                               initializer=init_worker, initargs=(q,))
    try:
        with _sigint_ignored():  # the workers start (on submit) with Ctrl-C ignored
            owner: dict[Future[VideoResult], VideoTask] = {
                pool.submit(evaluate_video, t): t for t in tasks}
        pending = set(owner)
        while pending:
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            _drain(q, progress)
            for fut in sorted(done, key=lambda f: owner[f].name):
                exc = fut.exception()
                if exc is None:
                    yield fut.result()
                else:  # the worker died (a crashing decoder): an error row, not a lost batch
                    task = owner[fut]
                    yield VideoResult(task.name, task.path,
                                      error=f"worker process failed: {type(exc).__name__}: {exc}")
    except BaseException:
        # Workers ignore SIGINT; those mid-video finish it, queued videos never start.
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        if q is not None:
            q.close()
    pool.shutdown()


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore SIGINT while worker processes are started.

    A terminal's Ctrl-C reaches the whole process group; a spawned worker that
    inherits the ignored signal never raises KeyboardInterrupt, not even while
    it is still importing (before :func:`init_worker` runs).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _drain(q: Any, progress: Callable[[str, int], None] | None) -> None:
    if q is None or progress is None:
        return
    while True:
        try:
            name, done = q.get_nowait()
        except queue.Empty:
            return
        progress(name, done)


def video_record(entry: Entry, result: VideoResult | None,
                 tolerance: int) -> tuple[dict[str, Any], VideoScore | None]:
    """One video's entry of the results document, and its score (None when not scored).

    A video that failed part-way keeps the frames and regions it reached but is
    not scored: its status is ``error``.
    """
    record: dict[str, Any] = {
        "name": entry.name, "status": OK, "frames": 0, "fps": None, "seconds": 0.0,
        "truth": None if entry.truth is None else [list(r) for r in entry.truth],
        "detected": [], "error": None, "outputs": {}, "metrics": None,
    }
    if result is None:
        record.update(status=MISSING, error="labelled but not found in the folder")
        return record, None
    record.update(frames=result.frames, fps=result.fps, seconds=round(result.seconds, 3),
                  detected=[list(r) for r in result.regions], outputs=dict(result.outputs))
    if result.error:
        record.update(status=ERROR, error=result.error)
        return record, None
    if entry.truth is None:
        record["status"] = UNLABELLED
        return record, None
    score = score_video(entry.truth, result.regions, result.frames, result.fps, tolerance)
    record["metrics"] = score_to_dict(score)
    return record, score
