"""The AFVNN stepper: retina -> lamina -> medulla -> lobula, one frame at a time."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from afvnn_cli.core.lamina import cartridges, excitatory_flow
from afvnn_cli.core.lobula import lobula_input
from afvnn_cli.core.medulla import correlation, direction_potentials, medulla_output
from afvnn_cli.core.retina import luminance, photoreceptors
from afvnn_cli.core.shunting import shunting_step
from afvnn_cli.params import Params


@dataclass(frozen=True)
class NetworkOutput:
    """What one AFVNN step produces, per stream (leading batch axis ``B``).

    Attributes
    ----------
    membrane_potential
        ``Y_lob`` of Eq. (7), shape ``(B,)``.
    lobula_drive
        The input of Eq. (7), the change of ``sum M``, shape ``(B,)``.
    medulla_sum
        ``sum_pq M_pq`` of Eq. (6), shape ``(B,)``.
    m2h, m2v
        Direction potentials of Eq. (12), shape ``(B, 2m, 2n)``.
    """

    membrane_potential: np.ndarray
    lobula_drive: np.ndarray
    medulla_sum: np.ndarray
    m2h: np.ndarray
    m2v: np.ndarray


class AFVNN:
    """Stateful AFVNN for ``B`` independent streams of ``height x width`` gray frames.

    The delayed value ``f(.)`` of every quantity is its value at the previous
    frame; at the first frame it equals the current value, so every temporal
    difference starts at zero.
    """

    def __init__(self, params: Params | None = None, batch: int = 1):
        self.params = params or Params()
        self.batch = batch
        self._w = np.asarray(self.params.w_uv, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        """Forget all history: the next frame is treated as the first."""
        self._L_prev: np.ndarray | None = None
        self._X_prev: np.ndarray | None = None
        self._E_prev: np.ndarray | None = None
        self._x: np.ndarray | None = None
        self._x_prev: np.ndarray | None = None
        self._total_prev: np.ndarray | None = None
        self._y_lob = np.zeros(self.batch)

    def step(self, frames: np.ndarray) -> NetworkOutput:
        """Feed one frame per stream.

        Parameters
        ----------
        frames
            uint8 (or float) gray frames, shape ``(B, height, width)``.
        """
        P = self.params
        L = luminance(frames, P.luminance_scale)
        if self._L_prev is None:
            self._L_prev = L
        p = photoreceptors(L, self._L_prev)  # Eq. (1)
        self._L_prev = L
        X = cartridges(p, self._w)  # Eq. (2)
        if self._X_prev is None:
            self._X_prev = X
            self._E_prev = np.zeros_like(X)
            self._x = np.zeros_like(X)
        E = X - self._X_prev
        self._X_prev = X
        Y = excitatory_flow(E, self._E_prev, P.border)  # Eq. (3)
        self._E_prev = E
        x_prev = self._x
        x = shunting_step(x_prev, Y, P.A_l, P.B_l, P.dt, P.shunting)  # Eq. (4)
        self._x = x
        m = correlation(x, x_prev, P.correlator_sign)  # Eq. (5)
        if P.medulla_response == "rectified":
            m = np.abs(m)
        M = medulla_output(m, P.medulla_sigmoid)  # Eq. (6)
        if self._total_prev is None:
            self._total_prev = M.sum(axis=(-2, -1))
        drive, self._total_prev = lobula_input(M, self._total_prev)
        if P.lobula_input == "level":
            drive = self._total_prev
        self._y_lob = shunting_step(self._y_lob, drive, P.A_P, P.B_P, P.dt, P.shunting)  # Eq. (7)
        m2h, m2v = direction_potentials(x, x_prev, P.direction_sign)  # Eq. (11), (12)
        return NetworkOutput(self._y_lob, drive, self._total_prev, m2h, m2v)
