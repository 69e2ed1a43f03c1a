"""Retina: the luminance scale of Eq. (1), and changes of the whole view (ours).

The stepper (:class:`~afvnn_cli.core.network.AFVNN`) takes Eq. (1) and (2)
together, by linearity, in :class:`~afvnn_cli.core.lamina.CartridgeChange`; the
equations as printed are the tests' oracle (``tests/reference/as_written.py``).
"""

from __future__ import annotations

import cv2
import numpy as np


def luminance_gain(scale: str) -> float:
    """Luminance per gray level: ``1/255`` for ``scale="unit"``, ``1`` for ``"8bit"``."""
    return 1.0 / 255.0 if scale == "unit" else 1.0


def pool_photoreceptors(frames: np.ndarray, k: int) -> np.ndarray:
    """Each photoreceptor the mean of ``k x k`` pixels (ours, ``retina_pool_below_fps``).

    The correlators of Eq. (5) compare neighbouring cells one frame apart, so their tuning
    is in cells per frame: at half the frame rate an image moves twice as many cells per
    step. Pooling ``k x k`` pixels divides that by ``k``.

    Parameters
    ----------
    frames
        Shape ``(B, H, W)``, ``H`` and ``W`` multiples of ``k``.
    k
        Pixels per side of a photoreceptor.

    Returns
    -------
    numpy.ndarray
        Shape ``(B, H // k, W // k)``, float64.

    Examples
    --------
    >>> pool_photoreceptors(np.arange(16, dtype=np.uint8).reshape(1, 4, 4), 2).tolist()
    [[[2.5, 4.5], [10.5, 12.5]]]
    """
    B, H, W = frames.shape
    return frames.reshape(B, H // k, k, W // k, k).mean(axis=(2, 4))


def region_means(frames: np.ndarray, grid: int = 4) -> np.ndarray:
    """Mean brightness of each cell of a ``grid x grid`` tiling, per stream (ours).

    Parameters
    ----------
    frames
        Shape ``(B, H, W)``, any real dtype.

    Returns
    -------
    numpy.ndarray
        Shape ``(B, grid * grid)``, float64, row-major.
    """
    return np.stack([cv2.resize(np.asarray(f, dtype=np.float32), (grid, grid),
                                interpolation=cv2.INTER_AREA).ravel()
                     for f in frames]).astype(np.float64)


def shared_change(now: np.ndarray, before: np.ndarray) -> np.ndarray:
    """The brightness change that every region shares, a fraction (ours, not in the paper).

    Each region's change is ``r = (now - before) / max(now, before)``; where all of
    a stream's regions changed the same way, the result is the smallest ``|r|``,
    else 0. A flicker, a light switched on or an exposure step brightens or darkens
    every region at once; a moving or approaching object changes some of them.

    Parameters
    ----------
    now, before
        :func:`region_means` of two frames, shape ``(B, regions)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(B,)``, in ``[0, 1]`` for non-negative brightness.

    Examples
    --------
    >>> before = np.array([[100.0, 100.0, 50.0, 50.0]])
    >>> shared_change(before * 1.25, before).round(3).tolist()  # every region 25 % up
    [0.2]
    >>> shared_change(before + [[10, 0, 0, 0]], before).tolist()  # one region only
    [0.0]
    """
    scale = np.maximum(np.maximum(now, before), 1e-12)
    r = (now - before) / scale
    same = np.all(r > 0, axis=-1) | np.all(r < 0, axis=-1)
    return np.where(same, np.abs(r).min(axis=-1), 0.0)


#: :func:`layout_change` compares a ``LAYOUT_GRID x LAYOUT_GRID`` tiling of the view: coarse
#: enough that motion within a shot moves little of it from one frame to the next, fine
#: enough that two shots of the same kind of scene (two highways) still differ.
LAYOUT_GRID = 16
#: ... and needs this much contrast per region, in gray levels, before a layout counts:
#: a small object on a uniform view is nearly all of its layout, and its own jitter would
#: otherwise read as a new scene.
LAYOUT_CONTRAST = 8.0


def layout_change(now: np.ndarray, before: np.ndarray) -> np.ndarray:
    """How far the view's coarse layout changed, ``[0, 2]`` (ours, not in the paper).

    With ``a``, ``b`` the :func:`region_means` of the two frames on a
    :data:`LAYOUT_GRID` grid, each less its own mean (so that a brightness step, which
    the flicker gate judges, is no change here),
    ``sum (a - b)^2 / (sum a^2 + sum b^2 + N c^2)``, ``N`` regions and ``c`` of
    :data:`LAYOUT_CONTRAST`. Within a shot the layout moves little from one frame to the
    next (under 0.1 on the 24 shared real clips until their last frames before contact, but
    for a camera's fast yaw, 0.57); a cut to another scene replaces it (0.24-1.3, about
    1 - their correlation).

    Parameters
    ----------
    now, before
        :func:`region_means` of two frames on the :data:`LAYOUT_GRID` grid, shape
        ``(B, regions)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(B,)``.

    Examples
    --------
    >>> before = np.array([[0.0, 100.0, 0.0, 100.0]])
    >>> layout_change(before + 30, before).tolist()  # brighter, same layout
    [0.0]
    >>> layout_change(before[:, ::-1], before).round(3).tolist()  # layout reversed
    [1.975]
    >>> dot = np.array([[100.0, 100.0, 100.0, 104.0]])  # a faint spot on a uniform view
    >>> layout_change(dot[:, ::-1], dot).round(3).tolist()  # ... jumps across it
    [0.114]
    """
    a = now - now.mean(axis=-1, keepdims=True)
    b = before - before.mean(axis=-1, keepdims=True)
    floor = now.shape[-1] * LAYOUT_CONTRAST ** 2
    return ((a - b) ** 2).sum(axis=-1) / ((a * a).sum(axis=-1) + (b * b).sum(axis=-1) + floor)
