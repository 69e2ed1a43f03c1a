"""Negatives that move without approaching: translation, a walker, a panning camera.

Directions are in degrees, counter-clockwise from image right: 0 moves right, 90
moves up, 180 left, 270 down. Speeds are fractions of the shorter side per frame.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from afvnn_cli.synth.base import Textured, textured_background
from afvnn_cli.synth.draw import background, capsule, disc, finish, grid, paint, rect, shape
from afvnn_cli.synth.spec import Clip, param


def _unit(direction: float) -> tuple[float, float]:
    # Image y points down, so "up" (90 degrees) is a negative y step.
    a = math.radians(direction)
    return math.cos(a), -math.sin(a)


@dataclass(frozen=True)
class TranslationFar(Textured):
    """A small, distant object crossing the view slowly at constant size."""

    shape: str = param("disc", "object shape", kind=str, choices=("disc", "square"))
    radius: float = param(0.04, "object radius / half-side, fraction of side", lo=0.001, hi=2)
    speed: float = param(0.008, "speed, fraction of side per frame", lo=0, hi=1)
    direction: float = param(0.0, "direction of motion, degrees (0 right, 90 up)", lo=-360,
                             hi=360)
    object_level: float = param(25.0, "object gray level", lo=0, hi=255)
    cx: float = param(0.5, "where the path crosses at mid-clip: x, fraction of width",
                      lo=-1, hi=2)
    cy: float = param(0.5, "where the path crosses at mid-clip: y, fraction of height",
                      lo=-1, hi=2)


@dataclass(frozen=True)
class TranslationNear(TranslationFar):
    """A large, near object sweeping across the view fast at constant size."""

    radius: float = param(0.18, "object radius / half-side, fraction of side", lo=0.001, hi=2)
    speed: float = param(0.02, "speed, fraction of side per frame", lo=0, hi=1)


def translation_frames(p: TranslationFar, clip: Clip,
                       rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of the translation scenarios: centre at (cx, cy) at frame (N − 1)/2."""
    bg = textured_background(p, clip, rng)
    xx, yy = grid(clip.width, clip.height)
    ux, uy = _unit(p.direction)
    step = p.speed * clip.side
    mid = (clip.frames - 1) / 2
    for t in range(clip.frames):
        cx = p.cx * (clip.width - 1) + ux * step * (t - mid)
        cy = p.cy * (clip.height - 1) + uy * step * (t - mid)
        alpha = shape(p.shape, xx, yy, cx, cy, p.radius * clip.side)
        yield finish(paint(bg.copy(), alpha, p.object_level), rng, p.noise)


@dataclass(frozen=True)
class Walker(Textured):
    """A tall dark figure walking slowly across the view, legs and arms swinging."""

    height: float = param(0.6, "figure height, fraction of side", lo=0.01, hi=2)
    speed: float = param(0.004, "walking speed, fraction of side per frame", lo=0, hi=1)
    direction: float = param(0.0, "0 walks right, 180 walks left (other angles: "
                             "along that line)", lo=-360, hi=360)
    gait_period: float = param(24.0, "frames per stride cycle", lo=1, hi=10000)
    object_level: float = param(30.0, "figure gray level", lo=0, hi=255)
    cx: float = param(0.5, "figure centre at mid-clip: x, fraction of width", lo=-1, hi=2)
    feet_y: float = param(0.85, "feet row at mid-clip, fraction of height", lo=-1, hi=2)


def _figure(xx: np.ndarray, yy: np.ndarray, x: float, feet: float, height: float,
            phase: float) -> np.ndarray:
    """Coverage of a stick-and-capsule figure with feet at (x, feet)."""
    u = height / 8  # proportions in "heads"
    hip, shoulder = (x, feet - 4 * u), (x, feet - 6.6 * u)
    swing = 0.45 * math.sin(phase)
    alpha = disc(xx, yy, x, feet - 7.4 * u, 0.55 * u)
    alpha = np.maximum(alpha, rect(xx, yy, x - 0.7 * u, shoulder[1], x + 0.7 * u, hip[1]))
    for sign in (1.0, -1.0):
        leg = (x + sign * swing * 4 * u, feet)
        arm = (x - sign * swing * 2.6 * u, feet - 3.8 * u)
        alpha = np.maximum(alpha, capsule(xx, yy, hip, leg, 0.28 * u))
        alpha = np.maximum(alpha, capsule(xx, yy, shoulder, arm, 0.2 * u))
    return alpha


def walker_frames(p: Walker, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`Walker`."""
    bg = textured_background(p, clip, rng)
    xx, yy = grid(clip.width, clip.height)
    ux, uy = _unit(p.direction)
    step, mid = p.speed * clip.side, (clip.frames - 1) / 2
    for t in range(clip.frames):
        x = p.cx * (clip.width - 1) + ux * step * (t - mid)
        feet = p.feet_y * (clip.height - 1) + uy * step * (t - mid)
        alpha = _figure(xx, yy, x, feet, p.height * clip.side, 2 * math.pi * t / p.gait_period)
        yield finish(paint(bg.copy(), alpha, p.object_level), rng, p.noise)


@dataclass(frozen=True)
class Pan(Textured):
    """A camera rotating in place: the whole (distant) scene slides at one speed."""

    speed: float = param(0.01, "image motion, fraction of side per frame", lo=0, hi=1)
    direction: float = param(180.0, "direction the scene moves, degrees (180: camera turns "
                             "right)", lo=-360, hi=360)


def pan_frames(p: Pan, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`Pan`: a periodic texture twice the frame, shifted with wrap-around."""
    world = background(rng, p.background, 2 * clip.height, 2 * clip.width, p.bg_level,
                       p.bg_contrast, p.texture_scale * clip.side)
    xx, yy = grid(clip.width, clip.height)
    ux, uy = _unit(p.direction)
    step = p.speed * clip.side
    for t in range(clip.frames):
        # The scene moves by +step: each output pixel samples the world behind it.
        mx = xx - np.float32(ux * step * t)
        my = yy - np.float32(uy * step * t)
        image = cv2.remap(world, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        yield finish(image, rng, p.noise)
