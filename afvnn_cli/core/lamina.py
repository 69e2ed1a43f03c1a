"""Lamina: cartridges (Eq. 2), excitatory flow (Eq. 3) and LMC shunting (Eq. 4)."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt

# The 8 neighbours of Eq. (3), centre excluded; 1/8 is a power of two, so the
# weighted sum equals the plain sum divided by 8 exactly.
_NEIGHBOURS = np.ones((3, 3))
_NEIGHBOURS[1, 1] = 0.0
# OpenCV's output depth for each array precision.
_DEPTH = {np.dtype(np.float64): cv2.CV_64F, np.dtype(np.float32): cv2.CV_32F}


def block_interiors(full: np.ndarray) -> np.ndarray:
    """The cartridges of Eq. (2) inside a whole-image 3x3 correlation ``(..., M, N)``.

    Eq. (2), ``X[6i+k, 6j+l] = sum_{u,v} w[u, v] p[8i+k+u, 8j+l+v]``, is a "valid"
    3x3 filter inside each 8x8 block: one correlation over the whole stack read at
    the block interiors, whose windows never leave their own block, so neither
    the image border nor the next stream of the stack (stacked as rows) reaches
    it. Returns a ``(..., M/8, 6, N/8, 6)`` view: the 6x6 interior of every block.
    """
    *lead, M, N = full.shape
    return full.reshape(*lead, M // 8, 8, N // 8, 8)[..., 1:7, :, 1:7]


def _copy_interiors(full: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Write :func:`block_interiors` of ``full`` into ``out`` ``(..., 6M/8, 6N/8)``.

    ``out`` may be a strided view (a padded grid's interior); reshaped without a
    copy, so that the values land in it, not in a temporary.
    """
    *lead, R, S = out.shape
    np.copyto(np.reshape(out, (*lead, R // 6, 6, S // 6, 6), copy=False),
              block_interiors(full))
    return out


def _separate(kernel: np.ndarray, dtype: np.dtype) -> tuple[np.ndarray, np.ndarray] | None:
    """``(kx, ky)`` with ``kernel = outer(ky, kx)`` when the 3x3 kernel has rank 1, else None.

    Two 3-tap passes cost less than one 9-tap pass (a third less in float64).
    """
    u, sv, vt = np.linalg.svd(kernel)
    if sv[0] == 0.0 or sv[1] > 1e-12 * sv[0]:
        return None
    root = np.sqrt(sv[0])
    return (vt[0] * root).astype(dtype), (u[:, 0] * root).astype(dtype)


class CartridgeChange:
    """``E = X - f(X)`` (the input of Eq. 3) straight from the gray frames.

    Eq. (1) averages this and the last frame's luminance and Eq. (2) is linear, so
    ``X(t) - X(t-1) = C[L(t) - L(t-2)] / 2`` with ``C`` the block-interior filter of
    Eq. (2) (:func:`block_interiors`). Each frame then costs one difference of raw
    frames (exact for 8-bit frames), one 3x3 filter with the luminance scale and the
    1/2 folded into the weights, and one copy of the block interiors. Before the first frame
    the earlier frames equal it, so ``E`` starts at 0. Streams are stacked as rows
    of one image; as :func:`block_interiors` says, no window reaches across them.

    Parameters
    ----------
    shape
        ``(B, M, N)`` of the frame stacks, ``M, N`` multiples of 8.
    w
        The 3x3 weights ``w_uv``.
    gain
        The luminance per gray level of Eq. (1): 1/255 or 1.
    dtype
        float64 or float32.
    """

    def __init__(self, shape: tuple[int, int, int], w: npt.ArrayLike, gain: float,
                 dtype: npt.DTypeLike = np.float64):
        B, M, N = shape
        self.dtype = np.dtype(dtype)
        self._rows = (B * M, N)
        kernel = np.asarray(w, dtype=np.float64) * (gain / 2.0)
        self._kernel = kernel.astype(self.dtype)
        self._separable = _separate(kernel, self.dtype)
        self._diff = np.empty(self._rows, dtype=self.dtype)
        self._full = np.empty((B, M, N), dtype=self.dtype)
        self._older: np.ndarray | None = None  # the frames at t-2
        self._last: np.ndarray | None = None  # the frames at t-1

    def reset(self) -> None:
        """Forget the earlier frames: the next one is treated as the first."""
        self._older = self._last = None

    def __call__(self, frames: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Write ``X(t) - X(t-1)`` for the ``(B, M, N)`` frames into ``out`` ``(B, 6M/8, 6N/8)``.

        ``out`` may be a strided view (such as a padded grid's interior).
        """
        g = frames.reshape(self._rows)
        g = g.copy() if g.dtype == np.uint8 else g.astype(self.dtype)  # kept for t+2
        if self._older is None or self._last is None:
            self._older = self._last = g
        depth = _DEPTH[self.dtype]
        cv2.subtract(g, self._older, dst=self._diff, dtype=depth)
        full = self._full.reshape(self._rows)
        if self._separable is not None:  # the default box of w_uv = 1/9: rows, then columns
            kx, ky = self._separable
            cv2.sepFilter2D(self._diff, depth, kx, ky, dst=full, borderType=cv2.BORDER_REPLICATE)
        else:
            cv2.filter2D(self._diff, depth, self._kernel, dst=full,
                         borderType=cv2.BORDER_REPLICATE)
        _copy_interiors(self._full, out)
        self._older, self._last = self._last, g
        return out


class NeighbourMean:
    """The mean of the 8 neighbours of every cartridge, for stacks of one fixed shape.

    Works on grids stored with a one-cell frame of padding, ``(..., R + 2, S + 2)``
    (see :meth:`padded`), so that each call is one 3x3 filter (Eq. 3) and the
    padding keeps the filter from mixing the streams of a stack. ``border`` says
    what lies outside the grid: ``"replicate"`` repeats the edge, ``"zero"`` puts
    zeros (still dividing by 8), ``"mean-existing"`` averages only the neighbours
    that exist.
    """

    def __init__(self, shape: tuple[int, ...], border: str,
                 dtype: npt.DTypeLike = np.float64):
        *lead, R, S = shape
        self.border = border
        self.shape = (*lead, R + 2, S + 2)
        self.dtype = np.dtype(dtype)
        self._full = np.empty(self.shape, dtype=self.dtype)
        kernel = _NEIGHBOURS / 8.0 if border != "mean-existing" else _NEIGHBOURS
        self._kernel = kernel.astype(self.dtype)
        self._count: np.ndarray | None = None
        if border == "mean-existing":
            count = np.full((R, S), 8.0)
            count[0, :] = count[-1, :] = count[:, 0] = count[:, -1] = 5.0
            count[0, 0] = count[0, -1] = count[-1, 0] = count[-1, -1] = 3.0
            self._count = count.astype(self.dtype)

    def padded(self) -> np.ndarray:
        """A zeroed padded grid; write the values into ``[..., 1:-1, 1:-1]``."""
        return np.zeros(self.shape, dtype=self.dtype)

    def __call__(self, pad: np.ndarray) -> np.ndarray:
        """The neighbour means of the grid held in ``pad``'s interior.

        Fills ``pad``'s frame as ``border`` says. The result is a view into a
        buffer of this object, overwritten by the next call.
        """
        if self.border == "replicate":
            pad[..., 0, 1:-1] = pad[..., 1, 1:-1]
            pad[..., -1, 1:-1] = pad[..., -2, 1:-1]
            pad[..., :, 0] = pad[..., :, 1]
            pad[..., :, -1] = pad[..., :, -2]
        width = self.shape[-1]
        cv2.filter2D(pad.reshape(-1, width), _DEPTH[self.dtype], self._kernel,
                     dst=self._full.reshape(-1, width), borderType=cv2.BORDER_CONSTANT)
        inner = self._full[..., 1:-1, 1:-1]
        if self._count is not None:
            np.divide(inner, self._count, out=inner)
        return inner
