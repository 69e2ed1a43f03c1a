"""Approaches over a ground plane seen in perspective: a rolling ball, a car ahead.

A pinhole camera at height ``h`` looks level; the horizon is row ``y_h``. A floor
point at distance ``Z`` and lateral offset ``X`` projects to
``y = y_h + f·h/Z``, ``x = c_x + f·X/Z``. Lengths are in units of the object
(ball radius, car half-width), so an object whose image half-size is ``r`` has its
base on the floor at ``y_h + r·h`` and its centre ``X`` units aside at
``c_x + r·X``: approaching, it grows and moves down the image. ``r(t)`` follows the
constant-speed law of :mod:`afvnn_cli.synth.approach`, as does the label rule.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from afvnn_cli.stabilise import shifted
from afvnn_cli.synth.approach import Approach, contact_frame, half_size
from afvnn_cli.synth.base import Textured, textured_background
from afvnn_cli.synth.draw import (
    disc,
    finish,
    grid,
    noise_texture,
    paint,
    rect,
    shake_shifts,
)
from afvnn_cli.synth.spec import Clip, param

_TILE = 256  # pixels of the periodic texture tile laid on the ground
_SUPER = 2  # the static ground is drawn at this supersampling, then area-averaged


@dataclass(frozen=True)
class Ground:
    """Camera geometry and the ground's look (mixed into the ground scenarios)."""

    horizon: float = param(0.35, "horizon row, fraction of height from the top", lo=0, hi=0.95)
    fov: float = param(60.0, "horizontal field of view, degrees", lo=5, hi=170)
    x_offset: float = param(0.0, "object's lateral offset, object units (0 = dead ahead)",
                            lo=-50, hi=50)
    ground_level: float = param(130.0, "ground mean gray level", lo=0, hi=255)
    ground_contrast: float = param(30.0, "ground texture std, gray levels", lo=0, hi=255)
    ground_tile: float = param(3.0, "ground texture repeat, object units", lo=0.01, hi=1000)
    haze: float = param(60.0, "distance (object units) over which ground texture fades",
                        lo=0.1, hi=1e6)


@dataclass(frozen=True)
class Ball(Ground, Textured):
    """A shaded ball on the floor of a room, seen by a low camera."""

    cam_height: float = param(2.5, "camera height, ball radii (> 1: the ball moves down)",
                              lo=0, hi=100)
    object_level: float = param(35.0, "ball gray level at its rim", lo=0, hi=255)
    shading: float = param(45.0, "extra gray at the ball's centre (a lit sphere)", lo=-255,
                           hi=255)
    bg_level: float = param(175.0, "wall (above the horizon) mean gray level", lo=0, hi=255)
    bg_contrast: float = param(15.0, "wall texture std, gray levels", lo=0, hi=255)


@dataclass(frozen=True)
class GroundApproach(Ball, Approach):
    """The paper's robot setting: a ball rolls toward a low camera over a floor texture."""

    r0: float = param(0.025, "ball image radius at frame 0, fraction of side", lo=0.001, hi=2)


@dataclass(frozen=True)
class CarApproach(Ground, Approach, Textured):
    """A car ahead closing in: a rectangle expanding over a road, the camera shaking."""

    r0: float = param(0.04, "car image half-width at frame 0, fraction of side", lo=0.001,
                      hi=2)
    horizon: float = param(0.45, "horizon row, fraction of height from the top", lo=0, hi=0.95)
    cam_height: float = param(1.45, "camera height, car half-widths", lo=0, hi=100)
    car_height: float = param(1.65, "car height, car half-widths", lo=0.05, hi=100)
    object_level: float = param(50.0, "car body gray level", lo=0, hi=255)
    window_level: float = param(140.0, "rear window gray level", lo=0, hi=255)
    ground_level: float = param(95.0, "asphalt mean gray level", lo=0, hi=255)
    ground_contrast: float = param(10.0, "asphalt texture std, gray levels", lo=0, hi=255)
    lane_half: float = param(1.95, "lane lines at X = ±this, car half-widths", lo=0.1, hi=100)
    marking_level: float = param(215.0, "lane marking gray level", lo=0, hi=255)
    verge_level: float = param(125.0, "gray level beyond the road (|X| > 3 lane_half)", lo=0,
                               hi=255)
    bg_level: float = param(200.0, "sky mean gray level", lo=0, hi=255)
    bg_contrast: float = param(6.0, "sky texture std, gray levels", lo=0, hi=255)
    shake: float = param(0.004, "camera shake: std of the image shift, fraction of side",
                         lo=0, hi=0.2)
    shake_corr: float = param(0.8, "frame-to-frame correlation of the shake (AR(1))", lo=0,
                              hi=0.999)


def _focal(p: Ground, clip: Clip) -> float:
    return (clip.width / 2) / math.tan(math.radians(p.fov) / 2)


def _floor_coords(p: Ground, clip: Clip, cam_height: float) -> tuple[np.ndarray, ...]:
    """Supersampled ground coordinates (X, Z) per pixel, and the below-horizon mask."""
    w, h = clip.width * _SUPER, clip.height * _SUPER
    xx, yy = grid(w, h)
    # Supersample centres expressed in output pixels.
    xx = (xx + 0.5) / _SUPER - 0.5
    yy = (yy + 0.5) / _SUPER - 0.5
    f = _focal(p, clip)
    below = yy > p.horizon * clip.height
    depth = np.where(below, f * cam_height / np.maximum(yy - p.horizon * clip.height, 1e-3),
                     np.inf).astype(np.float32)
    lateral = (xx - (clip.width - 1) / 2) * depth / np.float32(f)
    return lateral, depth, below


def _ground(p: Ground, clip: Clip, rng: np.random.Generator, cam_height: float,
            above: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The textured ground in perspective (supersampled), with its (X, Z) maps."""
    lateral, depth, below = _floor_coords(p, clip, cam_height)
    tile = noise_texture(rng, _TILE, _TILE, _TILE / 4)
    scale = np.float32(_TILE / p.ground_tile)
    safe_depth = np.where(below, depth, 0).astype(np.float32)
    tex = cv2.remap(tile, lateral * scale, safe_depth * scale, cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_WRAP)
    # Far texture is finer than a pixel; fading it avoids aliasing near the horizon.
    fade = np.exp(-safe_depth / np.float32(p.haze))
    floor = np.float32(p.ground_level) + np.float32(p.ground_contrast) * tex * fade
    above_big = cv2.resize(above, (clip.width * _SUPER, clip.height * _SUPER),
                           interpolation=cv2.INTER_NEAREST)
    return np.where(below, floor, above_big).astype(np.float32), lateral, safe_depth


def _downsample(image: np.ndarray, clip: Clip) -> np.ndarray:
    return cv2.resize(image, (clip.width, clip.height), interpolation=cv2.INTER_AREA)


def ball_frames(p: Ball, clip: Clip, rng: np.random.Generator,
                radii: Iterator[float | None]) -> Iterator[np.ndarray]:
    """The ball of ``p`` with image radius ``r`` per frame (``None``: it fills the view).

    Its centre is ``(c_x + r·x_offset, y_h + r·(cam_height − 1))``: the ball rests on
    the floor ``x_offset`` radii aside.
    """
    wall = textured_background(p, clip, rng)
    scene = _downsample(_ground(p, clip, rng, p.cam_height, wall)[0], clip)
    xx, yy = grid(clip.width, clip.height)
    cx0, y_h = (clip.width - 1) / 2, p.horizon * clip.height
    for r in radii:
        if r is None:
            image = np.full_like(scene, p.object_level + p.shading)
        else:
            cx, cy = cx0 + r * p.x_offset, y_h + r * (p.cam_height - 1)
            d2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / np.float32(r * r)
            value = p.object_level + p.shading * np.sqrt(np.clip(1 - d2, 0, 1))
            image = paint(scene.copy(), disc(xx, yy, cx, cy, r), value)
        yield finish(image, rng, p.noise)


def ground_frames(p: GroundApproach, clip: Clip,
                  rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`GroundApproach`."""
    contact = contact_frame(p, clip)
    radii = (half_size(p.r0 * clip.side, contact, t) for t in range(clip.frames))
    return ball_frames(p, clip, rng, radii)


def _road(p: CarApproach, clip: Clip, rng: np.random.Generator) -> np.ndarray:
    sky = textured_background(p, clip, rng)
    road, lateral, depth = _ground(p, clip, rng, p.cam_height, sky)
    on_ground = depth > 0
    # Dashed lane lines: 0.16 units wide, 3 units painted out of every 8.
    line = np.abs(np.abs(lateral) - p.lane_half) < 0.08
    dashed = np.mod(depth, 8.0) < 3.0
    road = np.where(on_ground & line & dashed, np.float32(p.marking_level), road)
    verge = on_ground & (np.abs(lateral) > 3 * p.lane_half)
    road = np.where(verge, np.float32(p.verge_level), road)
    return _downsample(road.astype(np.float32), clip)


def car_frames(p: CarApproach, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`CarApproach`."""
    scene = _road(p, clip, rng)
    xx, yy = grid(clip.width, clip.height)
    contact = contact_frame(p, clip)
    cx0, y_h = (clip.width - 1) / 2, p.horizon * clip.height
    shakes = shake_shifts(rng, p.shake * clip.side, p.shake_corr)
    for t in range(clip.frames):
        r = half_size(p.r0 * clip.side, contact, t)
        cx, bottom = cx0 + r * p.x_offset, y_h + r * p.cam_height
        top = bottom - r * p.car_height
        image = paint(scene.copy(), rect(xx, yy, cx - r, top, cx + r, bottom), p.object_level)
        window = rect(xx, yy, cx - 0.8 * r, top + 0.1 * r * p.car_height, cx + 0.8 * r,
                      top + 0.4 * r * p.car_height)
        image = paint(image, window, p.window_level)
        yield finish(shifted(image, next(shakes)), rng, p.noise)
