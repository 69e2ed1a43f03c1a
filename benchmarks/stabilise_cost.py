"""What gaze stabilisation costs per frame, against making the frame without it, side by side.

Makes the model's 128x128 frames (:func:`afvnn_cli.video.make_frame`: gray, resize) from
300 frames of a shaking textured view at 320x240 (the approach suite's size) and 640x480,
without and with a :class:`~afvnn_cli.stabilise.GazeStabiliser`, and steps
``forward-camera``'s model on the 128x128 frames for scale. All interleaved over
``--repeats`` rounds so that the machine's load falls on all alike. Prints the median
milliseconds per frame::

    python benchmarks/stabilise_cost.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import load_params
from afvnn_cli.stabilise import GazeStabiliser
from afvnn_cli.video import make_frame

REPO = Path(__file__).resolve().parents[1]
FRAMES = 300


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


def per_frame(go: Callable[[], None]) -> float:
    start = time.perf_counter()
    go()
    return (time.perf_counter() - start) / FRAMES * 1000


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    size = (128, 128)
    views = {f"{w}x{h}": shaken(w, h) for w, h in ((320, 240), (640, 480))}
    params = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    small = [make_frame(i, i / 30, f, size).gray for i, f in enumerate(views["320x240"])]

    def frames(images: list[np.ndarray], stabilise: bool) -> Callable[[], None]:
        def go() -> None:
            stabiliser = GazeStabiliser(size, 30.0) if stabilise else None
            for i, image in enumerate(images):
                make_frame(i, i / 30, image, size, stabiliser=stabiliser)
        return go

    def model() -> None:
        m = AFVNNModel(params)
        m.set_frame_rate(30.0)
        for f in small:
            m.step(f[None])

    variants: dict[str, Callable[[], None]] = {}
    for name, images in views.items():
        variants[f"{name}: gray + resize"] = frames(images, False)
        variants[f"{name}: gray + stabilise + resize"] = frames(images, True)
    variants["forward-camera's model on the 128x128 frames"] = model
    times: dict[str, list[float]] = {k: [] for k in variants}
    for _ in range(args.repeats):
        for name, go in variants.items():
            times[name].append(per_frame(go))
    print(f"| making a frame ({FRAMES} frames, {args.repeats} repeats, medians) | ms per frame |")
    print("|---|---|")
    for name, values in times.items():
        print(f"| {name} | {statistics.median(values):.3f} |")


if __name__ == "__main__":
    main()
