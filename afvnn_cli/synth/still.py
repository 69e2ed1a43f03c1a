"""Negatives without motion: a still scene with sensor noise, and global flicker."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from afvnn_cli.synth.base import Textured, textured_background
from afvnn_cli.synth.draw import finish
from afvnn_cli.synth.spec import Clip, param


@dataclass(frozen=True)
class StaticNoise(Textured):
    """Nothing moves: the background plus fresh sensor noise every frame."""

    noise: float = param(4.0, "sensor noise: Gaussian std, gray levels, new every frame",
                         lo=0, hi=100)


def static_frames(p: StaticNoise, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`StaticNoise`."""
    bg = textured_background(p, clip, rng)
    for _ in range(clip.frames):
        yield finish(bg, rng, p.noise)


@dataclass(frozen=True)
class Flicker(Textured):
    """Illumination steps: the whole still scene is scaled up and down by a square wave."""

    step: float = param(0.3, "relative brightness change at each step (gain 1 <-> 1 + step)",
                        lo=-1, hi=10)
    period: int = param(10, "frames between steps", kind=int, lo=1, hi=10**6)
    phase: int = param(0, "shift of the square wave, frames (first step at period - phase)",
                       kind=int, lo=0, hi=10**6)


def flicker_gain(p: Flicker, t: int) -> float:
    """The illumination gain at frame ``t``: 1, then 1 + step, alternating every period."""
    return 1.0 + p.step * (((t + p.phase) // p.period) % 2)


def flicker_frames(p: Flicker, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`Flicker`."""
    bg = textured_background(p, clip, rng)
    for t in range(clip.frames):
        yield finish(bg * np.float32(flicker_gain(p, t)), rng, p.noise)
