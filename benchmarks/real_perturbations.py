"""How the shipped configurations hold up when the real clips are filmed differently.

Each of the 24 real clips (``../shared/data/real-clips``, research use only: the copies
go to OUTDIR, never into the repository) is re-encoded as mp4v, then changed one way at
a time: half the resolution, contrast x 0.6, Gaussian noise of std 4 gray levels (drawn
anew for every frame, or kept on a frame that repeats the one before, as a camera's
noise is when a converter repeats its frames), black bars at the sides or above and
below (an eighth of the new side each), a dashcam's burned-in date, time and speed
readout, the centre 9:16 of each frame (portrait, as a phone held upright films), and a
lower frame rate (every n-th frame kept, n = round(fps / 15) or round(fps / 10): 30 fps
becomes 15 or 10, 25 becomes 12.5, 20 becomes 20 or 10), either as it is or averaged over
the n frames it stands for, as a slower camera whose shutter stays open for the whole
frame time would blur the motion, or written back at the source's rate with each kept
frame repeated n times (15 or 10 fps content in the source's file, as a rate conversion
for the web leaves it; re-encoded, so the repeats differ by the codec's noise), or
converted to 25 or 20 fps as a rate converter does it (at each output frame's time the
latest source frame: 30 fps loses every sixth or every third frame; clips at the target
rate or below are kept). Labels follow the frames. Each version is
scored by ``afvnn batch --tolerance 10`` as docs/evaluation.md scores the originals:
collisions hit (an alarm from 10 frames before the labelled region up to contact), how
many >= 3 frames before contact, and negatives alarmed. About a minute a version here:

    python benchmarks/real_perturbations.py [--real DIR] [--out OUTDIR]
                                            [--config "--params forward-camera" ...]
                                            [--variant NAME ...]
"""

from __future__ import annotations

import csv
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import cv2
import numpy as np
from hits import real_clip_parser, scored

Change = Callable[[np.ndarray], np.ndarray]
#: A frame whose 128 x 128 gray image differs from the last one's by less than this mean
#: |difference| (gray levels) repeats it: `forward-camera`'s `repeat_threshold`, so the
#: frames that the clock skips on the clip as shared are the ones that keep their noise.
REPEAT = 0.2
#: How a lower rate is made of the source's frames: every n-th kept, the n averaged,
#: every n-th kept and repeated n times at the source's rate, or a rate converter's
#: frames (at each output frame's time the latest source frame, so 30 fps becomes 25 by
#: dropping every sixth).
Thinning = Literal["drop", "average", "repeat", "convert"]


def _keep(frame: np.ndarray) -> np.ndarray:
    return frame


def _half(frame: np.ndarray) -> np.ndarray:
    h, w = frame.shape[:2]
    return cv2.resize(frame, (w // 4 * 2, h // 4 * 2), interpolation=cv2.INTER_AREA)


def _contrast(frame: np.ndarray) -> np.ndarray:
    mean = float(frame.mean())
    return np.clip((frame.astype(np.float32) - mean) * 0.6 + mean, 0, 255).astype(np.uint8)


def _noise(rng: np.random.Generator, held: bool = False) -> Change:
    """Gaussian noise of std 4 gray levels, drawn anew for every frame, or with ``held``
    only for a frame that differs from the one before it: a source frame that a rate
    converter repeated keeps its noise, as it would had the camera been the noisy one."""
    last: list[np.ndarray] = []  # the last source frame's 128 x 128 gray image, its noise

    def noisy(frame: np.ndarray, noise: np.ndarray) -> np.ndarray:
        return np.clip(frame + noise, 0, 255).astype(np.uint8)

    def fresh(frame: np.ndarray) -> np.ndarray:
        return noisy(frame, rng.normal(0.0, 4.0, frame.shape))

    def kept(frame: np.ndarray) -> np.ndarray:
        small = cv2.resize(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY), (128, 128),
                           interpolation=cv2.INTER_AREA)
        repeat = bool(last) and last[1].shape == frame.shape and cv2.norm(
            small, last[0], cv2.NORM_L1) / small.size < REPEAT
        noise = last[1] if repeat else rng.normal(0.0, 4.0, frame.shape)
        last[:] = [small, noise]
        return noisy(frame, noise)
    return kept if held else fresh


def _overlay() -> Change:
    """A dashcam's burned-in readout at the bottom left: date and time whose seconds tick
    every 30 frames, and a speed that changes every 15, white with a black outline, its
    text an eighteenth of the frame's height."""
    count = [0]

    def change(frame: np.ndarray) -> np.ndarray:
        i, count[0] = count[0], count[0] + 1
        h = frame.shape[0]
        scale, thick = h / 540, max(1, round(h / 270))
        clock, speed = f"08:{12 + i // 1800:02d}:{i // 30 % 60:02d}", 52 + i // 15 * 7 % 13
        text = f"2026/12/24 {clock}  {speed} km/h"
        at = (round(h / 40), h - round(h / 30))
        out = frame.copy()
        for colour, width in (((0, 0, 0), thick + 2), ((255, 255, 255), thick)):
            cv2.putText(out, text, at, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, width,
                        cv2.LINE_AA)
        return out
    return change


def _boxed(axis: int) -> Change:
    """The frame inside black bars an eighth of the new side each, as web footage is
    framed: 4:3 shown in a 16:9 file (``axis`` 1, bars at the sides) or a wide film in a
    16:9 one (``axis`` 0, bars above and below)."""
    def change(frame: np.ndarray) -> np.ndarray:
        bar = frame.shape[axis] // 6  # 1/8 of the new side: n / 6 of n * 4 / 3
        pad = [(0, 0)] * frame.ndim
        pad[axis] = (bar, bar)
        return np.pad(frame, pad)
    return change


def _portrait(frame: np.ndarray) -> np.ndarray:
    """The centre 9:16 of the frame, as a phone held upright films the scene: the same
    height, a narrower view."""
    h, w = frame.shape[:2]
    width = min(w, round(h * 9 / 16))
    left = (w - width) // 2
    return frame[:, left:left + width].copy()


def _every(fps: float, target: float) -> int:
    """Keep every n-th frame to come down to about ``target`` fps (at least every one)."""
    return max(1, round(fps / target))


def variants(seed: int) -> dict[str, tuple[Change, float | None, Thinning]]:
    """Name -> (frame change, target fps or None for the clip's own, how it is thinned)."""
    return {"re-encoded": (_keep, None, "drop"), "half resolution": (_half, None, "drop"),
            "contrast x 0.6": (_contrast, None, "drop"),
            "noise std 4": (_noise(np.random.default_rng(seed)), None, "drop"),
            "noise std 4, repeats kept": (_noise(np.random.default_rng(seed), held=True),
                                          None, "drop"),
            "dashcam readout": (_overlay(), None, "drop"),
            "pillarboxed": (_boxed(1), None, "drop"), "letterboxed": (_boxed(0), None, "drop"),
            "portrait": (_portrait, None, "drop"),
            "~15 fps": (_keep, 15.0, "drop"), "~10 fps": (_keep, 10.0, "drop"),
            "~15 fps, exposure": (_keep, 15.0, "average"),
            "~10 fps, exposure": (_keep, 10.0, "average"),
            "~15 fps content, repeated": (_keep, 15.0, "repeat"),
            "~10 fps content, repeated": (_keep, 10.0, "repeat"),
            "25 fps, converted": (_keep, 25.0, "convert"),
            "20 fps, converted": (_keep, 20.0, "convert")}


def render(real: Path, out: Path, change: Change, target: float | None,
           thinning: Thinning = "drop") -> None:
    """The real clips changed by ``change`` into ``out``, thinned to ``target`` fps.

    ``thinning`` says how (:data:`Thinning`); with "repeat" the file keeps the source's
    frames and rate, and so do the labels.
    """
    out.mkdir(parents=True, exist_ok=True)
    with open(real / "labels.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    start, end = header.index("start_frame"), header.index("end_frame")
    labels = []
    for row in body:
        cap = cv2.VideoCapture(str(real / row[0]))
        fps = cap.get(cv2.CAP_PROP_FPS)
        every = 1 if target is None or thinning == "convert" else _every(fps, target)
        shrink = 1 if thinning == "repeat" else every  # source frames per written frame
        # A converter leaves a clip already at the target rate or slower as it is.
        ratio = fps / target if thinning == "convert" and target and fps > target + 0.5 else 1.0
        kept = 0  # output frames written by the converter
        name = Path(row[0]).stem + ".mp4"
        writer, index, group = None, 0, []
        held: np.ndarray | None = None
        while True:
            ok, frame = cap.read()
            if not ok:
                break
            index += 1
            if thinning == "convert":
                if index - 1 != math.floor(kept * ratio):
                    continue
                kept += 1
                frame = change(frame)
            elif thinning == "average":
                group.append(frame.astype(np.float32))
                if len(group) < every:
                    continue
                frame = change(np.rint(np.mean(group, axis=0)).astype(np.uint8))
                group.clear()
            elif (index - 1) % every:  # after the first frame: held is set
                if thinning == "drop":
                    continue
                frame = held
            else:
                held = frame = change(frame)
            if writer is None:
                writer = cv2.VideoWriter(str(out / name), cv2.VideoWriter_fourcc(*"mp4v"),
                                         fps / shrink / ratio,
                                         (frame.shape[1], frame.shape[0]))
            writer.write(frame)
        cap.release()
        if writer is not None:
            writer.release()
        row = [name, *row[1:]]
        if row[start] and ratio != 1.0:  # the output frames whose source lies in the region
            row[start] = str(math.ceil(int(row[start]) / ratio))
            row[end] = str(math.ceil((int(row[end]) + 1) / ratio) - 1)
        elif row[start]:
            row[start], row[end] = (str(int(row[start]) // shrink),
                                    str(int(row[end]) // shrink))
        labels.append(row)
    with open(out / "labels.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([header, *labels])


def score(folder: Path, config: str, report: Path) -> str:
    return str(scored(folder, config, report))


def main() -> None:
    parser = real_clip_parser(__doc__, Path("/tmp/afvnn-perturbations"),
                              "--params forward-camera, and --model lgmd")
    parser.add_argument("--seed", type=int, default=0, help="seed of the noise")
    parser.add_argument("--variant", action="append", metavar="NAME",
                        help="only this version (repeatable; default: all of them)")
    args = parser.parse_args()
    if not (args.real / "labels.csv").is_file():
        sys.exit(f"no real clips at {args.real} (give --real DIR)")
    configs = args.config or ["--params forward-camera", "--model lgmd"]
    chosen = variants(args.seed)
    unknown = set(args.variant or ()) - set(chosen)
    if unknown:  # before any scoring: a typo should not cost the clips' first run
        sys.exit(f"unknown --variant {sorted(unknown)[0]!r}; one of: {', '.join(chosen)}")
    args.out.mkdir(parents=True, exist_ok=True)
    print("| version | " + " | ".join(f"`{c}`" for c in configs) + " |")
    print("|---" * (len(configs) + 1) + "|")
    print("| as shared | " + " | ".join(
        score(args.real, c, args.out / f"shared.{i}.json") for i, c in enumerate(configs))
        + " |")
    for name, (change, target, thinning) in chosen.items():
        if args.variant and name not in args.variant:
            continue
        folder = args.out / name.replace(" ", "_").replace("~", "").replace(",", "")
        render(args.real, folder, change, target, thinning)
        cells = [score(folder, c, args.out / f"{folder.name}.{i}.json")
                 for i, c in enumerate(configs)]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
