"""A camera flying at constant speed into a textured wall that fills the view.

A wall adds no edge as it nears: every part of the view grows at once. A camera closing
at constant speed on a wall whose time to contact is ``τ`` sees it scaled by
``t_c / τ`` about the point it heads for (``focus_x``, ``focus_y``), since image size
goes as 1 / distance and distance as ``τ``. The texture is value noise of
:data:`OCTAVES` octaves of equal contrast laid on the wall, so that its image holds
detail at every distance, as brick or foliage does. An octave finer than a pixel is
seen averaged over the pixel, as a lens and sensor average it, so its contrast falls in
proportion to its cell's size in pixels: the view sharpens smoothly as the camera nears
instead of aliasing into pixel noise.

There is no edge whose speed could set the label, so the collision region is the last
``label_s`` seconds before contact. From contact on the wall covers the lens: a uniform
frame of the wall's mean.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from afvnn_cli.synth.base import Scene
from afvnn_cli.synth.draw import finish, shake_shifts
from afvnn_cli.synth.spec import Clip, param
from afvnn_cli.synth.timed import Contact, Jitter, contact_time, last_seconds

OCTAVES = 11
"""Texture octaves, each half the cell of the one before."""
_GRID_CAP = 4096
"""The finest octaves' grids cover only the middle of the wall, this many cells a side."""


@dataclass(frozen=True)
class Wall(Jitter, Scene):
    """A textured wall filling the view, seen by a camera that may shake (a drone's)."""

    wall_level: float = param(128.0, "the wall's mean gray level", lo=0, hi=255)
    wall_contrast: float = param(40.0, "the wall's texture std at scale 1 (an approach's "
                                 "first frame, a recession's last), gray levels", lo=0,
                                 hi=255)
    texel: float = param(0.27, "the coarsest octave's cell at scale 1, fraction of side",
                         lo=0.01, hi=10)
    focus_x: float = param(0.5, "the point straight ahead, which the view scales about: x, "
                           "fraction of width", lo=0, hi=1)
    focus_y: float = param(0.5, "the point straight ahead: y, fraction of height", lo=0,
                           hi=1)


@dataclass(frozen=True)
class WallApproach(Contact, Wall):
    """The camera closing on the wall at constant speed."""

    label_s: float = param(0.3, "the collision region: the last this many seconds before "
                           "contact", lo=1e-3, hi=1e5)


@dataclass(frozen=True)
class WallRecede(Wall):
    """The camera backing away from the wall at constant speed (the approach reversed)."""

    start_s: float = param(0.1, "seconds of travel from the wall at frame 0 (how near it "
                           "starts)", lo=1e-3, hi=1e5)


@dataclass(frozen=True)
class WallPan(Wall):
    """The camera at a fixed distance, turning: the wall slides sideways."""

    pan_speed: float = param(0.375, "the wall's image speed, fraction of side per s (+ left)",
                             lo=-100, hi=100)


def wall_regions(p: WallApproach, clip: Clip) -> list[tuple[int, int]]:
    """The last ``label_s`` seconds before contact, up to the contact frame."""
    return last_seconds(p, clip, p.label_s)


class _Texture:
    """The wall's value noise, imaged at any scale about a focus, in pixels at scale 1."""

    def __init__(self, p: Wall, clip: Clip, rng: np.random.Generator, extent: float):
        self.p, self.clip, self.focus = p, clip, (p.focus_x * (clip.width - 1),
                                                  p.focus_y * (clip.height - 1))
        coarsest = p.texel * clip.side
        self.grids = []
        for k in range(OCTAVES):
            cell = coarsest / 2 ** k
            n = min(int(extent / cell) + 3, _GRID_CAP)
            self.grids.append((cell, rng.standard_normal((n, n), dtype=np.float32)))
        first = self.image(1.0)
        self.mean, self.std = float(first.mean()), max(float(first.std()), 1e-6)
        # Drawn only when asked for, so an unshaken wall keeps its random stream.
        self.shakes = (shake_shifts(rng, p.shake * clip.side, p.shake_corr)
                       if p.shake > 0 else None)

    def image(self, scale: float, shift: float = 0.0,
              moved: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """The texture scaled by ``scale`` about the focus, slid ``shift`` pixels left and
        the whole image moved by ``moved`` (the camera's shake, pixels)."""
        w, h = self.clip.width, self.clip.height
        xs = (np.arange(w, dtype=np.float32) - self.focus[0] - moved[0]) / scale + shift
        ys = (np.arange(h, dtype=np.float32) - self.focus[1] - moved[1]) / scale
        xx, yy = np.meshgrid(xs, ys)
        out = np.zeros((h, w), np.float32)
        for cell, grid in self.grids:
            # A pixel averages the cells it covers: contrast falls as their size in pixels.
            weight = min(1.0, cell * scale)
            n = grid.shape[0]
            out += np.float32(weight) * cv2.remap(
                grid, xx / np.float32(cell) + np.float32(n / 2),
                yy / np.float32(cell) + np.float32(n / 2), cv2.INTER_CUBIC,
                borderMode=cv2.BORDER_REFLECT)
        return out

    def frame(self, rng: np.random.Generator, scale: float | None,
              shift: float = 0.0) -> np.ndarray:
        """A uint8 frame at ``scale`` (``None``: the lens against the wall)."""
        p = self.p
        moved = next(self.shakes) if self.shakes is not None else (0.0, 0.0)
        if scale is None:
            return finish(np.full((self.clip.height, self.clip.width), p.wall_level,
                                  np.float32), rng, p.noise)
        image = self.image(scale, shift, (float(moved[0]), float(moved[1])))
        gray = p.wall_level + p.wall_contrast * (image - self.mean) / self.std
        return finish(gray, rng, p.noise)


def _extent(clip: Clip) -> float:
    return 2.0 * max(clip.width, clip.height)


def approach_frames(p: WallApproach, clip: Clip,
                    rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`WallApproach`: scale ``t_c / (t_c - t)`` until contact."""
    texture = _Texture(p, clip, rng, _extent(clip))
    t_c = contact_time(p, clip)
    for n in range(clip.frames):
        tau = t_c - n / clip.fps
        yield texture.frame(rng, t_c / tau if tau > 1e-9 else None)


def recede_frames(p: WallRecede, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`WallRecede`: scale ``(start_s + T) / (start_s + t)``, 1 at the end."""
    texture = _Texture(p, clip, rng, _extent(clip))
    end = p.start_s + (clip.frames - 1) / clip.fps
    for n in range(clip.frames):
        yield texture.frame(rng, end / (p.start_s + n / clip.fps))


def pan_frames(p: WallPan, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`WallPan`: the first frame slid ``pan_speed`` sideways."""
    step = p.pan_speed * clip.side / clip.fps
    texture = _Texture(p, clip, rng, _extent(clip) + abs(step) * clip.frames)
    for n in range(clip.frames):
        yield texture.frame(rng, 1.0, step * n)
