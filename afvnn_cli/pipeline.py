"""One pass over a video: frames -> model(s) -> records -> sinks.

This is the only place where video input, the models and the writers meet.
Several models can share one decode (:func:`run_models`), e.g. AFVNN and the
LGMD baseline side by side.
"""

from __future__ import annotations

import contextlib
import functools
import os
import time
from collections.abc import Callable, Generator, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from afvnn_cli import decoder_process, lane_process
from afvnn_cli.errors import OutputError, ParamError, VideoError, VideoTruncatedError
from afvnn_cli.frames_in import ARRAY_SOURCE, first_image, frame_stack, is_in_memory
from afvnn_cli.frames_in import frames as in_memory_frames
from afvnn_cli.interrupt import between_frames, held_until_done
from afvnn_cli.models import PRIMARY, Model, make_model
from afvnn_cli.models.base import tell_frame_rate
from afvnn_cli.models.registry import as_table
from afvnn_cli.params import VIEW_KEYS
from afvnn_cli.progress import frame_progress
from afvnn_cli.regions import regions_from_flags
from afvnn_cli.rosbag import BagSource, is_bag
from afvnn_cli.version import __version__
from afvnn_cli.video import (
    Frame,
    LiveFeed,
    VideoSource,
    View,
    frame_time,
    gray,
    make_frame,
    prefetch,
)
from afvnn_cli.writers.base import RunInfo, Sink

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from afvnn_cli.frame_cache import ClipFrames

Progress = Callable[[int, "int | None"], None]
#: What :func:`run` and :func:`detect` read: a path, camera index or URL, or frames in memory.
Source = Any

#: Gray image bytes a decode-ahead reader hands over at once (see video.prefetch).
_HAND_OVER_BYTES = 2 << 20
#: Frames of a live source that may wait for the models; more push out the oldest.
LIVE_DEPTH = 2
#: An input of at most this many times the models' pixels never decodes on a reader
#: thread, and on one FFmpeg thread: such a frame decodes in less time than a reader
#: thread costs (a 128x128 frame in ~45 us against AFVNN's ~200 us step, while the GIL
#: passing between the threads kept the models' thread ~18 % in the kernel and FFmpeg's
#: frame threads took ~125 us of CPU a frame: docs/performance.md, round 5). It decodes
#: in a child process where one can be forked and a core is free, else inline (round 7).
_DECODE_INLINE_AREA = 4
#: Frames each model steps in turn before the next model steps them (one at a time for a
#: live feed, whose decisions must not wait for later frames, and for a sink that reads a
#: model's state, such as --mcap-layers). Stepping the models in turn at every
#: frame let each evict the other's arrays from the core's caches: afvnn,lgmd cost 1.73x
#: AFVNN frame by frame and 1.47x in chunks of 16, the sum of the two alone
#: (docs/performance.md, round 6).
CHUNK_FRAMES = 16
T = TypeVar("T")


@dataclass
class RunResult:
    """What a run produced.

    ``rows`` holds one tuple per processed frame, in the order of ``columns``
    (the CSV columns, then the model's debug columns); :attr:`table` is the same
    as a DataFrame. ``partial`` is true when the run stopped early
    (``interrupted`` by Ctrl-C, or ``error`` set by a damaged video).
    """

    info: RunInfo
    columns: tuple[str, ...]
    rows: list[tuple[Any, ...]]
    seconds: float
    partial: bool = False
    interrupted: bool = False
    error: str | None = None
    regions: list[tuple[int, int]] = field(default_factory=list)
    #: Live sources (:func:`run_live`): frames dropped unprocessed because the models
    #: fell behind, and frames that waited for them.
    dropped: int = 0
    queued: int = 0

    @property
    def frames(self) -> int:
        return len(self.rows)

    def __repr__(self) -> str:
        # The rows (thousands of tuples) stay out: a notebook cell shows this line.
        state = ", partial" if self.partial else ""
        return (f"RunResult(source={self.info.source!r}, model={self.info.model!r}, "
                f"frames={self.frames}, regions={self.regions}{state})")

    def retina_pool(self) -> dict[str, int] | None:
        """The retina the run ended on: ``{"pixels": per photoreceptor side, "from_frame"}``.

        None where the model's retina cannot pool (``retina_pool_below_fps`` is 0, or the
        model has no retina) or no frame was processed. With ``retina_pool_rate: steps`` the
        model may switch once, a few steps into the stream; ``from_frame`` says where.
        """
        if "retina_pool" not in self.columns or not self.rows:
            return None
        column = self.columns.index("retina_pool")
        pixels = int(self.rows[-1][column])
        first = len(self.rows)
        while first > 0 and self.rows[first - 1][column] == pixels:
            first -= 1
        return {"pixels": pixels, "from_frame": first}

    def plot(self, true_regions: list[tuple[int, int]] | None = None) -> Figure:
        """The matplotlib figure of this run, as ``--plot`` draws it into the PNG.

        ``true_regions`` (inclusive frame pairs) are shaded beside the alarms.
        """
        from afvnn_cli.writers.plot import run_figure

        return run_figure(self.info, self.columns, self.rows, true_regions, self.partial)

    @functools.cached_property
    def table(self) -> pd.DataFrame:
        """One row per processed frame; built on first use.

        pandas is imported here rather than at start-up: a command, or a batch
        worker, that never asks for the table is spared its ~0.25 s import.
        """
        import pandas as pd

        return pd.DataFrame.from_records(self.rows, columns=list(self.columns),
                                         nrows=len(self.rows))


def _columns(model: Any) -> tuple[str, ...]:
    return ("frame", "time_s", *model.columns)


def run_frames(
    frames: Iterable[Frame],
    info: RunInfo,
    model: Any,
    sinks: Sequence[Sink] = (),
    progress: Progress | None = None,
) -> RunResult:
    """Drive ``model`` with ``frames`` and feed every record to ``sinks``.

    Sinks are opened before the first frame and closed after the last. On Ctrl-C
    or a damaged video they are closed with ``partial=True`` so that the frames
    already processed are kept; on any other failure they are aborted.
    """
    return run_frames_multi(frames, [info], [model], [sinks], progress)[0]


def run_frames_multi(
    frames: Iterable[Frame],
    infos: Sequence[RunInfo],
    models: Sequence[Any],
    sinks_per_model: Sequence[Sequence[Sink]],
    progress: Progress | None = None,
    feed: LiveFeed | None = None,
    lane_child: lane_process.LaneChild | None = None,
) -> list[RunResult]:
    """Drive every model with the same ``frames``; model ``i`` feeds ``sinks_per_model[i]``.

    Same sink contract as :func:`run_frames`. A Ctrl-C or a damaged video stops
    all models at the same frame, so every table has the same rows. ``seconds``
    of each result is the wall-clock time of the shared pass over the frames
    (decoding, models, per-frame writes), without opening and finishing the
    outputs: a plot renders when it closes, in about half a second whatever the
    video's length, and would make a short clip look slow. ``feed``, the live feed
    the frames come from, gives the counts of dropped and queued frames; the
    dropped count goes to the sinks as ``info.extra["dropped_frames"]``.
    ``lane_child``: the process that decodes ``frames`` and steps the models after
    the first (:mod:`afvnn_cli.lane_process`), a file's pass in chunks; the
    parent's objects of those models then stay as they were.
    """
    keys = [(*info.columns, *info.debug_columns) for info in infos]
    # One tuple per frame, in ``keys`` order; the table is built once at the end.
    stores: list[list[tuple[Any, ...]]] = [[] for _ in keys]
    interrupted, error = False, None
    start = seconds = 0.0
    opened: list[list[Sink]] = [[] for _ in models]
    try:
        # A Ctrl-C while a sink opens would leave its temporary file unreachable by abort.
        with held_until_done():
            for info, sinks, mine in zip(infos, sinks_per_model, opened, strict=True):
                for sink in sinks:
                    sink.open(info)
                    mine.append(sink)
        for model, info in zip(models, infos, strict=True):
            tell_frame_rate(model, info.fps)
        start = time.perf_counter()
        chunk = 1 if feed is not None or reads_model(opened) else CHUNK_FRAMES
        lanes = [_Lane(model, ks, store, mine, chunk > 1)
                 for model, ks, store, mine in zip(models, keys, stores, opened, strict=True)]
        try:
            # A Ctrl-C waits for the end of a chunk: every model has stepped it, every
            # sink has written it.
            for batch in between_frames(_chunks(frames, chunk)):
                _step_chunk(lanes, batch, progress, infos[0].frame_count, lane_child)
        except KeyboardInterrupt:
            interrupted = True
        except (VideoTruncatedError, lane_process.ModelProcessError) as exc:
            error = str(exc)
        seconds = time.perf_counter() - start
        partial = interrupted or error is not None
        dropped, queued = (feed.dropped, feed.queued) if feed is not None else (0, 0)
        if feed is not None:
            for info in infos:
                info.extra["dropped_frames"] = dropped
        for sink in (s for mine in opened for s in mine):
            sink.close(partial=partial)
    except BaseException as exc:
        for sink in (s for mine in opened for s in mine):
            sink.abort()
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write output: {exc.strerror or exc}") from None
        raise
    results = []
    for info, ks, store in zip(infos, keys, stores, strict=True):
        alarm = ks.index("alarm") if "alarm" in ks else None
        flags = (np.array([row[alarm] for row in store], dtype=np.int64)
                 if alarm is not None else None)
        results.append(RunResult(
            info=info,
            columns=ks,
            rows=store,
            seconds=seconds,
            partial=partial,
            interrupted=interrupted,
            error=error,
            regions=regions_from_flags(flags) if flags is not None else [],
            dropped=dropped,
            queued=queued,
        ))
    return results


@dataclass
class _Lane:
    """One model of a pass and where its rows go.

    ``chunked``, asked for when the pass steps in chunks, holds only for a model with
    its own step over a chunk of frames at once (LGMD: ``LgmdModel.step_chunk``);
    any other model steps frame by frame.
    """

    model: Any
    keys: tuple[str, ...]
    store: list[tuple[Any, ...]]
    sinks: list[Sink]
    chunked: bool = False
    sources: list[bool] = field(init=False)

    def __post_init__(self) -> None:
        self.sources = [getattr(sink, "wants_source", False) for sink in self.sinks]
        self.chunked = self.chunked and hasattr(self.model, "step_chunk")


def _chunks(frames: Iterable[Frame], size: int) -> Iterator[list[Frame]]:
    """``frames`` in lists of ``size``.

    A damaged video's error, or a Ctrl-C while the source blocks, comes after the
    frames delivered before it, so that none is lost.
    """
    chunk: list[Frame] = []
    try:
        for frame in frames:
            chunk.append(frame)
            if len(chunk) == size:
                yield chunk
                chunk = []
    except (VideoTruncatedError, KeyboardInterrupt):
        if chunk:
            yield chunk
        raise
    if chunk:
        yield chunk


def _step_chunk(lanes: Sequence[_Lane], frames: list[Frame], progress: Progress | None,
                total: int | None, child: lane_process.LaneChild | None = None) -> None:
    """Step each model over ``frames`` in turn, then store and write their rows.

    With a ``child`` every model but the first has stepped there; their rows come
    from it. A second Ctrl-C meanwhile (the first waits for the chunk's end) keeps the
    frames that every model has stepped, so that all tables end at the same frame.
    """
    rows: list[list[tuple[Any, ...]]] = [[] for _ in lanes]
    indices = [frame.index for frame in frames]
    times = [frame.time_s for frame in frames]
    here = lanes[:1] if child is not None else lanes
    stack = np.stack([frame.gray for frame in frames]) \
        if any(lane.chunked for lane in here) else None
    try:
        for lane, mine in zip(here, rows, strict=False):
            outputs = lane.keys[2:]
            if lane.chunked:
                assert stack is not None  # made above for a chunked lane
                # (T,) arrays -> Python scalars, a column at a time; the rows only once the
                # model has stepped the whole chunk.
                mine.extend(zip(indices, times, *lane_process.step_columns(
                    lane.model, outputs, stack, chunked=True), strict=True))
                continue
            for frame in frames:
                out = lane.model.step(frame.gray[None])
                # (1,) arrays -> Python scalars; the record dict only when a sink reads it.
                mine.append((frame.index, frame.time_s, *[out[k].item() for k in outputs]))
        if child is not None:
            for mine, columns in zip(rows[1:], child.receive(indices[0], len(frames)),
                                     strict=True):
                mine.extend(zip(indices, times, *columns, strict=True))
    finally:
        done = min(map(len, rows), default=0)
        for lane, mine in zip(lanes, rows, strict=True):
            lane.store.extend(mine[:done])
            if not lane.sinks:
                continue
            for row, frame in zip(mine[:done], frames, strict=False):
                record = dict(zip(lane.keys, row, strict=True))
                for sink, source in zip(lane.sinks, lane.sources, strict=True):
                    # A sink showing the input (--video) gets it at its own size.
                    image = frame.source if source and frame.source is not None \
                        else frame.gray
                    sink.write(record, image)
        if progress is not None and done:
            progress(frames[done - 1].index + 1, total)


def run(
    source: Source,
    params: Any = None,
    sinks: Sequence[Sink] = (),
    progress: Progress | None = None,
    model: str = PRIMARY,
    fps: float | None = None,
) -> RunResult:
    """Run collision detection over ``source``; see :func:`detect` for the sources.

    ``params`` is for ``model``: its table (``Params`` for afvnn, ``LgmdParams``
    for lgmd), a dict of its keys, a YAML path or a shipped table's name;
    ``None`` means its defaults. ``fps`` times in-memory frames (a file knows
    its own).
    """
    models = [make_model(model, as_table(model, params))]
    if is_in_memory(source):
        return run_in_memory(source, models, [sinks], progress, fps)[0]
    return run_models(source, models, [sinks], progress)[0]


def run_bag(path: str | os.PathLike[str], models: Sequence[Model],
            sinks_per_model: Sequence[Sequence[Sink]], progress: Progress | None = None,
            topic: str | None = None) -> list[RunResult]:
    """As :func:`run_models`, over the images of one topic of a ROS 2 bag.

    ``time_s`` is each message's header stamp; the fps the models and writers
    are told is estimated from the first intervals.

    Raises
    ------
    VideoError
        Not a bag, no such image topic, no images, an unreadable image.
    """
    bag = BagSource(path, topic, frame_size(models), wants_source(sinks_per_model),
                    view_of(models))
    infos = _infos(bag.name, bag.fps, bag.input_width, bag.input_height, None, models)
    return run_frames_multi(iter(bag), infos, models, sinks_per_model, progress)


def run_in_memory(
    source: Any,
    models: Sequence[Model],
    sinks_per_model: Sequence[Sequence[Sink]] | None = None,
    progress: Progress | None = None,
    fps: float | None = None,
) -> list[RunResult]:
    """As :func:`run_models`, over an array ``(T, H, W[, 3])`` or an iterable of images.

    Raises
    ------
    ValueError
        Not frames: a wrong shape or type, an empty source, frames of changing size.
    """
    size = frame_size(models)
    stack = frame_stack(source)
    images = iter(stack)
    first = first_image(images)
    count = len(stack) if isinstance(stack, np.ndarray | list | tuple) else None
    infos = _infos(ARRAY_SOURCE, fps, first.shape[1], first.shape[0], count, models)
    sinks_per_model = _sinks(models, sinks_per_model)
    frames = in_memory_frames(first, images, size, fps, wants_source(sinks_per_model),
                              view_of(models))
    return run_frames_multi(frames, infos, models, sinks_per_model, progress)


def run_models(
    source: str | int | os.PathLike[str],
    models: Sequence[Model],
    sinks_per_model: Sequence[Sequence[Sink]] | None = None,
    progress: Progress | None = None,
    decode_threads: int | None = None,
    decode_ahead: bool = True,
    topic: str | None = None,
    model_process: bool = True,
) -> list[RunResult]:
    """Run several models over ONE decode of ``source``; one result per model, in order.

    An ``.mcap`` source is a ROS 2 bag: ``topic`` names its image topic
    (:mod:`afvnn_cli.rosbag`; ``None``: the bag's only one).

    Every model sees the same gray frames, so the models must agree on the frame
    size (``width``, ``height`` of their tables). ``decode_threads`` caps the
    video decoder's threads (:class:`~afvnn_cli.video.VideoSource`; ``None``:
    FFmpeg's choice); ``decode_ahead`` decodes on a reader thread while the models
    run (off: all on the caller's thread, for a worker that has one core). Frames
    of at most 4x the models' pixels never go to a reader thread (on one FFmpeg
    thread unless ``decode_threads`` is given): decoding one costs less than
    handing it over between threads. With ``decode_ahead`` a forked child process
    decodes them (:mod:`afvnn_cli.decoder_process`: a file, on Linux, this process
    running one thread, no sink showing the input in colour); else the caller's
    thread does. A camera or a stream runs as :func:`run_live`.

    With ``decode_ahead`` and ``model_process`` (the caller has two cores), a
    forked child process decodes the video and steps the second and further models,
    beside the first (:mod:`afvnn_cli.lane_process`; a file of small frames, Linux,
    one thread here, a core free at the start, no sink reading a model's state or
    showing the input in colour).

    Raises
    ------
    ParamError
        The models ask for different frame sizes.
    """
    sinks_per_model = _sinks(models, sinks_per_model)
    if is_bag(source):
        return run_bag(source, models, sinks_per_model, progress, topic)
    colour = wants_source(sinks_per_model)
    size, view = frame_size(models), view_of(models)
    video = VideoSource(source, size, decode_threads, colour, view)
    small = (decode_ahead and not video.is_live and video.input_width * video.input_height
             <= _DECODE_INLINE_AREA * size[0] * size[1])
    # The other models in a forked child that decodes too: one process a core
    # (docs/performance.md, round 9); it sends gray frames only.
    model_process = (model_process and small and len(models) > 1 and not colour
                     and not reads_model(sinks_per_model)
                     and lane_process.available(video.source))
    in_child = False
    if small:
        decode_ahead = False
        # Decoded in a forked child, whose decoding leaves this core's caches to the
        # models (docs/performance.md, round 7); colour frames are not sent over.
        in_child = (not colour and not model_process
                    and decoder_process.available(video.source))
        if decode_threads is None:
            # FFmpeg's threads are fixed when it opens the file: open it again (~1 ms).
            video.close()
            video = VideoSource(source, size, 1, colour, view)
    if video.is_live:
        return run_live(video.images(), models, sinks_per_model, progress, fps=video.fps,
                        name=video.name)
    infos = _infos(video.name, video.fps, video.input_width, video.input_height,
                   video.frame_count, models)
    images: Generator[np.ndarray, None, None] | None = None
    lane_child = None
    threads = 1 if decode_threads is None else decode_threads
    if model_process:
        outputs = [(*info.columns, *info.debug_columns)[2:] for info in infos[1:]]
        with contextlib.suppress(OSError):  # no process to be had: all steps here
            lane_child = lane_process.LaneChild(
                lambda: VideoSource(source, size, threads, view=view),
                models[1:], outputs, CHUNK_FRAMES)
    if lane_child is not None:
        it = lane_child.frames(video)
    elif in_child:
        it = decoder_process.relay(
            video, lambda: VideoSource(source, size, threads, view=view))
    else:
        # Decode on a reader thread, overlapping the models; closing joins it. The reader
        # decodes and converts to gray, the resize runs here (the split measured fastest,
        # docs/performance.md); two hand-overs of at most ~2 MiB of images each bound the
        # queue's memory, and many small frames go over in one.
        pixel_bytes = 3 if colour else 1
        batch = max(1, _HAND_OVER_BYTES // max(1, video.input_width * video.input_height
                                               * pixel_bytes))
        images = (prefetch(video.images(), depth=2, batch=batch) if decode_ahead
                  else video.images())
        it = video.frames(images)
    try:
        # Peek the first frame so that an empty video fails before any output is opened.
        first = next(it)
        return run_frames_multi(_chain(first, it), infos, models, sinks_per_model, progress,
                                lane_child=lane_child)
    finally:
        it.close()
        if lane_child is not None:
            lane_child.close()
        if images is not None:
            images.close()


def run_live(
    images: Iterable[np.ndarray],
    models: Sequence[Model],
    sinks_per_model: Sequence[Sequence[Sink]] | None = None,
    progress: Progress | None = None,
    *,
    fps: float | None = None,
    name: str = "live",
    depth: int = LIVE_DEPTH,
) -> list[RunResult]:
    """Run models over a live source's images, never falling behind it.

    The images (gray or BGR, any size; a camera's ``VideoSource.images()``) are read
    on a :class:`~afvnn_cli.video.LiveFeed` thread as they come. When the models
    cannot keep up, at most ``depth`` frames wait and the oldest waiting ones are
    dropped: each result counts them (``dropped``), and so does the MCAP metadata.
    Frame numbers and times stay the source's, with gaps where frames were dropped.

    Raises
    ------
    VideoError
        The source delivers no frame at all.
    """
    size = frame_size(models)
    sinks_per_model = _sinks(models, sinks_per_model)
    colour = wants_source(sinks_per_model)
    # Converted to gray on the feed's thread, unless a sink shows the input in colour.
    feed = LiveFeed(images if colour else map(gray, images), depth)
    stream = iter(feed)
    try:
        # The first frame, before any output is opened: its size is the source's.
        first = next(stream, None)
        if first is None:
            raise VideoError(f"no frames could be read from {name}")
        height, width = first[1].shape[:2]
        infos = _infos(name, fps, width, height, None, models)
        prepare = view_of(models).preparer(size, fps)
        frames = (make_frame(index, frame_time(index, fps), image, size, colour, prepare)
                  for index, image in _chain(first, stream))
        return run_frames_multi(frames, infos, models, sinks_per_model, progress, feed)
    finally:
        stream.close()


def run_clip(
    clip: ClipFrames,
    models: Sequence[Model],
    sinks_per_model: Sequence[Sequence[Sink]] | None = None,
    progress: Progress | None = None,
) -> list[RunResult]:
    """As :func:`run_models`, over a clip's already decoded frames (:mod:`afvnn_cli.frame_cache`).

    The results equal those of :func:`run_models` on the clip's video.

    Raises
    ------
    ParamError
        The models ask for a frame size other than the clip's, or different sizes.
    """
    size = frame_size(models)
    got = (clip.frames.shape[2], clip.frames.shape[1])
    if size != got:
        raise ParamError(f"the clip's frames are {got[0]}x{got[1]}, the models read "
                         f"{size[0]}x{size[1]}")
    view = view_of(models)
    if clip.view.stabilise != view.stabilise:
        state = "stabilised" if clip.view.stabilise else "not stabilised"
        raise ParamError(f"the clip's frames are {state}; the models' gaze_stabilisation "
                         "asks otherwise")
    if clip.view.crop_bars != view.crop_bars:
        state = "cropped of black bars" if clip.view.crop_bars else "whole"
        raise ParamError(f"the clip's frames are {state}; the models' black_bars asks "
                         "otherwise")
    infos = _infos(clip.name, clip.fps, clip.input_width, clip.input_height,
                   clip.frame_count, models)
    frames = (Frame(i, frame_time(i, clip.fps), image) for i, image in enumerate(clip.frames))
    return run_frames_multi(frames, infos, models, _sinks(models, sinks_per_model), progress)


def frame_size(models: Sequence[Model]) -> tuple[int, int]:
    """The (width, height) every model reads.

    Raises
    ------
    ParamError
        The models ask for different frame sizes: they read the video once.
    """
    if not models:
        raise ValueError("a run needs at least one model")
    sizes = {m.name: m.frame_size for m in models}
    if len(set(sizes.values())) > 1:
        got = ", ".join(f"{name} {w}x{h}" for name, (w, h) in sizes.items())
        raise ParamError(f"models read the video once and must share the frame size; got {got}")
    return next(iter(sizes.values()))


def view_of(models: Sequence[Model]) -> View:
    """How the frames the models read are made before the resize: their tables'
    ``gaze_stabilisation`` and ``black_bars`` (:class:`~afvnn_cli.video.View`).

    A model whose table has no such field reads frames as decoded.

    Raises
    ------
    ParamError
        The models ask for different views: they read the video once. The message
        gives the ``--set`` that makes the others follow the first model.
    """
    first = models[0].name if models else ""
    chosen: dict[str, str] = {}
    clashes: list[tuple[str, str]] = []
    fixes: list[str] = []
    others: list[str] = []
    for key, default in VIEW_KEYS.items():
        wanted = {m.name: getattr(m.params, key, default) for m in models}
        value = chosen[key] = wanted.get(first, default)
        differ = [name for name, v in wanted.items() if v != value]
        if differ:
            clashes.append((key, ", ".join(f"{name} {v}" for name, v in wanted.items())))
            fixes += [f"--set {name}.{key}={value}" for name in differ]
            others += [name for name in differ if name not in others]
    if clashes:
        keys = " and ".join(key for key, _ in clashes)
        got = (clashes[0][1] if len(clashes) == 1
               else "; ".join(f"{key} {values}" for key, values in clashes))
        raise ParamError(f"models read the video once and must share {keys}; "
                         f"got {got} (give {', '.join(others)} {first}'s: {' '.join(fixes)})")
    return View(stabilise=chosen["gaze_stabilisation"] != "none",
                crop_bars=chosen["black_bars"] == "crop")


def reads_model(sinks_per_model: Sequence[Sequence[Sink]]) -> bool:
    """Whether a sink reads a model's state at the frame it writes (``--mcap-layers``)."""
    return any(getattr(sink, "reads_model", False) for sinks in sinks_per_model
               for sink in sinks)


def wants_source(sinks_per_model: Sequence[Sequence[Sink]]) -> bool:
    """Whether a sink shows the input (``wants_source``): then frames keep their colour."""
    return any(getattr(sink, "wants_source", False) for sinks in sinks_per_model
               for sink in sinks)


def _sinks(models: Sequence[Model], sinks_per_model: Sequence[Sequence[Sink]] | None
           ) -> Sequence[Sequence[Sink]]:
    if sinks_per_model is None:
        return [() for _ in models]
    if len(sinks_per_model) != len(models):
        raise ValueError("a run needs one sink list per model")
    return sinks_per_model


def _infos(name: str, fps: float | None, width: int, height: int, frame_count: int | None,
           models: Sequence[Model]) -> list[RunInfo]:
    return [
        RunInfo(
            source=name,
            fps=fps,
            width=width,
            height=height,
            frame_count=frame_count,
            model=m.name,
            params=m.params.to_dict(),
            columns=_columns(m),
            debug_columns=m.debug_columns,
            version=__version__,
            style=m.style,
        )
        for m in models
    ]


def _chain(first: T, rest: Iterable[T]) -> Iterator[T]:
    yield first
    yield from rest


def detect(source: Source, params: Any = None, model: str = PRIMARY,
           progress: bool = False, fps: float | None = None) -> pd.DataFrame:
    """Per-frame signals of a model over a video, as a DataFrame: the CSV's columns.

    Parameters
    ----------
    source
        A video file path, a camera index (``0``), a stream URL, a NumPy array
        of frames ``(T, H, W)`` or ``(T, H, W, 3)`` (colour in OpenCV's BGR
        order), or any iterable of such images (a list, a generator). Frames are
        made gray and resized to the model's size, as decoded video is.
    params
        ``model``'s parameter table, a dict of its keys (``{"tau": 0.3}``), a
        YAML path or a shipped table's name (``"literal"``); ``None``: defaults.
    model
        ``"afvnn"`` (the paper's system) or ``"lgmd"`` (the baseline).
    progress
        Show a progress bar over the frames on stderr.
    fps
        Frame rate of in-memory frames, for ``time_s`` (else ``time_s`` is the
        frame index).

    For afvnn the columns are ``frame, time_s, membrane_potential, threshold,
    spike, direction_h, direction_v, direction_ok, spike_ok, alarm`` (the last
    four are 0/1: I_D, I_P and C of Eq. 15-17).

    Raises
    ------
    VideoError
        The source cannot be read.
    ValueError
        In-memory frames of a wrong shape or type.
    TypeError, ParamError
        ``params`` of a wrong kind, or a bad key or value.
    """
    with frame_progress(progress, "detect") as bar:
        result = run(source, params, progress=bar, model=model, fps=fps)
    if result.interrupted:
        raise KeyboardInterrupt
    return result.table[list(result.info.columns)].copy()


def frames_from_arrays(images: Iterable[np.ndarray], fps: float | None = None) -> Iterable[Frame]:
    """Wrap in-memory gray frames (already at model size) as :class:`Frame` objects."""
    for i, img in enumerate(images):
        yield Frame(i, frame_time(i, fps), img)
