"""Decoded retina-size gray frames, cached per clip so that a re-run does not decode again.

Parameter search evaluates a model hundreds of times over the same clips; decoding
costs several times more than the model (docs/performance.md). :func:`load_frames`
decodes a video once into exactly the frames the pipeline feeds the model (gray,
then INTER_AREA to the retina size: :class:`~afvnn_cli.video.VideoSource`) and keeps
them in a cache folder, one uncompressed ``.npz`` per clip and retina size.

An entry is named after the clip's path and keyed by its size, modification time,
the retina size and how the frames were made (``gaze_stabilisation``, ``black_bars``), so
an edited or replaced video is decoded again. It is
written under a temporary name and renamed when complete; one that cannot be
read back whole (truncated, its zip CRC wrong, another key) is decoded again and
replaced, never trusted. Uncompressed because reading it back then costs
~15 ms of CPU per 1,000 frames against ~85 ms for ``savez_compressed``, at
twice the disk (16 KiB per 128x128 frame).

Example, from a checkout::

    clip = load_frames("sample_videos/looming_disc.mp4", cache_dir="/tmp/frames")
    clip.frames.shape, clip.fps                    # ((150, 128, 128), 25.0)
"""

from __future__ import annotations

import hashlib
import os
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from afvnn_cli.atomic import AtomicFile
from afvnn_cli.errors import OutputError
from afvnn_cli.video import AS_DECODED, VideoSource, View, describe_source, frame_time

#: Bumped when an entry's layout or the decoding changes; older entries are then ignored.
FORMAT = 3


@dataclass(frozen=True)
class ClipFrames:
    """A clip's decoded frames and what the pipeline knows of its source.

    Attributes
    ----------
    frames
        ``(T, H, W)`` uint8, read-only: frame ``t`` is what the model's ``step`` gets.
    fps
        The container's frame rate; None when it states none (then time = index).
    name
        The clip's short name (its file name), as in a run's ``RunInfo.source``.
    input_width, input_height
        The video's own frame size.
    frame_count
        The frame count the container states (None when it states none).
    view
        How each frame was made before the resize (:class:`~afvnn_cli.video.View`).
    """

    frames: np.ndarray
    fps: float | None
    name: str
    input_width: int
    input_height: int
    frame_count: int | None
    view: View = AS_DECODED

    def time_of(self, index: int) -> float:
        """Seconds of frame ``index`` (the index itself when the clip has no fps)."""
        return frame_time(index, self.fps)


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/afvnn/frames``, or ``~/.cache/afvnn/frames``."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "afvnn" / "frames"


def _key(st: os.stat_result, size: tuple[int, int], view: View) -> np.ndarray:
    return np.array([FORMAT, st.st_size, st.st_mtime_ns, *size, view.stabilise, view.crop_bars],
                    dtype=np.int64)


def entry_path(path: str | os.PathLike[str], size: tuple[int, int] = (128, 128),
               cache_dir: str | os.PathLike[str] | None = None,
               view: View = AS_DECODED) -> Path:
    """Where the cache entry of ``path`` at ``size`` = (width, height) lives."""
    real = os.path.realpath(path)
    shape = (f"{size[0]}x{size[1]}" + ("-stabilised" if view.stabilise else "")
             + ("-cropped" if view.crop_bars else ""))
    digest = hashlib.sha256(f"{real}\0{shape}".encode()).hexdigest()[:16]
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return folder / f"{Path(real).stem}-{shape}-{digest}.npz"


def load_frames(path: str | os.PathLike[str], *, size: tuple[int, int] = (128, 128),
                cache_dir: str | os.PathLike[str] | None = None,
                decode_threads: int | None = None, view: View = AS_DECODED) -> ClipFrames:
    """The frames of the video at ``path`` at retina ``size``, from the cache when valid.

    Parameters
    ----------
    path
        A video file (an image-sequence pattern is decoded but not cached: it has no
        single size and mtime to key on).
    size
        Retina (width, height), e.g. ``(params.width, params.height)``.
    cache_dir
        The cache folder, created if missing (default :func:`default_cache_dir`).
    decode_threads
        Caps FFmpeg's decoder threads on a miss (a batch worker asks for one).
    view
        How each frame is made before the resize, as the models' tables ask
        (:class:`~afvnn_cli.video.View`, :func:`afvnn_cli.pipeline.view_of`).

    Raises
    ------
    VideoError, VideoTruncatedError
        As decoding the video does; a damaged video is never cached.
    OutputError
        The cache folder cannot be created or written.
    """
    try:
        key = _key(os.stat(path), size, view)
    except OSError:
        key = None  # missing (VideoSource names it) or a sequence pattern
    entry = entry_path(path, size, cache_dir, view) if key is not None else None
    if entry is not None and key is not None:
        cached = _read(entry, key, describe_source(path))
        if cached is not None:
            return cached
    clip = _decode(path, size, decode_threads, view)
    if entry is not None and key is not None:
        _write(entry, clip, key)
    return clip


def _decode(path: str | os.PathLike[str], size: tuple[int, int],
            decode_threads: int | None, view: View) -> ClipFrames:
    with VideoSource(path, size, decode_threads, view=view) as video:
        stack = [frame.gray for frame in video]
    frames = np.stack(stack)  # VideoSource raises on a video without frames
    frames.flags.writeable = False
    return ClipFrames(frames, video.fps, video.name, video.input_width, video.input_height,
                      video.frame_count, view)


def _read(entry: Path, key: np.ndarray, name: str) -> ClipFrames | None:
    """The entry's clip, or None when it is missing, damaged or of another key."""
    try:
        with np.load(entry, allow_pickle=False) as z:
            if not np.array_equal(z["key"], key):
                return None
            frames = z["frames"]  # reading it whole checks the zip's CRC-32
            meta = z["meta"]
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None
    if frames.dtype != np.uint8 or frames.ndim != 3 or meta.shape != (4,) or \
            frames.shape[1:] != (key[4], key[3]):
        return None
    fps, width, height, count = (float(v) for v in meta)
    frames.flags.writeable = False
    return ClipFrames(frames, fps if fps > 0 else None, name, int(width), int(height),
                      int(count) if count > 0 else None,
                      View(stabilise=bool(key[5]), crop_bars=bool(key[6])))


def _write(entry: Path, clip: ClipFrames, key: np.ndarray) -> None:
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create cache folder {entry.parent}: "
                          f"{exc.strerror or exc}") from None
    meta = np.array([clip.fps or 0.0, clip.input_width, clip.input_height,
                     clip.frame_count or 0], dtype=np.float64)
    out = AtomicFile(entry, "wb")
    try:
        np.savez(out.file, key=key, frames=clip.frames, meta=meta)
    except OSError as exc:
        out.abort()
        raise OutputError(f"cannot write cache entry {entry}: {exc.strerror or exc}") from None
    except BaseException:
        out.abort()
        raise
    out.commit()
