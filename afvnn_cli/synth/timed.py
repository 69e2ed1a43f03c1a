"""Approaches timed in seconds: the same physical approach at any frame rate.

An object of half-size ``R`` closing at constant speed ``v`` is at distance
``v·τ`` when its time to contact is ``τ`` seconds, so its image half-size is

    r(τ) = k / τ,    k = f·R / v   (``size_1s``: the half-size 1 s before contact),

small until the last few frames and infinite at contact. Frame ``n`` is at
``n / fps`` seconds, so a 60 fps clip of the same approach has twice the frames.
The contact frame is the last frame before the contact time ``t_c``; from the next
frame on, the object fills the view.

Label rule: the image edge's speed ``dr/dt = k / τ²`` grows steadily; the
collision region starts at the first frame where it reaches ``label_speed``
(fraction of the shorter side per second), i.e. ``τ ≤ √(k / label_speed)``, and
ends at the contact frame. It is the same instant in seconds at every fps.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from afvnn_cli.stabilise import shifted
from afvnn_cli.synth.base import Textured, textured_background
from afvnn_cli.synth.draw import finish, grid, paint, shake_shifts, shape
from afvnn_cli.synth.ground import Ball, ball_frames
from afvnn_cli.synth.spec import Clip, param

LABEL_SPEED = 0.1
"""Default image-edge speed (fraction of side per second) at which a region starts."""
AFTER_CONTACT = 0.3
"""Seconds left in the clip after contact when ``contact_s`` is auto."""


@dataclass(frozen=True)
class Contact:
    """When the object makes contact (seconds, not frames)."""

    contact_s: float | None = param(
        None, f"contact time, s after frame 0; auto = clip duration - {AFTER_CONTACT} s",
        lo=0.01, hi=1e5, optional=True)


@dataclass(frozen=True)
class Timing(Contact):
    """When the object makes contact and how the label is set (seconds, not frames)."""

    label_speed: float = param(LABEL_SPEED, "label starts when the image half-size grows "
                               "this fast, fraction of side per s", lo=1e-4, hi=100)


@dataclass(frozen=True)
class Timed(Timing):
    """A constant-speed approach given by its image size 1 s before contact."""

    size_1s: float = param(0.01, "image half-size 1 s before contact, fraction of side "
                           "(r = size_1s / time to contact)", lo=1e-4, hi=10)


def contact_time(p: Contact, clip: Clip) -> float:
    """Seconds from frame 0 to contact."""
    if p.contact_s is not None:
        return p.contact_s
    return max(1 / clip.fps, clip.frames / clip.fps - AFTER_CONTACT)


def contact_index(t_c: float, fps: float) -> int:
    """The contact frame: the last frame strictly before ``t_c`` seconds."""
    return max(0, math.ceil(t_c * fps - 1e-9) - 1)


def image_size(k_px: float, t_c: float, t: float) -> float | None:
    """``k / (t_c − t)`` in pixels at ``t`` seconds; ``None`` from contact on (fills the view)."""
    tau = t_c - t
    return k_px / tau if tau > 1e-9 else None


def last_seconds(p: Contact, clip: Clip, tau: float) -> list[tuple[int, int]]:
    """The collision region: from ``tau`` seconds before contact to the contact frame."""
    t_c = contact_time(p, clip)
    start = max(0, math.ceil((t_c - tau) * clip.fps - 1e-9))
    end = min(contact_index(t_c, clip.fps), clip.frames - 1)
    return [(start, end)] if start <= end else []


def timed_regions(k: float, p: Timing, clip: Clip) -> list[tuple[int, int]]:
    """The collision region: from ``dr/dt = k / τ² ≥ label_speed`` to the contact frame."""
    return last_seconds(p, clip, math.sqrt(k / p.label_speed))


def approach_regions(p: Timed, clip: Clip) -> list[tuple[int, int]]:
    """Label of a :class:`Timed` scenario."""
    return timed_regions(p.size_1s, p, clip)


@dataclass(frozen=True)
class Jitter:
    """Hand-held camera jitter: the whole image shifts by an AR(1) random offset."""

    shake: float = param(0.0, "camera jitter: std of the image shift, fraction of side",
                         lo=0, hi=0.2)
    shake_corr: float = param(0.5, "frame-to-frame correlation of the jitter (AR(1))", lo=0,
                              hi=0.999)


@dataclass(frozen=True)
class ObjectJitter:
    """The object's own jitter (held in a hand, bouncing): its image position moves by an
    AR(1) random offset over a still background."""

    object_shake: float = param(0.0, "the object's own jitter: std of its image position's "
                                "offset, fraction of side (correlation shake_corr)", lo=0,
                                hi=0.2)


@dataclass(frozen=True)
class Object(Textured):
    """A flat disc or square over a textured background."""

    shape: str = param("disc", "object shape (r is the radius or the half-side)", kind=str,
                       choices=("disc", "square"))
    object_level: float = param(25.0, "object gray level (above bg_level: bright on dark)",
                                lo=0, hi=255)
    cx: float = param(0.5, "object centre x, fraction of width", lo=-1, hi=2)
    cy: float = param(0.5, "object centre y, fraction of height", lo=-1, hi=2)


@dataclass(frozen=True)
class Shown(Jitter, ObjectJitter, Object):
    """An object seen by a hand-held camera, itself jittering or not."""


@dataclass(frozen=True)
class TimedLooming(Timed, Shown):
    """An object approaching at constant speed: tiny until the last frames, then filling."""


def _object_frames(p: Shown, clip: Clip, rng: np.random.Generator,
                   track: Iterator[tuple[float, float, float | None]]) -> Iterator[np.ndarray]:
    """Frames of ``p``'s object at ``(x, y, r)`` in pixels per frame (``r=None``: fills)."""
    bg = textured_background(p, clip, rng)
    xx, yy = grid(clip.width, clip.height)
    shakes = shake_shifts(rng, p.shake * clip.side, p.shake_corr)
    # Drawn only when asked for, so clips without object jitter keep their random stream.
    wobbles = shake_shifts(rng, p.object_shake * clip.side, p.shake_corr)
    for x, y, r in track:
        if p.object_shake > 0:
            dx, dy = next(wobbles)
            x, y = x + dx, y + dy
        if r is None:
            image = np.full_like(bg, p.object_level)
        else:
            image = paint(bg.copy(), shape(p.shape, xx, yy, x, y, r), p.object_level)
        if p.shake > 0:
            image = shifted(image, next(shakes))
        yield finish(image, rng, p.noise)


def looming_frames(p: TimedLooming, clip: Clip,
                   rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`TimedLooming`: a fixed image position (a constant bearing)."""
    t_c, k = contact_time(p, clip), p.size_1s * clip.side
    x, y = p.cx * (clip.width - 1), p.cy * (clip.height - 1)
    track = ((x, y, image_size(k, t_c, n / clip.fps)) for n in range(clip.frames))
    return _object_frames(p, clip, rng, track)


@dataclass(frozen=True)
class TimedReceding(Shown):
    """An object moving away at constant speed: its image shrinks as ``k / (τ0 + t)``."""

    size_1s: float = param(0.05, "image half-size when 1 s of its travel away, fraction of "
                           "side", lo=1e-4, hi=10)
    size_start: float = param(0.25, "image half-size at frame 0, fraction of side", lo=1e-4,
                              hi=10)


def receding_frames(p: TimedReceding, clip: Clip,
                    rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`TimedReceding`: an approach played backwards from ``size_start``."""
    k, tau0 = p.size_1s * clip.side, p.size_1s / p.size_start
    x, y = p.cx * (clip.width - 1), p.cy * (clip.height - 1)
    track = ((x, y, k / (tau0 + n / clip.fps)) for n in range(clip.frames))
    return _object_frames(p, clip, rng, track)


@dataclass(frozen=True)
class Passing(Shown):
    """An object on a straight line that misses the camera: a lateral pass or a near miss.

    In units of the object's half-size, it starts ``distance`` ahead and ``offset`` to
    the side, and moves ``closing`` toward the camera and ``lateral`` sideways per second.
    """

    fov: float = param(60.0, "horizontal field of view, degrees", lo=5, hi=170)
    distance: float = param(12.0, "distance ahead at frame 0, object half-sizes", lo=0.5,
                            hi=1e5)
    offset: float = param(-3.0, "sideways offset at frame 0, object half-sizes (+ right)",
                          lo=-1e5, hi=1e5)
    closing: float = param(0.0, "speed toward the camera, half-sizes per s", lo=-1e5, hi=1e5)
    lateral: float = param(2.0, "sideways speed, half-sizes per s (+ right)", lo=-1e5, hi=1e5)
    cx: float = param(0.5, "where straight ahead is: x, fraction of width", lo=-1, hi=2)
    cy: float = param(0.5, "where straight ahead is: y, fraction of height", lo=-1, hi=2)


@dataclass(frozen=True)
class NearMiss(Passing):
    """An object approaching on a course that passes beside the camera, leaving the view."""

    distance: float = param(60.0, "distance ahead at frame 0, object half-sizes", lo=0.5,
                            hi=1e5)
    offset: float = param(3.0, "sideways offset at frame 0, object half-sizes (+ right)",
                          lo=-1e5, hi=1e5)
    closing: float = param(25.0, "speed toward the camera, half-sizes per s", lo=-1e5,
                           hi=1e5)
    lateral: float = param(0.0, "sideways speed, half-sizes per s (+ right)", lo=-1e5,
                           hi=1e5)


def focal(fov: float, clip: Clip) -> float:
    """Focal length in pixels for a horizontal field of view of ``fov`` degrees."""
    return (clip.width / 2) / math.tan(math.radians(fov) / 2)


def passing_track(p: Passing, clip: Clip) -> Iterator[tuple[float, float, float | None]]:
    """``(x, y, r)`` per frame; behind the camera the object is drawn off-screen."""
    f = focal(p.fov, clip)
    x0, y0 = p.cx * (clip.width - 1), p.cy * (clip.height - 1)
    for n in range(clip.frames):
        t = n / clip.fps
        depth = p.distance - p.closing * t
        if depth <= 0.05:  # passed the camera: out of view
            yield -10.0 * clip.width, y0, 1.0
            continue
        yield x0 + f * (p.offset + p.lateral * t) / depth, y0, f / depth


def passing_frames(p: Passing, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`Passing` and :class:`NearMiss`."""
    return _object_frames(p, clip, rng, passing_track(p, clip))


@dataclass(frozen=True)
class TimedBall(Timed, Ball):
    """A ball rolling at constant speed toward a low camera over a floor: grows, moves down."""

    size_1s: float = param(0.012, "ball image radius 1 s before contact, fraction of side",
                           lo=1e-4, hi=10)


def ball_approach_frames(p: TimedBall, clip: Clip,
                         rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`TimedBall`."""
    t_c, k = contact_time(p, clip), p.size_1s * clip.side
    radii = (image_size(k, t_c, n / clip.fps) for n in range(clip.frames))
    return ball_frames(p, clip, rng, radii)
