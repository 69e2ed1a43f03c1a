"""Retina: Eq. (1)."""

from __future__ import annotations

import numpy as np


def luminance(frames: np.ndarray, scale: str) -> np.ndarray:
    """Gray levels as luminance: ``g / 255`` for ``scale="unit"``, ``g`` for ``"8bit"``."""
    L = frames.astype(np.float64)
    if scale == "unit":
        L *= 1.0 / 255.0
    return L


def photoreceptors(L: np.ndarray, L_prev: np.ndarray) -> np.ndarray:
    """Eq. (1): ``p_ij(t) = (L_ij(t) + f(L_ij)) / 2``, the mean of this and the last frame."""
    return 0.5 * (L + L_prev)
