"""What gaze stabilisation and cropping black bars cost per frame, against neither, side by side.

Makes the model's 128x128 frames (:func:`afvnn_cli.video.make_frame`: gray, resize) from
300 frames of a shaking textured view at 320x240 (the approach suite's size), 640x480,
1280x720 and 1920x1080, without and with a :class:`~afvnn_cli.stabilise.GazeStabiliser`,
and for the views it shrinks first (:data:`~afvnn_cli.stabilise.WORK_SCALE`) with one that
warps at the source's own size, as round 10's did; the 320x240 and 1280x720 views boxed
(bars of 1/8 of the width at the sides, 4:3 in 16:9) whole and with their bars cropped
(``black_bars: crop``), stabilised or not; and steps ``forward-camera``'s model on the
128x128 frames for scale. All interleaved over ``--repeats`` rounds so that the
machine's load falls on all alike. With ``--real DIR`` (by default the shared real
clips beside the repository, when they are there; read in place, never copied) the
first 150 frames of each of its clips are timed too, in two groups: those the stabiliser
leaves at their size and those it shrinks first. Prints the median milliseconds per frame::

    python benchmarks/stabilise_cost.py [--repeats 5] [--real DIR]
"""

from __future__ import annotations

import argparse
import itertools
import math
import statistics
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from afvnn_cli import stabilise
from afvnn_cli.batch import find_videos
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import load_params
from afvnn_cli.video import VideoSource, View, make_frame

REPO = Path(__file__).resolve().parents[1]
REAL = REPO.parent / "shared" / "data" / "real-clips"
FRAMES = 300
REAL_FRAMES = 150


def shaken(width: int, height: int, seed: int = 0) -> list[np.ndarray]:
    """A blurred random texture seen by a camera shaking 1-3 px a frame (AR(1))."""
    rng = np.random.default_rng(seed)
    scene = cv2.GaussianBlur(rng.random((height + 40, width + 40), dtype=np.float32) * 255,
                             (0, 0), 2)
    shift, out = np.zeros(2), []
    for _ in range(FRAMES):
        shift = 0.5 * shift + rng.normal(0, 2, 2)
        dx, dy = np.clip(np.round(shift), -20, 20).astype(int)
        out.append(scene[20 + dy:20 + dy + height, 20 + dx:20 + dx + width].astype(np.uint8))
    return out


def real_clips(folder: Path) -> list[tuple[list[np.ndarray], float]]:
    """The first REAL_FRAMES gray frames and the frame rate of each video in ``folder``."""
    clips = []
    for path in find_videos(folder):
        with VideoSource(path) as video:
            clips.append((list(itertools.islice(video.images(), REAL_FRAMES)),
                          video.fps or 30.0))
    return clips


def per_frame(go: Callable[[], int]) -> float:
    start = time.perf_counter()
    frames = go()
    return (time.perf_counter() - start) / frames * 1000


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--real", type=Path, default=REAL if REAL.is_dir() else None)
    args = ap.parse_args()
    size = (128, 128)
    views = {f"{w}x{h}": shaken(w, h) for w, h in ((320, 240), (640, 480), (1280, 720),
                                                   (1920, 1080))}
    params = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    small = [make_frame(i, i / 30, f, size).gray for i, f in enumerate(views["320x240"])]

    def frames(clips: list[tuple[list[np.ndarray], float]],
               work_scale: float | None) -> Callable[[], int]:
        """Make the frames, stabilised at up to ``work_scale`` times the model's size."""
        return made(clips, lambda fps: None if work_scale is None
                    else stabilise.GazeStabiliser(size, fps, work_scale))

    def made(clips: list[tuple[list[np.ndarray], float]],
             preparer: Callable[[float], Any]) -> Callable[[], int]:
        """Make the frames, each clip prepared by a fresh ``preparer(fps)``."""
        def go() -> int:
            for images, fps in clips:
                prepare = preparer(fps)
                for i, image in enumerate(images):
                    make_frame(i, i / fps, image, size, prepare=prepare)
            return sum(len(images) for images, _ in clips)
        return go

    def model() -> int:
        m = AFVNNModel(params)
        m.set_frame_rate(30.0)
        for f in small:
            m.step(f[None])
        return len(small)

    least = (size[0] * stabilise.WORK_SCALE, size[1] * stabilise.WORK_SCALE)

    def shrunk(image: np.ndarray) -> bool:
        return stabilise.shrink_factor((image.shape[1], image.shape[0]), least) > 1

    groups = {name: [(images, 30.0)] for name, images in views.items()}
    if args.real is not None:
        clips = real_clips(args.real)
        for name, mine in (("real clips left at their size", False),
                           ("real clips shrunk first", True)):
            chosen = [c for c in clips if shrunk(c[0][0]) is mine]
            if chosen:
                groups[f"{name} ({len(chosen)})"] = chosen
    variants: dict[str, Callable[[], int]] = {}
    for name, clips_ in groups.items():
        variants[f"{name}: gray + resize"] = frames(clips_, None)
        variants[f"{name}: gray + stabilise + resize"] = frames(clips_, stabilise.WORK_SCALE)
        if any(shrunk(images[0]) for images, _ in clips_):
            variants[f"{name}: the same, warped at the source's own size"] = frames(
                clips_, math.inf)
    for name in ("320x240", "1280x720"):
        images = views[name]
        bar = images[0].shape[1] // 6  # 1/8 of the boxed width on each side
        boxed = [([np.pad(image, ((0, 0), (bar, bar))) for image in images], 30.0)]
        variants[f"{name} boxed: gray + resize, bars kept"] = frames(boxed, None)
        for stabilised in (False, True):
            view = View(stabilise=stabilised, crop_bars=True)
            what = "crop bars + stabilise" if stabilised else "crop bars"
            variants[f"{name} boxed: gray + {what} + resize"] = made(
                boxed, lambda fps, view=view: view.preparer(size, fps))
    variants["forward-camera's model on the 128x128 frames"] = model
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(args.repeats):
        for name, go in variants.items():
            times[name].append(per_frame(go))
    print(f"| making a frame ({args.repeats} repeats, medians) | ms per frame |")
    print("|---|---|")
    for name, values in times.items():
        print(f"| {name} | {statistics.median(values):.3f} |")


if __name__ == "__main__":
    main()
