"""``--video``: the input video with the detection drawn over it, written atomically.

Each input frame is written in its own colour (BGR as decoded; a gray input
as gray), at the input's own size and fps, with, per model:

- a red border while the alarm (Eq. 17) is on: the first model's is the outer
  band, a second model's the band inside it, in that model's colour;
- a strip chart along the bottom of the membrane potential (white) and the
  threshold (yellow) of the last frames, with the spikes as green ticks;
- for AFVNN, the direction of Eq. (11)-(14) as an arrow from the image centre
  and the winning block of Eq. (13), (14) outlined;
- the frame number and time, top left; with ``--labels``, a blue bar along the
  top while the frame lies in a true region, marked ``true collision``.

Codecs (OpenCV's ``VideoWriter``, chosen by suffix): ``.webm`` is VP8, which
browsers play; ``.mp4`` is H.264 (``avc1``) where OpenCV's FFmpeg has that
encoder, else MPEG-4 Part 2 (``mp4v``), which players such as VLC play but
browsers do not; ``.avi`` is Motion JPEG. The file is written under a temporary
name beside the target and renamed when the run closes; an aborted run leaves
nothing.

Several models of one decode share one video (:meth:`AnnotatedVideo.sink`);
the frame is drawn once every model has its record for it.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from afvnn_cli.atomic import check_writable, temp_beside
from afvnn_cli.errors import OutputError
from afvnn_cli.writers.base import RunInfo

Region = tuple[int, int]

#: Suffix -> fourccs to try, in order; the first OpenCV can open is used.
CODECS: dict[str, tuple[str, ...]] = {".webm": ("VP80",), ".mp4": ("avc1", "mp4v"),
                                      ".avi": ("MJPG",)}
RED = (0, 0, 255)  # BGR
#: The band of a second model, inside the red one (BGR).
SECOND_BAND = (255, 0, 255)
TRUTH_BAR = (178, 114, 0)  # Okabe-Ito blue, BGR
POTENTIAL_LINE = (255, 255, 255)
THRESHOLD_LINE = (0, 215, 255)
SPIKE_TICK = (115, 158, 0)
#: Frames the strip chart shows.
CHART_FRAMES = 100


def border_width(width: int, height: int) -> int:
    """The alarm border's thickness in pixels: 1/40 of the shorter side, at least 3."""
    return max(3, min(width, height) // 40)


def codec_for(path: str | os.PathLike[str]) -> tuple[str, ...]:
    """The fourccs tried for ``path``'s suffix.

    Raises
    ------
    OutputError
        A suffix with no codec here.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in CODECS:
        raise OutputError(f"cannot write a video as {suffix or 'no suffix'!r}: {path} (use "
                          ".webm to play in browsers, .mp4 or .avi)")
    return CODECS[suffix]


class _Part:
    """One model's sink of an :class:`AnnotatedVideo`."""

    def __init__(self, owner: AnnotatedVideo, index: int):
        self.owner, self.index = owner, index

    def open(self, info: RunInfo) -> None:
        self.owner.part_opened(self.index, info)

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        self.owner.part_wrote(self.index, record, frame)

    def close(self, partial: bool = False) -> None:
        self.owner.part_closed(self.index)

    def abort(self) -> None:
        self.owner.abort()

    #: The pipeline hands this sink the frame as decoded (``Frame.source``: BGR, the
    #: input's size), not the model's; the source keeps it only when a sink asks.
    wants_source = True


class AnnotatedVideo:
    """The annotated video of one run; feed model ``i``'s records to ``sink(name_i)``.

    Parameters
    ----------
    path
        Target file (``.webm``, ``.mp4`` or ``.avi``); checked now.
    models
        Model names, in the order their bands and charts are drawn.
    true_regions
        Labelled regions (inclusive frame pairs) to mark, or None.
    """

    def __init__(self, path: str | os.PathLike[str], models: Sequence[str],
                 true_regions: list[Region] | None = None):
        codec_for(path)
        self.path = check_writable(path)
        self.models = list(models)
        self.truth = true_regions or []
        self._parts = {m: _Part(self, i) for i, m in enumerate(self.models)}
        self._infos: dict[int, RunInfo] = {}
        self._pending: dict[int, dict[str, Any]] = {}
        self._history: list[list[tuple[float, float, int]]] = [[] for _ in self.models]
        self._closed: set[int] = set()
        self._writer: cv2.VideoWriter | None = None
        self._tmp: str | None = None
        self.fourcc: str | None = None

    def sink(self, model: str) -> _Part:
        """The sink to feed with ``model``'s records."""
        return self._parts[model]

    def part_opened(self, index: int, info: RunInfo) -> None:
        self._infos[index] = info

    def part_wrote(self, index: int, record: dict[str, Any], frame: Any) -> None:
        self._pending[index] = record
        if index == 0:
            self._image = frame
        if len(self._pending) == len(self.models):
            self._draw_and_write()
            self._pending = {}

    def part_closed(self, index: int) -> None:
        self._closed.add(index)
        if len(self._closed) == len(self.models):
            self._finish()

    def _open_writer(self, size: tuple[int, int]) -> None:
        info = self._infos[0]
        fps = info.fps or 25.0
        fd, tmp = temp_beside(self.path, suffix=".tmp" + self.path.suffix.lower())
        os.close(fd)
        self._tmp = tmp
        for fourcc in codec_for(self.path):
            with _quiet_stderr():
                writer = cv2.VideoWriter(tmp, cv2.VideoWriter.fourcc(*fourcc), fps, size)
            if writer.isOpened():
                self._writer, self.fourcc = writer, fourcc
                return
            writer.release()
        self.abort()
        raise OutputError(f"cannot write {self.path}: OpenCV has no encoder for "
                          f"{'/'.join(codec_for(self.path))}")

    def _draw_and_write(self) -> None:
        image = self._image
        if image is None:
            return
        # A copy: the image may be the caller's own array (in-memory frames).
        canvas = (np.array(image, dtype=np.uint8, order="C") if image.ndim == 3
                  else cv2.cvtColor(np.ascontiguousarray(image, dtype=np.uint8),
                                    cv2.COLOR_GRAY2BGR))
        h, w = canvas.shape[:2]
        if self._writer is None:
            self._open_writer((w, h))
        records = [self._pending[i] for i in range(len(self.models))]
        draw_frame(canvas, records, self.models, self._history, self.truth,
                   [self._infos[i] for i in range(len(self.models))])
        assert self._writer is not None
        self._writer.write(canvas)

    def _finish(self) -> None:
        if self._writer is None:
            self.abort()
            return
        self._writer.release()
        self._writer = None
        try:
            os.chmod(self._tmp, 0o644)  # type: ignore[arg-type]
            os.replace(self._tmp, self.path)  # type: ignore[arg-type]
        except OSError as exc:
            self.abort()
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._tmp = None

    def abort(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        if self._tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(self._tmp)
            self._tmp = None


@contextlib.contextmanager
def _quiet_stderr() -> Iterator[None]:
    """Silence file descriptor 2 while OpenCV probes an encoder.

    FFmpeg and OpenCV print a probe that fails ("Could not find a valid device",
    "tag ... is not supported") straight to the descriptor, past Python; the
    fallback is expected and the user is told nothing they can act on.
    """
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def draw_frame(canvas: np.ndarray, records: Sequence[dict[str, Any]], models: Sequence[str],
               history: list[list[tuple[float, float, int]]], truth: Sequence[Region],
               infos: Sequence[RunInfo]) -> None:
    """Draw every model's overlay for one frame onto ``canvas`` (BGR, in place)."""
    h, w = canvas.shape[:2]
    band = border_width(w, h)
    frame = int(records[0]["frame"])
    for i, (record, mine) in enumerate(zip(records, history, strict=True)):
        mine.append((float(record.get("membrane_potential", 0.0)),
                     float(record.get("threshold", 0.0)), int(record.get("spike", 0))))
        del mine[:-CHART_FRAMES]
        if "direction_block" in record:
            _direction(canvas, record, infos[i], band)
    chart_h = max(24, h // 6)
    for i, mine in enumerate(history):
        top = h - band - (len(history) - i) * chart_h
        _chart(canvas, mine, band, top, w - 2 * band, chart_h, models[i])
    inside = band * len(records)  # below every model's band
    if any(a <= frame <= b for a, b in truth):
        bar = inside + max(6, h // 40)
        cv2.rectangle(canvas, (inside, inside), (w - inside - 1, bar), TRUTH_BAR, -1)
        _text(canvas, "true collision", (max(inside, w - inside - 130), bar + 16))
    time_s = float(records[0]["time_s"])
    _text(canvas, f"frame {frame}  {time_s:.2f} s" if infos[0].fps else f"frame {frame}",
          (inside + 4, inside + 34))
    # The bands last, so that nothing covers them.
    for i, record in enumerate(records):
        if record.get("alarm"):
            _band(canvas, i * band, band, RED if i == 0 else SECOND_BAND)


def _band(canvas: np.ndarray, inset: int, width: int, color: tuple[int, int, int]) -> None:
    """A frame ``width`` pixels wide, ``inset`` pixels in from the image's edge."""
    h, w = canvas.shape[:2]
    outer = canvas[inset:h - inset, inset:w - inset]
    outer[:width] = color
    outer[-width:] = color
    outer[:, :width] = color
    outer[:, -width:] = color


def _direction(canvas: np.ndarray, record: dict[str, Any], info: RunInfo, band: int) -> None:
    """The arrow of (X_lobh, X_lobv) from the centre; the winning block outlined."""
    from afvnn_cli.avcdm.direction import block_centres

    h, w = canvas.shape[:2]
    rows, cols = int(info.params.get("height", 128)) // 4, int(info.params.get("width", 128)) // 4
    centres = block_centres(rows, cols)
    block = int(record["direction_block"])
    if 0 <= block < len(centres):
        r, c = centres[block]
        y0, y1 = int((r - 4) / rows * h), int((r + 4) / rows * h)
        x0, x1 = int((c - 4) / cols * w), int((c + 4) / cols * w)
        cv2.rectangle(canvas, (x0, y0), (x1, y1), (0, 255, 255), 1)
    x_h, x_v = float(record.get("direction_h", 0.0)), float(record.get("direction_v", 0.0))
    size = np.hypot(x_h, x_v)
    if np.isfinite(size) and size > 0:
        # X_lobv < 0 is downward motion (Eq. 15); image rows grow downward.
        length = min(w, h) / 4
        centre = (w // 2, h // 2)
        tip = (int(centre[0] + x_h / size * length), int(centre[1] - x_v / size * length))
        cv2.arrowedLine(canvas, centre, tip, (0, 255, 255), 2, tipLength=0.25)


def _chart(canvas: np.ndarray, values: list[tuple[float, float, int]], x: int, top: int,
           width: int, height: int, name: str) -> None:
    """Potential and threshold of the last frames, spikes as ticks, over a dark strip."""
    strip = canvas[top:top + height, x:x + width]
    strip[...] = (strip * 0.35).astype(np.uint8)
    if not values:
        return
    potential = np.array([v[0] for v in values])
    threshold = np.array([v[1] for v in values])
    finite = potential[np.isfinite(potential)]
    hi = max(float(np.abs(finite).max()) if finite.size else 0.0, 0.5) * 1.2
    step = width / CHART_FRAMES

    def y(v: float) -> int:
        v = 0.0 if not np.isfinite(v) else min(max(v, -hi), hi)
        return int(top + height - 3 - (v / hi) * (height - 6) * 0.5 - (height - 6) * 0.5)

    for series, color in ((threshold, THRESHOLD_LINE), (potential, POTENTIAL_LINE)):
        pts = np.array([(int(x + k * step), y(v)) for k, v in enumerate(series)], np.int32)
        cv2.polylines(canvas, [pts], False, color, 1)
    for k, (_, _, spike) in enumerate(values):
        if spike:
            px = int(x + k * step)
            cv2.line(canvas, (px, top + height - 8), (px, top + height - 1), SPIKE_TICK, 2)
    _text(canvas, name, (x + 4, top + 14), scale=0.4)


def _text(canvas: np.ndarray, text: str, origin: tuple[int, int], scale: float = 0.5) -> None:
    cv2.putText(canvas, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(canvas, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1,
                cv2.LINE_AA)
