"""Parameters every scenario shares: sensor noise, and the textured background."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from afvnn_cli.synth.draw import background
from afvnn_cli.synth.spec import Clip, param


@dataclass(frozen=True)
class Scene:
    """Sensor noise, common to all scenarios."""

    noise: float = param(2.0, "sensor noise: Gaussian std, gray levels, new every frame",
                         lo=0, hi=100)


@dataclass(frozen=True)
class Textured(Scene):
    """A static background behind the objects."""

    background: str = param("texture", "background kind", kind=str,
                            choices=("texture", "uniform"))
    bg_level: float = param(150.0, "background mean gray level", lo=0, hi=255)
    bg_contrast: float = param(30.0, "background texture std, gray levels", lo=0, hi=255)
    texture_scale: float = param(0.15, "size of the coarsest texture blobs, fraction of side",
                                 lo=0.01, hi=10)


def textured_background(p: Textured, clip: Clip, rng: np.random.Generator) -> np.ndarray:
    """The float32 background image of ``p`` at the clip's size."""
    return background(rng, p.background, clip.height, clip.width, p.bg_level, p.bg_contrast,
                      p.texture_scale * clip.side)
