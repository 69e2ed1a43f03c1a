"""Prefiltered lookups for surfaces seen in perspective: a texture pyramid, periodic bands.

Far off, one pixel of a road or a facade covers many texels, and point samples of
the texture (or of dashes and posts) alias: they flicker as the camera moves,
most near the focus of expansion. Each sample is instead blurred over its
footprint (how far its world coordinate moves from one sample to the next), as a
camera's optics and pixel area do.
"""

from __future__ import annotations

import cv2
import numpy as np

LEVELS = 8
"""Pyramid levels: blur σ = 0, 1, 2, 4, ..., 64 texels."""


def footprint(coord: np.ndarray) -> np.ndarray:
    """How much ``coord`` changes from one sample to the next (|∂/∂x| + |∂/∂y|)."""
    gy, gx = np.gradient(coord)
    return (np.abs(gx) + np.abs(gy)).astype(np.float32)


class Mipmap:
    """A periodic texture tile, blurred at each pyramid level and sampled at a given blur."""

    def __init__(self, tile: np.ndarray) -> None:
        n, m = tile.shape
        fy, fx = np.fft.fftfreq(n)[:, None], np.fft.fftfreq(m)[None, :]
        spectrum = np.fft.fft2(tile)
        rows = []
        for i in range(LEVELS):
            sigma = 0.0 if i == 0 else 2.0 ** (i - 1)
            gain = np.exp(-2 * (np.pi * sigma) ** 2 * (fx * fx + fy * fy))
            # One texel of wrap-around padding keeps bilinear lookups inside a level.
            rows.append(np.pad(np.fft.ifft2(spectrum * gain).real, 1, mode="wrap"))
        self.atlas = np.vstack(rows).astype(np.float32)
        self.n, self.m = n, m

    def levels(self, sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row offsets of the two levels around blur ``sigma`` (texels), and the blend weight."""
        lam = np.where(sigma <= 1, sigma, 1 + np.log2(np.maximum(sigma, 1)))
        lam = np.clip(lam, 0, LEVELS - 1)
        lo = np.minimum(np.floor(lam), LEVELS - 2)
        step = self.n + 2
        return ((lo * step + 1).astype(np.float32), ((lo + 1) * step + 1).astype(np.float32),
                (lam - lo).astype(np.float32))

    def sample(self, u: np.ndarray, v: np.ndarray,
               levels: tuple[np.ndarray, np.ndarray, np.ndarray]) -> np.ndarray:
        """Bilinear samples at texel coordinates ``(u, v)``, blurred as ``levels`` says."""
        lo, hi, w = levels
        uu = _rows(_wrap(u, self.m) + 1)
        vv = _wrap(v, self.n)
        a = cv2.remap(self.atlas, uu, _rows(vv + lo), cv2.INTER_LINEAR).ravel()[: u.size]
        b = cv2.remap(self.atlas, uu, _rows(vv + hi), cv2.INTER_LINEAR).ravel()[: u.size]
        return (a + w.ravel() * (b - a)).reshape(u.shape)


def _rows(x: np.ndarray, cols: int = 4096) -> np.ndarray:
    # cv2.remap takes maps of fewer than 32767 columns: lay the samples out in rows.
    flat = x.astype(np.float32).ravel()
    padded = np.zeros(-(-flat.size // cols) * cols, np.float32)
    padded[: flat.size] = flat
    return padded.reshape(-1, cols)


def _wrap(x: np.ndarray, n: float) -> np.ndarray:
    # x mod n, faster than np.mod on floats.
    return x - np.floor(x * np.float32(1 / n)) * np.float32(n)


def band(z: np.ndarray, width_z: np.ndarray, period: float, width: float) -> np.ndarray:
    """Share of ``z ± width_z/2`` inside the bands ``[k·period, k·period + width)``."""
    w = np.maximum(width_z, np.float32(1e-4))

    def covered(x: np.ndarray) -> np.ndarray:  # band length in [0, x]
        k = np.floor(x * np.float32(1 / period))
        return k * np.float32(width) + np.minimum(x - k * np.float32(period), np.float32(width))

    return ((covered(z + w / 2) - covered(z - w / 2)) / w).astype(np.float32)
