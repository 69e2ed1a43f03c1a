"""Many videos: find them, match them to labels, run detection on each.

The worker, :func:`evaluate_video`, is a plain top-level function of picklable
arguments and result, so any executor (:mod:`afvnn_cli.executors`: a process
pool or a Dask cluster) can run it. It runs every model of the task over one
decode of the video and returns one small :class:`VideoResult` per model.

Matching rule: a label naming a relative path (``sub/clip.mp4``) matches that
path under the folder (which wins over same-named files deeper down); a bare
name otherwise matches the file of that name anywhere under it, and it is an
error when two files share it. A video under the folder with no
label is still run (status ``unlabelled``: regions and outputs, no score); a
labelled video absent from the folder becomes an error row (status ``missing``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from afvnn_cli.errors import AfvnnError, LabelsError, VideoError, VideoTruncatedError
from afvnn_cli.evaluation.document import ModelResult, Status, VideoRecord, score_to_dict
from afvnn_cli.evaluation.metrics import VideoScore, score_video
from afvnn_cli.frame_cache import ClipFrames, load_frames
from afvnn_cli.labels import Labels
from afvnn_cli.models import PRIMARY, build_models
from afvnn_cli.outputs import Outputs
from afvnn_cli.pipeline import frame_size, run_clip, run_models, view_of
from afvnn_cli.rosbag import holds_images, is_bag
from afvnn_cli.video import View

VIDEO_EXTENSIONS = frozenset(
    (".mp4", ".avi", ".mov", ".mkv", ".m4v", ".mpg", ".mpeg", ".wmv", ".webm")
)

Region = tuple[int, int]
Progress = Callable[[str, int], None]

# Frames between two progress messages from a worker: often enough for a smooth
# bar, rare enough that the queue costs nothing next to the model.
_PROGRESS_EVERY = 10
#: Set in a pool worker by :func:`afvnn_cli.executors.init_worker`: where
#: :func:`evaluate_video` sends its progress when called without a callback.
worker_progress: Progress | None = None


@dataclass(frozen=True)
class VideoTask:
    """One unit of work: which video, with what, and where its outputs go.

    ``tables`` maps a model name to its parameter table (absent: its defaults);
    ``outputs`` are kinds of :data:`afvnn_cli.outputs.SUFFIX`, written at ``out_stem``.
    """

    name: str
    path: str
    tables: Mapping[str, Any] = field(default_factory=dict)
    out_stem: str | None = None
    outputs: tuple[str, ...] = ()
    models: tuple[str, ...] = (PRIMARY,)
    truth: list[Region] | None = None  # shaded in the plot
    #: A frame-cache folder (:mod:`afvnn_cli.frame_cache`): decode once, re-runs read it.
    cache: str | None = None

    def plan(self) -> Outputs:
        """Its outputs: ``out_stem`` + suffix per kind, named as :mod:`afvnn_cli.outputs` says."""
        return Outputs.at_stem(self.out_stem, self.outputs, self.models, self.truth)


@dataclass
class VideoResult:
    """What a worker sends back for one model: regions and counts, never per-frame data.

    ``done`` is False for a row made up by the executor (a video not run, a
    worker that died): such a video is run again by ``--resume``.
    """

    name: str
    path: str
    frames: int = 0
    fps: float | None = None
    frame_count: int | None = None
    regions: list[Region] = field(default_factory=list)
    seconds: float = 0.0
    outputs: dict[str, str] = field(default_factory=dict)
    #: The retina it ended on, where it may pool (:meth:`RunResult.retina_pool`).
    retina_pool: dict[str, int] | None = None
    error: str | None = None
    interrupted: bool = False
    model: str = PRIMARY
    done: bool = True


def failed(task: VideoTask, error: str) -> list[VideoResult]:
    """Error rows, one per model, for a video whose worker never reported."""
    return [VideoResult(task.name, task.path, error=error, model=m, done=False)
            for m in task.models]


@dataclass(frozen=True)
class Entry:
    """A video of the batch: its file (None when missing) and its labels (None if unlabelled)."""

    name: str
    path: Path | None
    truth: list[tuple[int, int]] | None


def find_videos(folder: str | Path) -> list[Path]:
    """Video files and ROS 2 bags under ``folder``, recursively, sorted by path.

    Extensions are case-insensitive; an ``.mcap`` counts when it holds a ROS 2 image
    topic, so afvnn's own MCAP outputs are not taken for bags.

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
        found = [p for p in folder.rglob("*") if p.is_file() and (
            p.suffix.lower() in VIDEO_EXTENSIONS
            or (p.suffix.lower() == ".mcap" and holds_images(p)))]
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


def task_outputs(task: VideoTask) -> dict[str, dict[str, str]]:
    """Per model, the output files of ``task`` by kind (see :mod:`afvnn_cli.outputs`)."""
    return task.plan().files()


def evaluate_video(task: VideoTask, progress: Progress | None = None,
                   decode_ahead: bool = False) -> list[VideoResult]:
    """Run every model of ``task`` over one decode of its video, one result per model.

    Never raises for a bad video (``error`` is set). ``progress(name, frames_done)``
    is called every few frames (default: :data:`worker_progress`, set in a pool worker).
    ``decode_ahead`` decodes on a second thread: for a lone video with two cores to
    itself; a pool worker, and ``--jobs 1``, have one core.
    """
    results = [VideoResult(task.name, task.path, model=m) for m in task.models]
    progress = progress or worker_progress
    start = time.perf_counter()

    def tick(done: int, total: int | None) -> None:
        if progress is not None and (done % _PROGRESS_EVERY == 0 or done == total):
            progress(task.name, done)

    error = None
    try:
        plan = task.plan()
        written = plan.files()
        models = build_models(task.models, task.tables)
        if task.out_stem is not None:
            Path(task.out_stem).parent.mkdir(parents=True, exist_ok=True)
        clip = _cached(task, frame_size(models), view_of(models))
        if clip is not None:
            runs = run_clip(clip, models, plan.sinks(), tick)
        else:
            # One decoder thread per video: batch parallelism is across videos (--jobs).
            runs = run_models(task.path, models, plan.sinks(), tick, decode_threads=1,
                              decode_ahead=decode_ahead)
    except AfvnnError as exc:
        error = str(exc)
    except OSError as exc:
        error = f"cannot write outputs: {exc.strerror or exc}"
    except Exception as exc:  # one broken video must not stop the batch
        error = f"internal error: {type(exc).__name__}: {exc}"
    else:
        for result, run in zip(results, runs, strict=True):
            result.frames = run.frames
            result.fps = run.info.fps
            result.frame_count = run.info.frame_count
            result.regions = [(int(a), int(b)) for a, b in run.regions]
            result.outputs = written[result.model]
            result.retina_pool = run.retina_pool()
            result.error = run.error
            result.interrupted = run.interrupted
    seconds = time.perf_counter() - start
    for result in results:
        result.seconds = seconds
        result.error = result.error or error
    return results


def _cached(task: VideoTask, size: tuple[int, int], view: View) -> ClipFrames | None:
    """The task's frames from its cache, or None: no cache, or a video decoding fails on.

    A video that cannot be decoded whole is never cached; it runs the uncached way,
    which keeps the frames before the damage and reports it as without a cache.
    Bags (the cache decodes with OpenCV) and tasks writing the annotated video
    (the cache keeps only the retina's gray, not the input's colour and size)
    read the input itself.
    """
    if task.cache is None or is_bag(task.path) or "video" in task.outputs:
        return None
    try:
        return load_frames(task.path, size=size, cache_dir=task.cache, decode_threads=1,
                           view=view)
    except (VideoError, VideoTruncatedError):
        return None


def source_stat(path: str | os.PathLike[str]) -> dict[str, int] | None:
    """Size and modification time of a video, the key ``--resume`` checks; None if gone."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return {"size": st.st_size, "mtime_ns": st.st_mtime_ns}


def video_row(entry: Entry, results: Sequence[VideoResult] | None, models: Sequence[str],
              tolerance: int) -> tuple[VideoRecord, dict[str, VideoScore]]:
    """A video's record of the results document, and each scored model's score.

    ``results`` holds one result per model (None: the video is missing). A video
    that failed part-way keeps the frames and regions it reached but is not
    scored: its status is ``error``. A video that really ran (not a made-up error
    row) also records its file's ``source`` size and mtime.
    """
    record = VideoRecord(entry.name,
                         truth=None if entry.truth is None else [list(r) for r in entry.truth])
    if results is None:
        record.status, record.error = Status.MISSING, "labelled but not found in the folder"
        record.models = {m: ModelResult() for m in models}
        return record, {}
    # The models ran over one decode: frames, fps, time and any error are shared.
    first = results[0]
    record.frames, record.fps, record.seconds = first.frames, first.fps, round(first.seconds, 3)
    record.models = {m: ModelResult([list(r) for r in result.regions], dict(result.outputs),
                                    retina_pool=result.retina_pool)
                     for m, result in zip(models, results, strict=True)}
    scores: dict[str, VideoScore] = {}
    if first.error:
        record.status, record.error = Status.ERROR, first.error
    elif entry.truth is None:
        record.status = Status.UNLABELLED
    else:
        for m, result in zip(models, results, strict=True):
            scores[m] = score_video(entry.truth, result.regions, result.frames, result.fps,
                                    tolerance)
            record.models[m].metrics = score_to_dict(scores[m])
    if all(r.done for r in results) and entry.path is not None:
        record.source = source_stat(entry.path)
    return record, scores
