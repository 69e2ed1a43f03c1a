"""Checks on a video path before OpenCV sees it, so that every refusal is one clear line.

OpenCV's FFmpeg backend happily opens a single PNG or JPEG as a one-frame "video";
a run over it can never raise an alarm, so a still image is refused. An image
sequence is given, as OpenCV expects, by a printf pattern (``frame%03d.png``),
a path that does not exist as such.
"""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

from afvnn_cli.errors import VideoError

# Leading bytes of single-image formats; no video container starts with these.
_IMAGE_MAGIC = (
    (b"\x89PNG\r\n\x1a\n", "PNG"),
    (b"\xff\xd8\xff", "JPEG"),
    (b"BM", "BMP"),
    (b"II*\x00", "TIFF"),
    (b"MM\x00*", "TIFF"),
)
# A raw Motion-JPEG stream starts like a JPEG but is a video.
_MJPEG_SUFFIXES = (".mjpeg", ".mjpg")
_SEQUENCE = re.compile(r"%0?\d*d")


def still_image_kind(path: Path) -> str | None:
    """The format name if ``path`` holds a single still image (by its leading bytes), else None."""
    try:
        with path.open("rb") as f:
            head = f.read(16)
    except OSError:
        return None  # unreadable: left to the permission check and OpenCV
    if head[:4] == b"RIFF" and head[8:12] == b"WEBP":
        return "WebP"
    for magic, kind in _IMAGE_MAGIC:
        if head.startswith(magic):
            if kind == "JPEG" and path.suffix.lower() in _MJPEG_SUFFIXES:
                return None
            return kind
    return None


def is_sequence_pattern(path: Path) -> bool:
    """True for an image-sequence pattern such as ``dir/frame%03d.png`` in an existing dir."""
    return bool(_SEQUENCE.search(path.name)) and path.parent.is_dir()


def check_video_file(source: str) -> None:
    """Refuse a file path that cannot be a video, naming the reason.

    Raises
    ------
    VideoError
        Missing, a directory, unreadable, or a still image.
    """
    path = Path(source)
    if not path.exists():
        if is_sequence_pattern(path):
            return  # OpenCV expands it; no matching file: "cannot open video"
        raise VideoError(f"video not found: {source}")
    if path.is_dir():
        raise VideoError(f"is a directory, not a video: {source} (for every video in it: "
                         f"afvnn batch {shlex.quote(source)})")
    if not os.access(path, os.R_OK):
        raise VideoError(f"cannot read video (permission denied): {source}")
    kind = still_image_kind(path)
    if kind is not None:
        raise VideoError(f"is a {kind} image, not a video: {source} (give an image sequence "
                         "as a pattern, e.g. frame%03d.png)")
