"""The LGMD model as it was before the OpenCV rewrite (issue 18), frozen as the test oracle.

Verbatim the float64 NumPy transcription of afvnn_cli/models/lgmd.py at 73f13b8
(np.pad and nine shifted adds per 3x3 filter); tests/test_lgmd_oracle.py checks
that the optimized model gives the same outputs to 1e-9 in float64. Not part of
the package: nothing may import it but the tests.
"""

from __future__ import annotations

import numpy as np

from afvnn_cli.avcdm.alarm import SpikeWindow
from afvnn_cli.models.lgmd_params import LgmdParams

# float64 rounds 1/(1+exp(-x)) to exactly 1 for x > ~36.7; kappa is kept in the
# open interval (0, 1) that the sigmoid promises, so a threshold T_s < 1 stays meaningful.
_KAPPA_MAX = float(np.nextafter(1.0, 0.0))


def conv3x3(x: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """3x3 correlation of every image of a ``(B, H, W)`` stack, borders replicated.

    Parameters
    ----------
    x
        Stack ``(B, H, W)``.
    kernel
        ``(3, 3)`` weights; ``kernel[1 + du, 1 + dv]`` weighs pixel ``(r + du, c + dv)``.
    """
    h, w = x.shape[1:]
    padded = np.pad(x, ((0, 0), (1, 1), (1, 1)), mode="edge")
    out = np.zeros_like(x, dtype=np.float64)
    for u in range(3):
        for v in range(3):
            if kernel[u, v] != 0:
                out += kernel[u, v] * padded[:, u : u + h, v : v + w]
    return out


def photoreceptor_layer(
    lum: np.ndarray, prev_lum: np.ndarray, prev_p: np.ndarray, persistence: float
) -> np.ndarray:
    """P layer: ``P_f = L_f - L_(f-1) + persistence * P_(f-1)``.

    Parameters
    ----------
    lum, prev_lum
        Luminance of this and the previous frame, ``(B, H, W)``.
    prev_p
        The P layer of the previous frame (the persistence term), ``(B, H, W)``.
    persistence
        Weight of the previous P layer, in ``[0, 1)``; 0 is a plain frame difference.
    """
    p = lum - prev_lum
    if persistence:
        p = p + persistence * prev_p
    return p


def excitation_layer(p: np.ndarray) -> np.ndarray:
    """E layer: the excitation is the P layer itself, ``E_f = P_f``."""
    return p


def inhibition_layer(prev_p: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """I layer: the delayed P layer spread to the 8 neighbours, ``I_f = P_(f-1) * w_I``.

    With the default kernel ``[[1/8, 1/4, 1/8], [1/4, 0, 1/4], [1/8, 1/4, 1/8]]``
    (weights sum to 1.5; the centre does not inhibit itself).
    """
    return conv3x3(prev_p, kernel)


def summation_layer(e: np.ndarray, i: np.ndarray, w_i: float) -> np.ndarray:
    """S layer: ``S_f = E_f - W_I * I_f`` (signed, so both edge polarities count)."""
    return e - w_i * i


def grouping_layer(
    s: np.ndarray, c_w: float, delta_c: float, c_de: float, t_de: float
) -> tuple[np.ndarray, np.ndarray]:
    """G layer: enhance clustered excitation, drop isolated cells.

    ``Ce`` is the 3x3 mean of ``S``; ``omega = delta_c + max|Ce| / C_w`` (one
    value per image); ``G = S * Ce / omega``; cells with ``G * C_de < T_de`` are
    set to 0, the others keep ``G``.

    Returns
    -------
    g
        The thresholded G layer, ``(B, H, W)``.
    omega
        ``(B,)``.
    """
    ce = conv3x3(s, np.full((3, 3), 1 / 9))
    omega = delta_c + np.abs(ce).max(axis=(1, 2)) / c_w
    g = s * ce / omega[:, None, None]
    return np.where(g * c_de >= t_de, g, 0.0), omega


def lgmd_potential(g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LGMD cell: ``K = sum |G|`` and ``kappa = 1 / (1 + exp(-K / n_cell))``.

    ``n_cell`` is the number of pixels per image. Returns ``(K, kappa)``, each ``(B,)``;
    ``kappa`` lies in ``[0.5, 1)``.
    """
    n_cell = g.shape[1] * g.shape[2]
    k = np.abs(g).sum(axis=(1, 2))
    kappa = 1.0 / (1.0 + np.exp(-k / n_cell))
    return k, np.minimum(kappa, _KAPPA_MAX)


def ffi_value(prev_p: np.ndarray) -> np.ndarray:
    """Feed-forward inhibition: ``F_f = sum |P_(f-1)| / n_cell`` per image, ``(B,)``."""
    return np.abs(prev_p).mean(axis=(1, 2))


class OracleLgmdModel:
    """Yue & Rind (2006) LGMD: kappa, spikes, FFI and n_sp-of-n_ts collision alarms.

    Columns: ``membrane_potential`` is kappa, ``threshold`` is T_s, ``spike`` is
    ``kappa >= T_s`` while FFI is off, ``ffi`` is 1 when FFI suppresses spikes,
    ``alarm`` is 1 when at least ``n_sp`` of the last ``n_ts`` frames spiked.
    """

    name = "lgmd"
    columns = ("membrane_potential", "threshold", "spike", "ffi", "alarm")
    debug_columns = ("K", "ffi_value", "omega", "kept_cells", "raw_spike")

    def __init__(self, params: LgmdParams | None = None, batch: int = 1):
        if params is not None and not isinstance(params, LgmdParams):
            raise TypeError(f"lgmd needs LgmdParams, got {type(params).__name__}")
        self.params = params or LgmdParams()
        self.batch = batch
        self._kernel = np.asarray(self.params.inhibition_kernel, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        self._prev_lum: np.ndarray | None = None
        self._prev_p: np.ndarray | None = None
        self.window = SpikeWindow(self.params.n_ts - 1, self.params.n_sp, self.batch)

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        """One frame per stream, ``(B, H, W)`` gray 0-255, to the record of each stream."""
        P = self.params
        lum = np.asarray(frames, dtype=np.float64)
        if P.luminance_scale == "unit":
            lum = lum / 255.0
        if self._prev_lum is None or self._prev_p is None:
            # No previous frame: delayed = current, so every temporal difference starts at 0.
            prev_lum, prev_p = lum, np.zeros_like(lum)
        else:
            prev_lum, prev_p = self._prev_lum, self._prev_p
        p = photoreceptor_layer(lum, prev_lum, prev_p, P.persistence)
        e = excitation_layer(p)
        i = inhibition_layer(prev_p, self._kernel)
        s = summation_layer(e, i, P.W_I)
        g, omega = grouping_layer(s, P.C_w, P.delta_c, P.C_de, P.T_de)
        k, kappa = lgmd_potential(g)
        f = ffi_value(prev_p)
        ffi = f >= P.T_FFI
        raw_spike = kappa >= P.T_s
        spike = raw_spike & ~ffi
        alarm = self.window.step(spike)
        self._prev_lum, self._prev_p = lum, p
        return {
            "membrane_potential": kappa,
            "threshold": np.full(kappa.shape, P.T_s),
            "spike": spike.astype(np.int64),
            "ffi": ffi.astype(np.int64),
            "alarm": alarm.astype(np.int64),
            "K": k,
            "ffi_value": f,
            "omega": omega,
            "kept_cells": np.count_nonzero(g, axis=(1, 2)).astype(np.int64),
            "raw_spike": raw_spike.astype(np.int64),
        }
