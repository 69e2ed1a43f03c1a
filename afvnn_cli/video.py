"""Video input: frames from anything OpenCV opens, as 128x128 (configurable) gray.

This module knows nothing of the model. A :class:`VideoSource` yields one
:class:`Frame` at a time, so memory stays constant whatever the video length.
Asked for ``colour``, a source also keeps each frame as decoded, in BGR at its
own size (:attr:`Frame.source`), for an output that shows the input; otherwise
it converts to gray as it decodes and keeps nothing else.
"""

from __future__ import annotations

import collections
import math
import os
import queue
import threading
from collections.abc import Generator, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, TypeVar

import cv2
import numpy as np

from afvnn_cli.bars import BarCrop
from afvnn_cli.errors import VideoError, VideoTruncatedError
from afvnn_cli.stabilise import GazeStabiliser
from afvnn_cli.video_files import check_video_file, is_sequence_pattern

T = TypeVar("T")


@dataclass(frozen=True)
class Frame:
    """One decoded frame: 0-based index, timestamp in seconds, uint8 gray image.

    ``gray`` is what the model reads (its size, gray). ``source`` is the frame as
    decoded, uint8 BGR at the input's own size (a gray input as BGR), for an output
    that shows the input (``--video``); None unless the source was asked for colour.
    """

    index: int
    time_s: float
    gray: np.ndarray
    source: np.ndarray | None = None


def _uint8(image: np.ndarray) -> np.ndarray:
    if image.dtype == np.uint16:
        return (image >> 8).astype(np.uint8)
    if image.dtype != np.uint8:
        return np.clip(image, 0, 255).astype(np.uint8)
    return image


def gray(image: np.ndarray) -> np.ndarray:
    """Any decoded image (gray, BGR, BGRA; 8 or 16 bit) as uint8 gray of its own size."""
    image = _uint8(image)
    if image.ndim == 3:
        channels = image.shape[2]
        if channels == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
        elif channels == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        else:
            image = image[:, :, 0]
    return image


def bgr(image: np.ndarray) -> np.ndarray:
    """Any decoded image (gray, BGR, BGRA; 8 or 16 bit) as uint8 BGR of its own size.

    A uint8 BGR image is returned as it is, not copied.
    """
    image = _uint8(image)
    if image.ndim == 2 or image.shape[2] == 1:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image


class Preparer(Protocol):
    """A stream's preparation of each gray image at its own size, before the resize."""

    def step(self, image: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class View:
    """How a source makes each decoded image the model's frame, before the resize.

    The models' ``black_bars`` (``crop_bars``: :mod:`afvnn_cli.bars`) and
    ``gaze_stabilisation`` (``stabilise``: :mod:`afvnn_cli.stabilise`), one for all the
    models of a run (:func:`afvnn_cli.pipeline.view_of`). The default reads frames as
    decoded.
    """

    stabilise: bool = False
    crop_bars: bool = False

    def preparer(self, size: tuple[int, int], fps: float | None) -> Preparer | None:
        """A fresh stream's preparation, or None when the view reads frames as decoded."""
        if self.crop_bars:
            return _CroppedView(BarCrop(fps), GazeStabiliser(size, fps) if self.stabilise
                                else None)
        return GazeStabiliser(size, fps) if self.stabilise else None


#: The view of a source that reads frames as decoded.
AS_DECODED = View()


class _CroppedView:
    """Black bars cropped, then the stabiliser, which starts once the crop is fixed: the
    frames before that (a fade in from black) pass whole and unwarped."""

    def __init__(self, crop: BarCrop, stabiliser: GazeStabiliser | None):
        self.crop, self.stabiliser = crop, stabiliser

    def step(self, image: np.ndarray) -> np.ndarray:
        image = self.crop.step(image)
        if self.stabiliser is None or not self.crop.decided:
            return image
        return self.stabiliser.step(image)


def make_frame(index: int, time_s: float, image: np.ndarray, size: tuple[int, int],
               colour: bool = False, prepare: Preparer | None = None) -> Frame:
    """The :class:`Frame` of a decoded ``image``: gray at ``size`` for the model.

    With ``colour`` the image is kept too, as BGR at its own size (``source``);
    without, nothing but the model's frame is made. Every kind of source (video,
    in-memory frames, bag, live feed) makes its frames here, so the model reads
    the same gray whether or not colour is kept. ``prepare``, one per stream
    (:meth:`View.preparer`), crops or warps the gray image at its own size before the
    resize; ``source`` stays as decoded.
    """
    image_gray = gray(image)
    if prepare is not None:
        image_gray = prepare.step(image_gray)
    return Frame(index, time_s, resize(image_gray, size), bgr(image) if colour else None)


def resize(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """A uint8 gray image at ``size`` = (width, height), contiguous."""
    if (image.shape[1], image.shape[0]) != size:
        # INTER_AREA averages when shrinking; when enlarging it equals bilinear.
        image = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(image)


def frame_time(index: int, fps: float | None) -> float:
    """Seconds of frame ``index`` at ``fps``; the index itself when the source states none."""
    return index / fps if fps else float(index)


def _parse_source(source: str | int | os.PathLike[str]) -> str | int:
    if isinstance(source, int):
        return source
    text = os.fspath(source)
    if text.isdigit():
        return int(text)
    return text


def describe_source(source: str | int | os.PathLike[str]) -> str:
    """A short name for a source: the file name, ``camera N``, or the URL."""
    parsed = _parse_source(source)
    if isinstance(parsed, int):
        return f"camera {parsed}"
    if "://" in parsed:
        return parsed
    return Path(parsed).name


class VideoSource:
    """Open a file path, a camera index (``0`` or ``"0"``) or a stream URL.

    Parameters
    ----------
    source
        What to open.
    size
        Output (width, height) of every frame.
    decode_threads
        See :meth:`_open`.
    colour
        Keep each frame as decoded (BGR, own size) in :attr:`Frame.source`.
    view
        How each image is prepared before the resize (:class:`View`: bars cropped,
        shake undone); by default, as decoded.

    Raises
    ------
    VideoError
        The source is missing, a directory, or not decodable.
    """

    def __init__(self, source: str | int | os.PathLike[str], size: tuple[int, int] = (128, 128),
                 decode_threads: int | None = None, colour: bool = False,
                 view: View = AS_DECODED):
        self.source = _parse_source(source)
        self.colour = colour
        self.view = view
        self.name = describe_source(source)
        self.size = size
        path = self.source if isinstance(self.source, str) and "://" not in self.source else None
        is_file = path is not None
        if path is not None:
            check_video_file(path)
        self._is_file = is_file
        self._cap = self._open(decode_threads)
        if not self._cap.isOpened():
            self._cap.release()
            what = "camera" if isinstance(self.source, int) else "video"
            raise VideoError(f"cannot open {what}: {self.source}")
        fps = self._cap.get(cv2.CAP_PROP_FPS)
        # Containers report 0, NaN or absurd rates when they carry none; then time = index.
        self.fps: float | None = fps if math.isfinite(fps) and 0 < fps < 10000 else None
        if path is not None and not Path(path).exists() and is_sequence_pattern(Path(path)):
            self.fps = None  # FFmpeg's image2 reader makes up 25 fps; the images carry none
        count = self._cap.get(cv2.CAP_PROP_FRAME_COUNT)
        self.frame_count: int | None = (
            int(count) if math.isfinite(count) and count > 0 and is_file else None
        )
        self.input_width = int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.input_height = int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT))

    def _open(self, decode_threads: int | None) -> cv2.VideoCapture:
        """Open the source; ``decode_threads`` caps FFmpeg's decoder threads for a file.

        FFmpeg decodes on as many threads as there are cores by default. A batch
        worker asks for one, so that ``--jobs N`` keeps N cores busy rather than
        N workers fighting over every core. Sources FFmpeg does not open (an image
        sequence pattern) fall back to OpenCV's own choice of backend.
        """
        if decode_threads is not None and self._is_file:
            cap = cv2.VideoCapture(self.source, cv2.CAP_FFMPEG,
                                   [cv2.CAP_PROP_N_THREADS, decode_threads])
            if cap.isOpened():
                return cap
            cap.release()
        return cv2.VideoCapture(self.source)

    def time_of(self, index: int) -> float:
        return frame_time(index, self.fps)

    def __iter__(self) -> Iterator[Frame]:
        """Yield frames in decode order: :meth:`frames` of :meth:`images`.

        Raises
        ------
        VideoError, VideoTruncatedError
            As :meth:`images`.
        """
        return self.frames(self.images())

    def images(self) -> Generator[np.ndarray, None, None]:
        """Yield the decoded images in decode order at the video's own size.

        In gray, converted as decoded; with :attr:`colour`, as OpenCV decodes them (BGR).

        Raises
        ------
        VideoError
            No frame could be decoded at all.
        VideoTruncatedError
            Decoding stopped well before the container's stated frame count; the
            images before the damage have been yielded.
        """
        count = 0
        try:
            while True:
                ok, image = self._cap.read()
                if not ok or image is None or image.size == 0:
                    break
                yield image if self.colour else gray(image)
                count += 1
        finally:
            self._cap.release()
        if count == 0:
            raise VideoError(f"no frames could be decoded from {self.name}")
        # Containers often over-state the count by a frame or two; only a clear
        # shortfall means damage.
        if self.frame_count and count < self.frame_count - max(2, self.frame_count // 50):
            raise VideoTruncatedError(
                f"{self.name}: decoding stopped at frame {count} of {self.frame_count} "
                "(file truncated or corrupt); the frames before it were processed"
            )

    @property
    def is_live(self) -> bool:
        """A camera or a stream: it delivers frames at its own pace, read or not."""
        return not self._is_file

    def frames(self, images: Iterable[np.ndarray]) -> Generator[Frame, None, None]:
        """Number, time and resize the images of :meth:`images` (perhaps read ahead).

        Kept apart from decoding so that a reader thread can decode and convert to
        gray while the resize runs on the consumer's thread, beside the model: the
        work then splits more evenly over two cores (docs/performance.md).
        """
        prepare = self.view.preparer(self.size, self.fps)
        for index, image in enumerate(images):
            yield make_frame(index, self.time_of(index), image, self.size, self.colour,
                             prepare)

    def close(self) -> None:
        self._cap.release()

    def __enter__(self) -> VideoSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# How often a reader blocked on a full queue checks whether the consumer has gone.
_POLL_S = 0.05


def prefetch(items: Iterable[T], depth: int = 4, batch: int = 1) -> Generator[T, None, None]:
    """Iterate ``items`` on a reader thread, at most ``depth`` hand-overs ahead of the caller.

    Decoding (OpenCV releases the GIL) then overlaps with the caller's work. The
    items arrive in order; an exception raised by ``items`` (``VideoError``,
    ``VideoTruncatedError``, anything) is re-raised here after the items produced
    before it. The reader thread is joined whenever this generator ends:
    exhausted, failed, closed early (``close()``, ``break``, garbage collection)
    or interrupted by Ctrl-C; ``items``, if a generator, is closed on the reader
    thread, so a :class:`VideoSource` always releases its capture. The join waits
    for the frame being decoded; if the source itself hangs (a stalled stream), a
    further Ctrl-C interrupts the join and leaves the daemon thread behind.

    Parameters
    ----------
    items
        Any iterable; it is only touched by the reader thread.
    depth
        Capacity of the queue between the threads (>= 1).
    batch
        Most items per hand-over (>= 1). While the caller is busy (the queue not
        empty) the reader gathers up to ``batch`` items and hands them over at once;
        a hand-over costs two lock round trips and GIL switches, ~50 us of CPU,
        as much as decoding a small frame. While the caller waits, each item goes
        at once. At most ``(depth + 1) * batch`` items are held.
    """
    if depth < 1:
        raise ValueError(f"prefetch depth must be >= 1, got {depth}")
    if batch < 1:
        raise ValueError(f"prefetch batch must be >= 1, got {batch}")
    # (items, last, error): the reader's hand-overs; ``last`` ends the iteration.
    slots: queue.Queue[tuple[list[T], bool, BaseException | None]] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def put(entry: tuple[list[T], bool, BaseException | None]) -> bool:
        while not stop.is_set():
            try:
                slots.put(entry, timeout=_POLL_S)
                return True
            except queue.Full:
                continue
        return False

    def read() -> None:
        source = iter(items)
        group: list[T] = []
        try:
            for item in source:
                group.append(item)
                if len(group) >= batch or slots.empty():
                    if not put((group, False, None)):
                        return
                    group = []
            put((group, True, None))
        except BaseException as exc:  # handed to the consumer, re-raised there
            put((group, True, exc))
        finally:
            close = getattr(source, "close", None)
            if close is not None:
                close()

    reader = threading.Thread(target=read, name="afvnn-prefetch", daemon=True)
    reader.start()
    try:
        while True:
            group, last, error = slots.get()
            yield from group
            if last:
                if error is not None:
                    raise error
                return
    finally:
        stop.set()
        reader.join()


class LiveFeed:
    """A live source's images on a reader thread; the oldest dropped when the caller lags.

    A camera delivers frames at its own rate whether or not they are taken. Queued
    without bound, every decision would come later than the one before; so the
    reader keeps at most ``depth`` images waiting, and an image arriving at a full
    queue pushes out the oldest one, counted in :attr:`dropped`. Iterating yields
    ``(index, image)``: the frame number as delivered (gaps where frames were
    dropped), so that ``time_s`` stays the source's time. Errors of ``images`` are
    re-raised after the images before them, and the reader thread is joined when
    the iteration ends, as for :func:`prefetch`.

    Attributes
    ----------
    delivered
        Images the source delivered.
    dropped
        Images pushed out unprocessed because ``depth`` were already waiting.
    queued
        Images that arrived while the caller was busy, so waited before being taken.
    """

    def __init__(self, images: Iterable[np.ndarray], depth: int = 2):
        if depth < 1:
            raise ValueError(f"live feed depth must be >= 1, got {depth}")
        self._images, self._depth = images, depth
        self.delivered = self.dropped = self.queued = 0

    def __iter__(self) -> Generator[tuple[int, np.ndarray], None, None]:
        waiting: collections.deque[tuple[int, np.ndarray]] = collections.deque()
        ready = threading.Condition()
        stop = threading.Event()
        state: dict[str, object] = {"done": False, "error": None, "idle": False}

        def read() -> None:
            source = iter(self._images)
            try:
                for index, image in enumerate(source):
                    if stop.is_set():
                        return
                    with ready:
                        self.delivered += 1
                        if len(waiting) >= self._depth:
                            waiting.popleft()
                            self.dropped += 1
                        if waiting or not state["idle"]:
                            self.queued += 1
                        waiting.append((index, image))
                        ready.notify()
            except BaseException as exc:  # handed to the consumer, re-raised there
                state["error"] = exc
            finally:
                close = getattr(source, "close", None)
                if close is not None:
                    close()
                with ready:
                    state["done"] = True
                    ready.notify()

        reader = threading.Thread(target=read, name="afvnn-live", daemon=True)
        reader.start()
        try:
            while True:
                with ready:
                    state["idle"] = True
                    while not waiting and not state["done"]:
                        ready.wait(_POLL_S)
                    state["idle"] = False
                    item = waiting.popleft() if waiting else None
                if item is None:
                    if state["error"] is not None:
                        raise state["error"]  # type: ignore[misc]
                    return
                yield item
        finally:
            stop.set()
            reader.join()

