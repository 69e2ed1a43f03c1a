"""Retina: Eq. (1).

The stepper (:class:`~afvnn_cli.core.network.AFVNN`) does not call these: it takes
Eq. (1) and (2) together, by linearity, in :class:`~afvnn_cli.core.lamina.CartridgeChange`.
They are the equation as written, for the Python API and as the tests' reading of it.
"""

from __future__ import annotations

import numpy as np


def luminance_gain(scale: str) -> float:
    """Luminance per gray level: ``1/255`` for ``scale="unit"``, ``1`` for ``"8bit"``."""
    return 1.0 / 255.0 if scale == "unit" else 1.0


def luminance(frames: np.ndarray, scale: str, out: np.ndarray | None = None) -> np.ndarray:
    """Gray levels as luminance: ``g / 255`` for ``scale="unit"``, ``g`` for ``"8bit"``."""
    if out is None:
        out = np.empty(frames.shape)  # float64; pass ``out`` for another precision
    # A cast copy, then an in-place product: faster than one mixed-type ufunc.
    np.copyto(out, frames, casting="unsafe")
    gain = luminance_gain(scale)
    if gain != 1.0:
        out *= gain
    return out


def photoreceptors(L: np.ndarray, L_prev: np.ndarray, out: np.ndarray | None = None
                   ) -> np.ndarray:
    """Eq. (1): ``p_ij(t) = (L_ij(t) + f(L_ij)) / 2``, the mean of this and the last frame."""
    out = np.add(L, L_prev, out=out)
    out *= 0.5
    return out
