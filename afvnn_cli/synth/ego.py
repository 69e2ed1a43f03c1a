"""Forward ego-motion: a camera driving down a street, with or without an obstacle ahead.

The world is in metres. A pinhole camera ``cam_height`` above a straight road moves
forward at ``speed`` and turns at ``yaw_rate``; the road (texture, dashed lane
lines, solid edge lines), the pavements and two textured facades with dark
posts every ``post_spacing`` at ``X = ±wall`` are laid in world coordinates, so the
whole scene flows outward from the focus of expansion. Every ray is traced to
the nearest surface (ground or facade; the sky above is flat), and each sample
is blurred over its footprint (:mod:`afvnn_cli.synth.mipmap`) so that the far
street does not alias.

An obstacle is the rear of a box (``object_size`` half-width, ``object_height``
tall, a lighter window band) standing on the road ``x_offset`` aside and moving
toward the camera at ``object_speed``. Its distance at time to contact ``τ`` is
``(speed + object_speed)·τ``, so its image half-width is
``f·object_size / ((speed + object_speed)·τ)``: the law and the label rule of
:mod:`afvnn_cli.synth.timed` with ``size_1s = f·object_size / (speed + object_speed)``.
Dead ahead (``x_offset`` = 0) it stays on the focus of expansion and expands faster
than the background around it; aside, it passes by and leaves the view.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import cv2
import numpy as np

from afvnn_cli.stabilise import shifted
from afvnn_cli.synth.base import Scene
from afvnn_cli.synth.draw import finish, grid, noise_texture, paint, rect, shake_shifts
from afvnn_cli.synth.mipmap import Mipmap, band, footprint
from afvnn_cli.synth.spec import Clip, param
from afvnn_cli.synth.timed import Jitter, Timing, contact_time, focal, image_size, timed_regions

_TILE = 256  # pixels of each periodic texture tile
_SUPER = 2  # the street is traced at this supersampling, then area-averaged
_FAR = 1e4  # metres: rays that hit nothing nearer see the sky


@dataclass(frozen=True)
class Street(Jitter, Scene):
    """A straight street seen from a car: the camera's motion and the scene's look."""

    speed: float = param(12.0, "camera forward speed, m/s", lo=0, hi=100)
    yaw_rate: float = param(0.0, "camera turn rate, degrees/s (+ turns right)", lo=-360,
                            hi=360)
    fov: float = param(60.0, "horizontal field of view, degrees", lo=5, hi=170)
    horizon: float = param(0.45, "horizon row, fraction of height from the top", lo=0.05,
                           hi=0.95)
    cam_height: float = param(1.3, "camera height, m", lo=0.05, hi=100)
    lane_half: float = param(1.75, "dashed lane lines at X = ±this, m", lo=0.1, hi=100)
    road_half: float = param(5.25, "solid edge lines at X = ±this; pavement beyond, m",
                             lo=0.1, hi=100)
    wall: float = param(8.0, "facades at X = ±this, m", lo=0.2, hi=1000)
    wall_height: float = param(12.0, "facade height, m", lo=0.1, hi=1000)
    post_spacing: float = param(7.0, "dark posts on the facades every this, m", lo=0.5,
                                hi=1000)
    ground_level: float = param(95.0, "asphalt mean gray level", lo=0, hi=255)
    ground_contrast: float = param(14.0, "asphalt texture std, gray levels", lo=0, hi=255)
    pavement_level: float = param(150.0, "pavement gray level", lo=0, hi=255)
    marking_level: float = param(215.0, "lane marking gray level", lo=0, hi=255)
    facade_level: float = param(135.0, "facade mean gray level", lo=0, hi=255)
    facade_contrast: float = param(35.0, "facade texture std, gray levels", lo=0, hi=255)
    post_level: float = param(60.0, "post gray level", lo=0, hi=255)
    sky_level: float = param(205.0, "sky gray level", lo=0, hi=255)
    texture_tile: float = param(4.0, "texture repeat on road and facades, m", lo=0.05,
                                hi=1000)
    haze: float = param(80.0, "distance over which texture fades to its mean, m", lo=0.1,
                        hi=1e6)
    shake: float = param(0.002, "camera shake: std of the image shift, fraction of side",
                         lo=0, hi=0.2)
    shake_corr: float = param(0.8, "frame-to-frame correlation of the shake (AR(1))", lo=0,
                              hi=0.999)


@dataclass(frozen=True)
class Obstacle(Timing, Street):
    """A box on the road, met at the contact time: ahead it hits, aside it passes."""

    object_size: float = param(0.6, "obstacle half-width, m", lo=0.01, hi=100)
    object_height: float = param(1.8, "obstacle height, m (above cam_height: it meets the "
                                 "camera)", lo=0.01, hi=100)
    object_speed: float = param(3.0, "obstacle speed toward the camera, m/s", lo=0, hi=100)
    x_offset: float = param(0.0, "obstacle centre's lateral offset, m (0: on the camera's "
                            "path)", lo=-100, hi=100)
    object_level: float = param(45.0, "obstacle gray level", lo=0, hi=255)
    window_level: float = param(150.0, "gray level of a band across its upper part", lo=0,
                                hi=255)


@dataclass(frozen=True)
class PassingObstacle(Obstacle):
    """A car in the next lane coming the other way: it grows, then passes by on the left."""

    object_size: float = param(0.9, "obstacle half-width, m", lo=0.01, hi=100)
    object_height: float = param(1.5, "obstacle height, m (above cam_height: it meets the "
                                 "camera)", lo=0.01, hi=100)
    object_speed: float = param(8.0, "obstacle speed toward the camera, m/s", lo=0, hi=100)
    x_offset: float = param(-3.5, "obstacle centre's lateral offset, m (0: on the camera's "
                            "path)", lo=-100, hi=100)


def size_1s(p: Obstacle, clip: Clip) -> float:
    """The obstacle's image half-width 1 s before contact, fraction of side."""
    closing = p.speed + p.object_speed
    return focal(p.fov, clip) * p.object_size / max(closing, 1e-6) / clip.side


def obstacle_regions(p: Obstacle, clip: Clip) -> list[tuple[int, int]]:
    """Label of :class:`Obstacle` (the rule of :func:`afvnn_cli.synth.timed.timed_regions`)."""
    return timed_regions(size_1s(p, clip), p, clip)


class _Tracer:
    """The street's surfaces along each (supersampled) pixel's ray, and their textures."""

    def __init__(self, p: Street, clip: Clip, rng: np.random.Generator) -> None:
        self.p, self.clip = p, clip
        self.ground_tex = Mipmap(noise_texture(rng, _TILE, _TILE, _TILE / 4))
        self.facade_tex = Mipmap(noise_texture(rng, _TILE, _TILE, _TILE / 4))
        w, h = clip.width * _SUPER, clip.height * _SUPER
        xx, yy = grid(w, h)
        self.f = np.float32(focal(p.fov, clip))
        # Ray slopes per unit forward distance, camera frame (b > 0 is up).
        self.a = ((xx + 0.5) / _SUPER - 0.5 - (clip.width - 1) / 2) / self.f
        self.b = (p.horizon * clip.height - ((yy + 0.5) / _SUPER - 0.5)) / self.f
        self._yaw: float | None = None

    def _trace(self, yaw: float) -> None:
        """Where each ray meets the street with the camera turned by ``yaw`` (cached).

        Per surface, its samples' flat indices and, as 1-D arrays over them, their
        world coordinates (metres, camera at Z = 0), haze, and footprint.
        """
        if yaw == self._yaw:
            return
        p = self.p
        c, s = np.float32(math.cos(yaw)), np.float32(math.sin(yaw))
        dx, dz, dy = self.a * c + s, c - self.a * s, self.b
        with np.errstate(divide="ignore"):
            s_ground = np.where(dy < 0, np.float32(p.cam_height) / -dy, np.float32(_FAR))
            s_wall = np.where(dx != 0, np.float32(p.wall) / np.abs(dx), np.float32(_FAR))
        height = p.cam_height + s_wall * dy
        on_wall = (s_wall < s_ground) & (height <= p.wall_height)
        on_ground = (s_ground <= s_wall) & (s_ground < _FAR)
        reach = np.hypot(dx, dz)
        texels = np.float32(_TILE / p.texture_tile)
        # Ground point (X, Z); facade point (Z, height), the right facade offset in
        # its tile so that the two sides do not mirror each other.
        gx = np.where(on_ground, s_ground * dx, 0).astype(np.float32)
        gz = np.where(on_ground, s_ground * dz, 0).astype(np.float32)
        wz = (np.where(on_wall, s_wall * dz, 0)
              + np.where(dx > 0, np.float32(0.37 * p.texture_tile), 0)).astype(np.float32)
        wy = np.where(on_wall, height, 0).astype(np.float32)
        along_g, along_w = footprint(gz), footprint(wz)
        blur_g = 0.3 * texels * np.maximum(footprint(gx), along_g)
        blur_w = 0.3 * texels * np.maximum(footprint(wy), along_w)
        self.ground = np.flatnonzero(on_ground)
        self.wall = np.flatnonzero(on_wall)
        g, w = self.ground, self.wall
        self.gu, self.gz = gx.flat[g] * texels, gz.flat[g]
        self.wz, self.wv = wz.flat[w], wy.flat[w] * texels
        self.along_g, self.along_w = along_g.flat[g], along_w.flat[w]
        # Texture fades with distance (haze); far off the pyramid blurs it anyway.
        self.fade_g = np.exp(-s_ground.flat[g] * reach.flat[g] / np.float32(p.haze))
        self.fade_w = np.exp(-s_wall.flat[w] * reach.flat[w] / np.float32(p.haze))
        self.mip_g = self.ground_tex.levels(blur_g.flat[g])
        self.mip_w = self.facade_tex.levels(blur_w.flat[w])
        ax = np.abs(gx.flat[g])
        self.lane = np.flatnonzero(np.abs(ax - p.lane_half) < 0.075)
        self.edge = np.flatnonzero(np.abs(ax - p.road_half) < 0.1)
        self.pavement = np.flatnonzero(ax > p.road_half + 0.1)
        self._yaw = yaw

    def image(self, z_cam: float, yaw: float) -> np.ndarray:
        """The street (float32, clip size) from a camera at ``z_cam`` turned by ``yaw`` rad."""
        self._trace(yaw)
        p = self.p
        texels = np.float32(_TILE / p.texture_tile)
        z = np.float32(z_cam)
        tex = self.ground_tex.sample(self.gu, (self.gz + z) * texels, self.mip_g)
        road = np.float32(p.ground_level) + np.float32(p.ground_contrast) * self.fade_g * tex
        # Dashes 3 m of every 9 m and posts 0.6 m wide, box-filtered along the street.
        lane = self.lane
        dash = band(self.gz[lane] + z, self.along_g[lane], 9.0, 3.0)
        road[lane] += dash * (np.float32(p.marking_level) - road[lane])
        road[self.edge] = p.marking_level
        road[self.pavement] = p.pavement_level
        wz = self.wz + z
        tex = self.facade_tex.sample(wz * texels, self.wv, self.mip_w)
        facade = np.float32(p.facade_level) + np.float32(p.facade_contrast) * self.fade_w * tex
        post = band(wz, self.along_w, p.post_spacing, 0.6)
        facade += post * (np.float32(p.post_level) - facade)
        image = np.full((self.clip.height * _SUPER, self.clip.width * _SUPER), p.sky_level,
                        np.float32)
        image.flat[self.ground] = road
        image.flat[self.wall] = facade
        return cv2.resize(image, (self.clip.width, self.clip.height),
                          interpolation=cv2.INTER_AREA)


def street_frames(p: Street, clip: Clip, rng: np.random.Generator,
                  obstacle: Obstacle | None = None) -> Iterator[np.ndarray]:
    """Frames of the street, with ``obstacle`` drawn over it when given."""
    tracer = _Tracer(p, clip, rng)
    shakes = shake_shifts(rng, p.shake * clip.side, p.shake_corr)
    xx, yy = grid(clip.width, clip.height)
    t_c = contact_time(obstacle, clip) if obstacle is not None else 0.0
    k = size_1s(obstacle, clip) * clip.side if obstacle is not None else 0.0
    static = None
    for n in range(clip.frames):
        t = n / clip.fps
        yaw = math.radians(p.yaw_rate) * t
        if p.speed or p.yaw_rate or static is None:
            static = tracer.image(p.speed * t, yaw)
        image = static.copy()
        if obstacle is not None:
            # The tracer's float32 focal length, as the clips were always drawn.
            image = _draw_obstacle(image, obstacle, clip, xx, yy,
                                   tracer.f,  # type: ignore[arg-type]
                                   image_size(k, t_c, t), yaw)
        if p.shake > 0:
            image = shifted(image, next(shakes))
        yield finish(image, rng, p.noise)


def _draw_obstacle(image: np.ndarray, p: Obstacle, clip: Clip, xx: np.ndarray,
                   yy: np.ndarray, f: float, r: float | None, yaw: float) -> np.ndarray:
    """Paint the obstacle whose image half-width would be ``r`` dead ahead (None: contact)."""
    if r is None:
        if p.x_offset == 0:
            image[:] = p.object_level
        return image
    depth = f * p.object_size / r  # metres ahead, along the road
    # World (x_offset, depth) in the turned camera's frame.
    x_cam = p.x_offset * math.cos(yaw) - depth * math.sin(yaw)
    z_cam = p.x_offset * math.sin(yaw) + depth * math.cos(yaw)
    if z_cam < 1e-3:  # at or behind the camera
        return image
    cx = (clip.width - 1) / 2 + f * x_cam / z_cam
    y_h = p.horizon * clip.height
    half = f * p.object_size / z_cam
    bottom = y_h + f * p.cam_height / z_cam
    top = y_h + f * (p.cam_height - p.object_height) / z_cam
    image = paint(image, rect(xx, yy, cx - half, top, cx + half, bottom), p.object_level)
    band = rect(xx, yy, cx - 0.8 * half, top + 0.1 * (bottom - top), cx + 0.8 * half,
                top + 0.4 * (bottom - top))
    return paint(image, band, p.window_level)


def cruise_frames(p: Street, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of the empty street (:class:`Street`)."""
    return street_frames(p, clip, rng)


def obstacle_frames(p: Obstacle, clip: Clip, rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Frames of :class:`Obstacle` and :class:`PassingObstacle`."""
    return street_frames(p, clip, rng, p)
