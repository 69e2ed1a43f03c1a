"""Approaches and negatives drawn without afvnn's own renderer, scored like the suite.

The stimulus suite (``afvnn synth``) and the shipped configurations were written by the
same hands, so a success on it could be an artefact of how it draws. This script draws
the plain clips a user or another lab would write for a first look, with OpenCV's own
primitives only (anti-aliased discs and squares, a blurred-noise texture, Gaussian sensor
noise) and none of ``afvnn_cli.synth``, then scores every configuration on them as
docs/evaluation.md scores the suite (``afvnn batch --tolerance 10``).

An approach is an object at constant speed: its image radius is ``k * width / tau`` for a
time to contact ``tau``, with contact 1/fps after the last frame and the last 0.3 s
labelled; it is on the camera's axis unless the kind says where its course passes (the
near miss is the same motion 3 radii beside the lens, a negative). Jitter and shake are
Gaussian offsets drawn anew every frame; the jittering disc and the shaken approach each
have a twin that stands still, a negative. The table gives the frames from the first
alarm to contact (``-``: none from 10 frames before the label up to contact) and, for a
negative, whether it alarmed; one cell per frame rate, the seeds in order. About 9 min
here:

    python benchmarks/independent_stimuli.py [--out OUTDIR] [--size 320x240]
                                             [--fps 30 --fps 60] [--seed 1 ...]
                                             [--config "--params forward-camera" ...]
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import subprocess
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

SUBPIXEL = 4  # cv2 drawing's fractional bits: centres and radii at 1/16 px
LABELLED_S = 0.3
Frames = Iterator[np.ndarray]


@dataclass(frozen=True)
class Clip:
    """What one kind of clip needs: its frame size, rate, length and random stream."""

    width: int
    height: int
    fps: float
    frames: int
    rng: np.random.Generator

    def noise(self, std: float) -> np.ndarray:
        return std * self.rng.standard_normal((self.height, self.width), dtype=np.float32)

    def offset(self, std: float) -> np.ndarray:
        """A Gaussian ``(dx, dy)`` in pixels of ``std`` × the width: one frame's jitter."""
        return self.rng.normal(0.0, std * self.width, 2)

    def texture(self, std: float = 40.0, grain: int = 8) -> np.ndarray:
        coarse = self.rng.standard_normal((self.height // grain + 2, self.width // grain + 2))
        smooth = cv2.resize(coarse, (self.width, self.height), interpolation=cv2.INTER_CUBIC)
        return (128.0 + std * smooth / smooth.std()).astype(np.float32)

    def uniform(self, level: float) -> np.ndarray:
        return np.full((self.height, self.width), level, np.float32)

    def pace(self, speed: float) -> float:
        """``speed``, in pixels per frame of a 640 px view at 30 fps, in this clip's."""
        return speed * (self.width / 640) * (30.0 / self.fps)


def blend(background: np.ndarray, x: float, y: float, r: float, level: float,
          shape: str = "disc") -> np.ndarray:
    """``background`` with an anti-aliased disc (or square of half-side ``r``) of ``level``."""
    mask = np.zeros(background.shape, np.uint8)
    s = 1 << SUBPIXEL
    if shape == "disc":
        cv2.circle(mask, (round(x * s), round(y * s)), round(r * s), 255, -1, cv2.LINE_AA,
                   SUBPIXEL)
    else:
        cv2.rectangle(mask, (round((x - r) * s), round((y - r) * s)),
                      (round((x + r) * s), round((y + r) * s)), 255, -1, cv2.LINE_AA, SUBPIXEL)
    alpha = mask.astype(np.float32) / 255.0
    return background * (1.0 - alpha) + level * alpha


def approach(k: float = 0.01, level: float = 0.0, background: float | None = 200.0,
             shape: str = "disc", at: tuple[float, float] = (0.5, 0.5), noise: float = 2.0,
             linear: bool = False, recede: bool = False, drift: tuple[float, float] = (0, 0),
             jitter: float = 0.0, shake: float = 0.0) -> Callable[[Clip], Frames]:
    """A constant-speed approach (radius k·W/τ), a receding one, or a linear expansion.

    ``background`` None is the blurred-noise texture. ``linear`` grows the radius by the
    same pixels every frame, from 2 px to half the diagonal: an object that slows as it
    nears, whose time to contact lengthens (labelled as a collision all the same, as a
    first test often is). ``drift`` places the centre that many radii from ``at``: the
    image of an object whose centre passes that many of its radii beside the lens, so
    that centre and radius grow alike (beyond 1 radius, a near miss). ``jitter`` moves
    the object, ``shake`` the whole frame, by a new Gaussian offset every frame of that
    standard deviation, a fraction of the width (a bouncing object, a hand-held camera).
    """
    def frames(c: Clip) -> Frames:
        base = c.texture() if background is None else c.uniform(background)
        cap = float(np.hypot(c.width, c.height))
        for i in range(c.frames):
            j = c.frames - 1 - i if recede else i
            if linear:
                r = 2.0 + (cap / 2 - 2.0) * j / (c.frames - 1)
            else:
                r = min(cap, k * c.width * c.fps / (c.frames - j))
            x, y = at[0] * c.width + drift[0] * r, at[1] * c.height + drift[1] * r
            if jitter:
                dx, dy = c.offset(jitter)
                x, y = x + dx, y + dy
            image = blend(base, x, y, r, level, shape)
            if shake:
                image = moved(image, c.offset(shake))
            yield image + c.noise(noise)
    return frames


def moved(image: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """``image`` shifted by ``shift`` (dx, dy) pixels, sub-pixel, its edges reflected.

    ``afvnn_cli.stabilise.shifted`` does the same, but it also draws ``afvnn synth``'s
    camera shake, and these clips are to owe nothing to afvnn's renderer.
    """
    m = np.float32([[1, 0, shift[0]], [0, 1, shift[1]]])
    return cv2.warpAffine(image, m, (image.shape[1], image.shape[0]), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_REFLECT)


def held(jitter: float = 0.0, shake: float = 0.0) -> Callable[[Clip], Frames]:
    """What :func:`approach` jitters or shakes, standing still: a dark disc of 0.05 of the
    width on uniform gray jittering by ``jitter``, or the texture shaken by ``shake``."""
    def frames(c: Clip) -> Frames:
        base = c.uniform(200.0) if jitter else c.texture()
        for _ in range(c.frames):
            image = base
            if jitter:
                dx, dy = c.offset(jitter)
                image = blend(base, c.width / 2 + dx, c.height / 2 + dy, 0.05 * c.width, 0.0)
            if shake:
                image = moved(image, c.offset(shake))
            yield image + c.noise(2.0)
    return frames


def crossing(radius: float = 0.08, speed: float = 6.0, textured: bool = False,
             vertical: bool = False) -> Callable[[Clip], Frames]:
    """A dark disc, ``radius`` × width, crossing at ``speed`` px/frame (640 px, 30 fps)."""
    def frames(c: Clip) -> Frames:
        base = c.texture() if textured else c.uniform(200.0)
        step = c.pace(speed)
        r = radius * c.width
        for i in range(c.frames):
            along = -r + step * i
            x, y = (c.width / 2, along) if vertical else (along, c.height / 2)
            yield blend(base, x, y, r, 0.0) + c.noise(2.0)
    return frames


def pan(speed: float = 3.0) -> Callable[[Clip], Frames]:
    """A still textured scene panned past at ``speed`` px/frame (640 px, 30 fps)."""
    def frames(c: Clip) -> Frames:
        step = c.pace(speed)
        wide = Clip(c.width + int(step * c.frames) + 2, c.height, c.fps, c.frames, c.rng)
        scene = wide.texture()
        for i in range(c.frames):
            x = round(step * i)
            yield scene[:, x:x + c.width] + c.noise(2.0)
    return frames


def lighting(step: bool) -> Callable[[Clip], Frames]:
    """A still texture under a 2 Hz ±30 % flicker, or a light switched to 1.4× mid-clip."""
    def frames(c: Clip) -> Frames:
        scene = c.texture()
        for i in range(c.frames):
            gain = ((1.4 if i > c.frames // 2 else 1.0) if step
                    else 1.0 + 0.3 * np.sin(2 * np.pi * 2.0 * i / c.fps))
            yield scene * gain + c.noise(2.0)
    return frames


def grating(speed: float = 2.0, period: float = 40.0) -> Callable[[Clip], Frames]:
    """A vertical sine grating drifting sideways at ``speed`` px/frame (640 px, 30 fps)."""
    def frames(c: Clip) -> Frames:
        step = c.pace(speed)
        x = np.arange(c.width, dtype=np.float32)[None, :] * (640 / c.width)
        for i in range(c.frames):
            row = 128.0 + 80.0 * np.sin(2 * np.pi * (x - step * i * 640 / c.width) / period)
            yield np.repeat(row, c.height, axis=0)
    return frames


def still() -> Callable[[Clip], Frames]:
    """A still texture with sensor noise only."""
    def frames(c: Clip) -> Frames:
        scene = c.texture()
        for _ in range(c.frames):
            yield scene + c.noise(2.0)
    return frames


#: name -> (what it is, a collision?, the frames, a frame size of its own or None).
KINDS: dict[str, tuple[str, bool, Callable[[Clip], Frames], tuple[int, int] | None]] = {
    "dark_disc": ("dark disc (0) on uniform gray (200), k 0.01", True, approach(), None),
    "small_disc": ("half the size, k 0.005", True, approach(k=0.005), None),
    "large_disc": ("three times the size, k 0.03", True, approach(k=0.03), None),
    "bright_disc": ("bright disc (255) on dark (30)", True,
                    approach(level=255.0, background=30.0), None),
    "dark_square": ("dark square", True, approach(shape="square"), None),
    "textured": ("dark disc on a blurred-noise texture", True, approach(background=None), None),
    "off_centre": ("aimed at (0.3, 0.35) of the frame", True, approach(at=(0.3, 0.35)), None),
    "noisy": ("sensor noise of std 8", True, approach(noise=8.0), None),
    "low_contrast": ("gray 150 on 200", True, approach(level=150.0), None),
    "model_size": ("drawn at 128 x 128, the model's own size", True, approach(), (128, 128)),
    "linear": ("radius growing linearly, 2 px to half the diagonal", True,
               approach(linear=True), None),
    "ground": ("dark disc on a texture, its centre 0.8 radii below the lens (runs down)",
               True, approach(background=None, drift=(0.0, 0.8)), None),
    "jitter": ("the dark disc jittering by 0.005 of the width a frame", True,
               approach(jitter=0.005), None),
    "shaken": ("the textured approach filmed by a camera shaking 0.005 of the width", True,
               approach(background=None, shake=0.005), None),
    "near_miss": ("the dark disc's course 3 radii beside the lens (drifts out of view)",
                  False, approach(drift=(3.0, 0.0)), None),
    "jitter_held": ("a dark disc (0.05 of the width) jittering as above, not approaching",
                    False, held(jitter=0.005), None),
    "shaken_held": ("the texture shaken as above, nothing approaching", False,
                    held(shake=0.005), None),
    "receding": ("the dark disc's approach played backwards", False, approach(recede=True), None),
    "crossing": ("disc (0.08 of the width) crossing at 6 px/frame", False, crossing(), None),
    "crossing_texture": ("disc crossing a texture downwards, 4 px/frame", False,
                         crossing(speed=4.0, textured=True, vertical=True), None),
    "large_crossing": ("disc of 0.3 of the width crossing at 8 px/frame", False,
                       crossing(radius=0.3, speed=8.0), None),
    "pan": ("textured scene panned at 3 px/frame", False, pan(), None),
    "flicker": ("2 Hz flicker of ±30 % over a texture", False, lighting(step=False), None),
    "light_step": ("light switched to 1.4x mid-clip", False, lighting(step=True), None),
    "grating": ("sine grating (period 40 px) drifting at 2 px/frame", False, grating(), None),
    "still": ("still texture, sensor noise only", False, still(), None),
}


def render(out: Path, size: tuple[int, int], rates: list[float], seeds: list[int],
           seconds: float = 3.0) -> None:
    """Every kind at every rate and seed into ``out`` as mp4v, with ``labels.csv``."""
    out.mkdir(parents=True, exist_ok=True)
    rows = [["video", "start_frame", "end_frame"]]
    for name, (_, positive, frames, own_size) in KINDS.items():
        width, height = own_size or size
        for fps in rates:
            for seed in seeds:
                clip = Clip(width, height, fps, round(seconds * fps),
                            np.random.default_rng([seed, round(fps)]))
                file = f"{name}__{fps:g}fps__s{seed}.mp4"
                writer = cv2.VideoWriter(str(out / file), cv2.VideoWriter_fourcc(*"mp4v"),
                                         fps, (width, height), isColor=False)
                for frame in frames(clip):
                    writer.write(np.clip(np.rint(frame), 0, 255).astype(np.uint8))
                writer.release()
                last = clip.frames - 1
                rows.append([file, str(last - round(LABELLED_S * fps)), str(last)] if positive
                            else [file, "", ""])
    with open(out / "labels.csv", "w", newline="") as fh:
        csv.writer(fh).writerows(rows)


def cells(report: Path) -> dict[tuple[str, str], list[str]]:
    """(kind, rate) -> per seed: frames of warning, ``-`` missed, ``alarm`` or ``.``."""
    table: dict[tuple[str, str], list[str]] = {}
    videos = sorted(json.loads(report.read_text())["videos"], key=lambda v: v["name"])
    for video in videos:
        (model,) = video["models"].values()
        kind, rate, _ = Path(video["name"]).stem.split("__")
        metrics = model["metrics"]
        if video["truth"]:
            latency = metrics["regions"][0]["latency_frames"]
            cell = "-" if latency is None else str(latency)
        else:
            cell = "alarm" if metrics["alarmed"] else "."
        table.setdefault((kind, rate), []).append(cell)
    return table


def scored_cells(out: Path, configs: list[str]) -> list[dict[tuple[str, str], list[str]]]:
    """Each configuration's :func:`cells` for the clips in ``out``, scored by ``afvnn batch
    --tolerance 10`` (its report as ``out/report.I.json``)."""
    tables = []
    for i, config in enumerate(configs):
        report = out / f"report.{i}.json"
        subprocess.run([sys.executable, "-m", "afvnn_cli", "batch", str(out), "--labels",
                        str(out / "labels.csv"), *shlex.split(config), "--tolerance", "10",
                        "--jobs", "2", "--quiet", "--json", str(report)],
                       check=True, stdout=subprocess.DEVNULL)
        tables.append(cells(report))
    return tables


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/afvnn-independent"))
    parser.add_argument("--size", default="320x240", help="WIDTHxHEIGHT of the clips")
    parser.add_argument("--fps", type=float, action="append", help="default: 30 and 60")
    parser.add_argument("--seed", type=int, action="append", help="default: 1, 2 and 3")
    parser.add_argument("--config", action="append",
                        help="batch options of a configuration (repeatable; default: "
                        "--params forward-camera, --params table1 and --model lgmd)")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.lower().split("x"))
    rates, seeds = args.fps or [30.0, 60.0], args.seed or [1, 2, 3]
    configs = args.config or ["--params forward-camera", "--params table1", "--model lgmd"]
    render(args.out, (width, height), rates, seeds)
    tables = scored_cells(args.out, configs)
    print("| clip | collision? | " + " | ".join(f"`{c}`" for c in configs) + " |")
    print("|---|---|" + "---|" * len(configs))
    for name, (what, positive, _, _) in KINDS.items():
        row = [" / ".join(", ".join(t[(name, f"{fps:g}fps")]) for fps in rates) for t in tables]
        print(f"| {name}: {what} | {'yes' if positive else 'no'} | " + " | ".join(row) + " |")
    print(f"\n(cells: {' / '.join(f'{fps:g} fps' for fps in rates)}, seeds {seeds})")


if __name__ == "__main__":
    main()
