"""Drawing primitives: anti-aliased coverage masks, textures, compositing, sensor noise.

Images are float32 gray levels until :func:`finish` quantises them. Pixel (x, y)
has its centre at integer coordinates; coverage masks are the fraction of each
pixel inside a shape (exact for rectangles, a 1-pixel linear ramp for discs and
capsules), so an object's area and position are sub-pixel accurate.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np


def grid(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates ``(xx, yy)``, float32, shape (height, width)."""
    xx, yy = np.meshgrid(np.arange(width, dtype=np.float32),
                         np.arange(height, dtype=np.float32))
    return xx, yy


def disc(xx: np.ndarray, yy: np.ndarray, cx: float, cy: float, r: float) -> np.ndarray:
    """Coverage of a disc of radius ``r`` centred at (cx, cy)."""
    d = np.hypot(xx - np.float32(cx), yy - np.float32(cy))
    return np.clip(np.float32(r + 0.5) - d, 0.0, 1.0)


def _span(c: np.ndarray, lo: float, hi: float) -> np.ndarray:
    # Overlap of the pixel [c - 0.5, c + 0.5] with [lo, hi].
    return np.clip(np.minimum(c + 0.5, np.float32(hi)) - np.maximum(c - 0.5, np.float32(lo)),
                   0.0, 1.0)


def rect(xx: np.ndarray, yy: np.ndarray, x0: float, y0: float, x1: float,
         y1: float) -> np.ndarray:
    """Exact coverage of the axis-aligned rectangle [x0, x1] x [y0, y1]."""
    return _span(xx[:1, :], x0, x1) * _span(yy[:, :1], y0, y1)


def capsule(xx: np.ndarray, yy: np.ndarray, p: tuple[float, float], q: tuple[float, float],
            half_width: float) -> np.ndarray:
    """Coverage of a segment p-q thickened by ``half_width`` (a limb of the walker)."""
    px, py = p
    dx, dy = q[0] - px, q[1] - py
    length2 = max(dx * dx + dy * dy, 1e-9)
    s = np.clip(((xx - px) * dx + (yy - py) * dy) / np.float32(length2), 0.0, 1.0)
    d = np.hypot(xx - px - s * dx, yy - py - s * dy)
    return np.clip(np.float32(half_width + 0.5) - d, 0.0, 1.0)


def shape(kind: str, xx: np.ndarray, yy: np.ndarray, cx: float, cy: float,
          r: float) -> np.ndarray:
    """A disc of radius ``r`` or a square of half-side ``r``."""
    if kind == "square":
        return rect(xx, yy, cx - r, cy - r, cx + r, cy + r)
    return disc(xx, yy, cx, cy, r)


def paint(base: np.ndarray, alpha: np.ndarray, value: float | np.ndarray) -> np.ndarray:
    """``base`` with ``value`` laid over it where ``alpha`` covers (in place)."""
    base += alpha * (value - base)
    return base


def noise_texture(rng: np.random.Generator, height: int, width: int, scale: float) -> np.ndarray:
    """Zero-mean, unit-std, periodic 1/f noise: a natural-looking texture.

    Parameters
    ----------
    scale
        Wavelength (pixels) below which the spectrum flattens: the size of the
        coarsest blobs. Components finer than 2 pixels are cut to limit aliasing.
    """
    fy = np.fft.fftfreq(height)[:, None]
    fx = np.fft.rfftfreq(width)[None, :]
    f = np.hypot(fx, fy)
    amplitude = np.exp(-((f / 0.35) ** 2)) / np.maximum(f, 1.0 / max(scale, 2.0))
    amplitude[0, 0] = 0.0
    white = np.fft.rfft2(rng.standard_normal((height, width)))
    tex = np.fft.irfft2(white * amplitude, s=(height, width))
    std = tex.std()
    return (tex / std if std > 0 else tex).astype(np.float32)


def background(rng: np.random.Generator, kind: str, height: int, width: int, level: float,
               contrast: float, scale_px: float) -> np.ndarray:
    """A static background: ``level`` plus texture of std ``contrast`` (or uniform)."""
    if kind == "uniform":
        return np.full((height, width), level, np.float32)
    return np.float32(level) + np.float32(contrast) * noise_texture(rng, height, width, scale_px)


def shake_shifts(rng: np.random.Generator, sigma: float, corr: float) -> Iterator[np.ndarray]:
    """Endless (dx, dy) camera-shake shifts in pixels: AR(1) of std ``sigma``, correlation ``corr``.

    Each shift is drawn when it is asked for, so a renderer that asks once per frame
    before adding that frame's sensor noise keeps the random stream in one order.
    """
    shift = sigma * rng.standard_normal(2)
    while True:
        yield shift
        shift = corr * shift + math.sqrt(1 - corr * corr) * sigma * rng.standard_normal(2)


def finish(image: np.ndarray, rng: np.random.Generator, noise: float) -> np.ndarray:
    """Add Gaussian sensor noise of std ``noise`` gray levels and quantise to uint8."""
    if noise > 0:
        image = image + np.float32(noise) * rng.standard_normal(image.shape, dtype=np.float32)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)
