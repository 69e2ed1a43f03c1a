"""Looming objects: a constant-speed approach, its time reverse, and the label rule.

An object of fixed size approaching at constant speed is at distance
``d(t) ∝ t_c − t``, so its image half-size is ``r(t) = r0 · t_c / (t_c − t)``
(``r0`` at frame 0, infinite at the contact frame ``t_c``). Frames at and after
contact are drawn at ``t_c − 1/4`` (the object fills the view; the image stays
finite).

Label rule: the relative expansion rate of the image is
``(dr/dt) / r = 1 / (t_c − t)`` per frame, i.e. ``fps / (t_c − t)`` per second,
the inverse of the time to contact. The collision region runs from the first
frame where it reaches ``label_rate`` (default 1 /s: time to contact ≤ 1 s) to
the contact frame, both inclusive and clipped to the clip.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from afvnn_cli.synth.base import Textured, textured_background
from afvnn_cli.synth.draw import finish, grid, paint, shape
from afvnn_cli.synth.spec import Clip, param

LABEL_RATE = 1.0
"""Default relative expansion rate (1/s) at which a collision region starts."""


@dataclass(frozen=True)
class Approach:
    """Timing of a constant-speed approach (mixed into every approaching scenario)."""

    r0: float = param(0.03, "image half-size at frame 0, fraction of side", lo=0.001, hi=2)
    contact: int | None = param(None, "contact frame (r infinite); auto = frames - 1 - frames//10",
                                kind=int, lo=1, hi=10**7, optional=True)
    label_rate: float = param(LABEL_RATE, "label starts when (dr/dt)/r >= this, 1/s",
                              lo=0.01, hi=1000)


def contact_frame(p: Approach, clip: Clip) -> int:
    """The contact frame of ``p`` in ``clip`` (the default leaves a few frames after it)."""
    if p.contact is not None:
        return p.contact
    return max(1, clip.frames - 1 - clip.frames // 10)


def half_size(r0_px: float, contact: int, t: float) -> float:
    """``r0 · t_c / (t_c − t)``, held at ``t_c − 1/4`` from contact on."""
    t = min(t, contact - 0.25)
    return r0_px * contact / (contact - t)


def approach_regions(p: Approach, clip: Clip) -> list[tuple[int, int]]:
    """The collision region of an approach: ``fps / (t_c − t) ≥ label_rate`` up to contact."""
    contact = contact_frame(p, clip)
    start = max(0, math.ceil(contact - clip.fps / p.label_rate - 1e-9))
    end = min(contact, clip.frames - 1)
    return [(start, end)] if start <= end else []


@dataclass(frozen=True)
class Looming(Approach, Textured):
    """A dark disc or square approaching the camera head-on over a textured background."""

    shape: str = param("disc", "object shape (r is the radius or the half-side)", kind=str,
                       choices=("disc", "square"))
    object_level: float = param(25.0, "object gray level", lo=0, hi=255)
    cx: float = param(0.5, "object centre x, fraction of width", lo=-1, hi=2)
    cy: float = param(0.5, "object centre y, fraction of height", lo=-1, hi=2)


@dataclass(frozen=True)
class LoomingBright(Looming):
    """A light object approaching over a dark background."""

    object_level: float = param(230.0, "object gray level", lo=0, hi=255)
    bg_level: float = param(45.0, "background mean gray level", lo=0, hi=255)
    bg_contrast: float = param(12.0, "background texture std, gray levels", lo=0, hi=255)


@dataclass(frozen=True)
class Receding(Looming):
    """The time reverse of a looming clip: the object starts large and shrinks away."""

    contact: int | None = param(
        None, "contact frame of the looming clip played backwards; auto = frames + frames//8 "
        "(after the end, so the object never fills the view)", kind=int, lo=1, hi=10**7,
        optional=True)


def _object_frames(p: Looming, clip: Clip, rng: np.random.Generator,
                   radii: Iterator[float]) -> Iterator[np.ndarray]:
    bg = textured_background(p, clip, rng)
    xx, yy = grid(clip.width, clip.height)
    cx, cy = p.cx * (clip.width - 1), p.cy * (clip.height - 1)
    for r in radii:
        image = paint(bg.copy(), shape(p.shape, xx, yy, cx, cy, r), p.object_level)
        yield finish(image, rng, p.noise)


def looming_frames(p: Looming, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`Looming` (and :class:`LoomingBright`)."""
    contact = contact_frame(p, clip)
    radii = (half_size(p.r0 * clip.side, contact, t) for t in range(clip.frames))
    return _object_frames(p, clip, rng, radii)


def receding_frames(p: Receding, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`Receding`: looming frame ``N − 1 − t`` at frame ``t``."""
    contact = p.contact if p.contact is not None else clip.frames + clip.frames // 8
    radii = (half_size(p.r0 * clip.side, contact, clip.frames - 1 - t)
             for t in range(clip.frames))
    return _object_frames(p, clip, rng, radii)
