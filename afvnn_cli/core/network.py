"""The AFVNN stepper: retina -> lamina -> medulla -> lobula, one frame at a time.

Speed (docs/performance.md): every per-cell array is allocated once per stream
shape and updated in place; the 3x3 stages of Eq. (1)-(4) run as OpenCV filters
over the stack of every stream's frames; Eq. (1) and (2) run as
one filter of the frames' difference
(:class:`~afvnn_cli.core.lamina.CartridgeChange`, by linearity); the medulla keeps
last frame's block features (:func:`~afvnn_cli.core.medulla.block_features`)
rather than last frame's LMCs, with the signs of Eq. (5) and (12) in their weights.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from afvnn_cli.core.lamina import CartridgeChange, NeighbourMean
from afvnn_cli.core.lobula import lobula_input
from afvnn_cli.core.medulla import (
    block_features,
    correlate_features,
    feature_weights,
    medulla_output,
)
from afvnn_cli.core.retina import luminance_gain
from afvnn_cli.core.shunting import shunting_step
from afvnn_cli.params import Params


class NetworkOutput(NamedTuple):
    """What one AFVNN step produces, per stream (leading batch axis ``B``).

    ``m2`` and ``medulla`` are views of the stepper's own buffers, overwritten by the
    next step; the other arrays are new every step.

    Attributes
    ----------
    membrane_potential
        ``Y_lob`` of Eq. (7), shape ``(B,)``.
    lobula_drive
        The input of Eq. (7), the change of ``sum M`` (or ``sum M`` itself with
        ``lobula_input: level``), shape ``(B,)``.
    medulla_sum
        ``sum_pq M_pq`` of Eq. (6), shape ``(B,)``.
    m2
        Direction potentials ``(m2h, m2v)`` of Eq. (12), shape ``(B, 2, 2m, 2n)``.
    medulla
        ``M_pq`` of Eq. (6), shape ``(B, 2m, 2n)``.
    """

    membrane_potential: np.ndarray
    lobula_drive: np.ndarray
    medulla_sum: np.ndarray
    m2: np.ndarray
    medulla: np.ndarray


class _Front:
    """Eq. (1)-(4) for ``B`` streams: frames in, LMC potentials ``x`` out, in place."""

    def __init__(self, B: int, H: int, W: int, params: Params, dtype: npt.DTypeLike):
        R, S = 6 * H // 8, 6 * W // 8
        self.cartridge_change = CartridgeChange(
            (B, H, W), params.w_uv, luminance_gain(params.luminance_scale), dtype)
        self.neighbour_mean = NeighbourMean((B, R, S), params.border, dtype)
        # E is kept padded, the layout NeighbourMean filters: (padded, interior view).
        self.E = self._padded()
        self.E_prev = self._padded()
        self.Y: np.ndarray = np.empty((B, R, S), dtype=dtype)
        self.x: np.ndarray = np.zeros((B, R, S), dtype=dtype)
        self.params = params

    def _padded(self) -> tuple[np.ndarray, np.ndarray]:
        pad = self.neighbour_mean.padded()
        return pad, pad[:, 1:-1, 1:-1]

    def reset(self) -> None:
        self.cartridge_change.reset()
        self.E_prev[0].fill(0.0)
        self.x.fill(0.0)

    def step(self, frames: np.ndarray) -> np.ndarray:
        # Eq. (1), (2): E = X - f(X) of the cartridges, straight from the gray frames.
        E = self.E[1]
        self.cartridge_change(frames, out=E)
        # Eq. (3): Y = E - mean of the neighbours' f(E).
        np.subtract(E, self.neighbour_mean(self.E_prev[0]), out=self.Y)
        self.E, self.E_prev = self.E_prev, self.E
        P = self.params
        return shunting_step(self.x, self.Y, P.A_l, P.B_l, P.dt, P.shunting, out=self.x)  # Eq. (4)


class _Buffers:
    """The state and work arrays of ``B`` streams of ``H x W`` frames."""

    def __init__(self, B: int, H: int, W: int, params: Params, dtype: npt.DTypeLike = np.float64):
        R, S = 6 * H // 8, 6 * W // 8
        cells = (R // 3) * (S // 3)
        f = functools.partial(np.empty, dtype=dtype)
        self.shape = (B, H, W)
        self.front = _Front(B, H, W, params, dtype)
        self.F: np.ndarray = f((B, 4, cells))
        self.F_prev: np.ndarray = np.zeros((B, 4, cells), dtype=dtype)
        self.m = f((B, 3, cells))
        self.m_work = f((B, 3, cells))
        self.M = f((B, R // 3, S // 3))
        self.M_flat = self.M.reshape(B, cells)
        self.m2 = self.m[:, 1:].reshape(B, 2, R // 3, S // 3)


#: Steps after a reset whose medulla output is zero by construction, not a measurement:
#: at the first, every temporal difference is zero; at the second, the correlator's
#: delayed arm (Eq. 5) still holds the first step's zero change.
PRIMING_STEPS = 2


class AFVNN:
    """Stateful AFVNN for ``B`` independent streams of ``height x width`` gray frames.

    The delayed value ``f(.)`` of every quantity is its value at the previous
    frame; at the first frame it equals the current value, so every temporal
    difference starts at zero. :attr:`steps` counts the steps since the reset; the
    output measures motion once it exceeds :data:`PRIMING_STEPS`.
    """

    def __init__(self, params: Params | None = None, batch: int = 1):
        self.params = params or Params()
        self.batch = batch
        self._dtype = np.dtype(self.params.precision)
        P = self.params
        # Signs of m (Eq. 5), then m2h and m2v (Eq. 12), folded into the block features.
        self._weights = feature_weights(
            (P.correlator_sign, P.direction_sign, P.direction_sign), self._dtype)
        self._buf: _Buffers | None = None
        self.reset()

    def reset(self) -> None:
        """Forget all history: the next frame is treated as the first."""
        self._first = True
        self.steps = 0
        self._total_prev = np.zeros(self.batch)
        self._y_lob = np.zeros(self.batch)

    def step(self, frames: np.ndarray) -> NetworkOutput:
        """Feed one frame per stream.

        Parameters
        ----------
        frames
            uint8 (or float) gray frames, shape ``(B, height, width)``.
        """
        P = self.params
        b = self._buffers(frames.shape)
        if self._first:
            b.front.reset()
        x = b.front.step(frames)  # Eq. (1)-(4)
        block_features(x, out=b.F, weights=self._weights)
        if self._first:
            b.F_prev[...] = b.F
        correlate_features(b.F, b.F_prev, out=b.m, work=b.m_work)  # Eq. (5), (12)
        b.F, b.F_prev = b.F_prev, b.F
        m = b.m[:, 0]
        if P.medulla_response == "rectified":
            m = np.abs(m, out=b.M_flat)
        medulla_output(m, P.medulla_sigmoid, out=b.M_flat)  # Eq. (6)
        M = b.M
        if self._first:
            self._total_prev = M.sum(axis=(-2, -1), dtype=np.float64)
        drive, self._total_prev = lobula_input(M, self._total_prev)
        if P.lobula_input == "level":
            drive = self._total_prev
        self._y_lob = shunting_step(self._y_lob, drive, P.A_P, P.B_P, P.dt, P.shunting)  # Eq. (7)
        self._first = False
        self.steps += 1
        return NetworkOutput(self._y_lob, drive, self._total_prev, b.m2, M)

    def _buffers(self, shape: tuple[int, ...]) -> _Buffers:
        if len(shape) != 3 or shape[0] != self.batch:
            raise ValueError(f"expected frames of shape ({self.batch}, H, W), got {shape}")
        b = self._buf
        if b is None or b.shape != shape:
            b = self._buf = _Buffers(*shape, self.params, self._dtype)
            self._first = True
            self.steps = 0
        return b
