"""Labelled clips for tuning, videos and ROS 2 bags: found and matched as ``afvnn batch``
does, decoded once.

Each clip is decoded once to the model's input frames (uint8 gray at the table's
size) and kept in memory; every trial then runs the model on those arrays, not
on the video.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from afvnn_cli.batch import VIDEO_EXTENSIONS, find_videos, match_labels
from afvnn_cli.errors import AfvnnError, LabelsError, OutputError, VideoError
from afvnn_cli.frame_cache import load_frames
from afvnn_cli.labels import read_labels
from afvnn_cli.rosbag import BagSource, is_bag
from afvnn_cli.video import AS_DECODED, VideoSource, View

Region = tuple[int, int]


@dataclass(frozen=True)
class Clip:
    """One labelled clip: its name, file, true regions (``()``: a negative), fps and frames."""

    name: str
    path: str
    truth: tuple[Region, ...]
    fps: float | None
    frames: np.ndarray = field(repr=False)  # (N, H, W) uint8, read-only
    #: The FOLDER it came from (folds are stratified by folder as well as by kind).
    source: str = ""

    @property
    def positive(self) -> bool:
        return bool(self.truth)


@dataclass(frozen=True)
class Source:
    """A folder of videos and the labels file that goes with it."""

    folder: str
    labels: str


def pair_sources(folders: Sequence[str], labels: Sequence[str]) -> list[Source]:
    """Pair each FOLDER with its labels: given in the same order, or ``FOLDER/labels.csv``.

    Raises
    ------
    LabelsError
        As many ``--labels`` as folders are needed (or none).
    """
    if not labels:
        return [Source(f, str(Path(f) / "labels.csv")) for f in folders]
    if len(labels) != len(folders):
        raise LabelsError(f"give one --labels per FOLDER ({len(folders)}), or none to read "
                          f"FOLDER/labels.csv; got {len(labels)}")
    return [Source(f, lab) for f, lab in zip(folders, labels, strict=True)]


@dataclass(frozen=True)
class Planned:
    """A clip to decode: its name, file and true regions."""

    name: str
    path: Path
    truth: tuple[Region, ...]
    source: str = ""


def plan_clips(sources: Sequence[Source], warn: Callable[[str], None]) -> list[Planned]:
    """The labelled videos of every source, named uniquely (``folder/name`` when several).

    Unlabelled videos are left out, and a labelled video not found is left out
    with a warning, as ``afvnn batch`` leaves both out of its totals.

    Raises
    ------
    VideoError, LabelsError
        A missing folder or labels file, a malformed label, or no labelled video at all.
    """
    planned: list[Planned] = []
    prefixes = _prefixes([s.folder for s in sources])
    for source, prefix in zip(sources, prefixes, strict=True):
        videos = find_videos(source.folder)
        labels = read_labels(source.labels)
        if not videos:
            raise VideoError(f"no videos ({', '.join(sorted(VIDEO_EXTENSIONS))}) under "
                             f"{source.folder}")
        entries = match_labels(source.folder, videos, labels)
        found = 0
        for e in entries:
            if e.truth is None:
                continue
            if e.path is None:
                warn(f"{source.labels}: {e.name} is labelled but not under {source.folder}; "
                     "left out")
                continue
            planned.append(Planned(prefix + e.name, e.path, tuple(e.truth), source.folder))
            found += 1
        if not found:
            raise LabelsError(f"none of the videos in {source.labels} is under {source.folder}")
    return planned


def _prefixes(folders: Sequence[str]) -> list[str]:
    if len(folders) == 1:
        return [""]
    names = [Path(f).resolve().name or "root" for f in folders]
    if len(set(names)) == len(names):
        return [n + "/" for n in names]
    return [f"{i + 1}:{n}/" for i, n in enumerate(names)]


def decode(path: Path, size: tuple[int, int], cache_dir: str | None = None,
           view: View = AS_DECODED) -> tuple[np.ndarray, float | None]:
    """Every frame of ``path`` as model input, ``(N, H, W)`` uint8 read-only, and the fps.

    A ROS 2 bag (``.mcap``) gives its only image topic's frames and the frame rate
    of their header stamps, as ``afvnn batch`` reads it. With ``cache_dir`` a
    video's frames come from the frame cache
    (:func:`afvnn_cli.frame_cache.load_frames`), decoded and stored there on a
    miss; bags bypass the cache, as in ``afvnn batch``. ``view``: how each frame is made
    before the resize, as the table asks (:func:`afvnn_cli.pipeline.view_of`).

    Raises
    ------
    AfvnnError
        The video cannot be opened, holds no frame, or stops early (truncated); the
        bag has no image topic or several.
    """
    if is_bag(path):
        source: BagSource | VideoSource = BagSource(path, size=size, view=view)
    elif cache_dir is not None:
        clip = load_frames(path, size=size, cache_dir=cache_dir, decode_threads=1,
                           view=view)
        return clip.frames, clip.fps
    else:
        source = VideoSource(path, size, decode_threads=1, view=view)
    frames = np.stack([f.gray for f in source])
    frames.flags.writeable = False
    return frames, source.fps


def load_clips(planned: Sequence[Planned], size: tuple[int, int], jobs: int,
               warn: Callable[[str], None], cache_dir: str | None = None,
               view: View = AS_DECODED) -> list[Clip]:
    """Decode every planned clip on ``jobs`` threads; a clip that fails is left out, warned.

    ``cache_dir``: read and fill the frame cache there (:func:`decode`).

    Raises
    ------
    VideoError
        No clip could be decoded.
    """
    def one(p: Planned) -> Clip | None:
        try:
            frames, fps = decode(p.path, size, cache_dir, view)
        except OutputError:
            raise
        except AfvnnError as exc:
            warn(f"{p.name}: {exc}; left out")
            return None
        return Clip(p.name, str(p.path), p.truth, fps, frames, p.source)

    with ThreadPoolExecutor(max(1, jobs)) as pool:
        clips = [c for c in pool.map(one, planned) if c is not None]
    if not clips:
        raise VideoError("no labelled clip could be decoded")
    return clips
