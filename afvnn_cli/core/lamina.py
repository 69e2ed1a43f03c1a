"""Lamina: cartridges (Eq. 2), excitatory flow (Eq. 3) and LMC shunting (Eq. 4)."""

from __future__ import annotations

import numpy as np


def cartridges(p: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Eq. (2): each 8x8 photoreceptor block feeds a 6x6 patch of cartridges.

    ``X[6i+k, 6j+l] = sum_{u,v=0..2} w[u, v] * p[8i+k+u, 8j+l+v]`` for ``0 <= k, l < 6``:
    a "valid" 3x3 filter inside each block, so blocks never mix.

    Parameters
    ----------
    p
        Photoreceptor signals, shape ``(..., M, N)`` with ``M, N`` multiples of 8.
    w
        The 3x3 weights ``w_uv``.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 6M/8, 6N/8)``.
    """
    *lead, M, N = p.shape
    m, n = M // 8, N // 8
    blocks = p.reshape(*lead, m, 8, n, 8)
    X = np.zeros((*lead, m, 6, n, 6), dtype=p.dtype)
    for u in range(3):
        for v in range(3):
            if w[u, v] != 0.0:
                X += w[u, v] * blocks[..., :, u:u + 6, :, v:v + 6]
    return X.reshape(*lead, 6 * m, 6 * n)


def neighbour_mean(E: np.ndarray, border: str) -> np.ndarray:
    """The mean of the 8 neighbours of every cartridge, as used by Eq. (3).

    ``border`` says what lies outside the grid: ``"replicate"`` repeats the edge,
    ``"zero"`` puts zeros (still dividing by 8), ``"mean-existing"`` averages only
    the neighbours that exist.
    """
    pad = [(0, 0)] * (E.ndim - 2) + [(1, 1), (1, 1)]
    padded = np.pad(E, pad, mode="edge" if border == "replicate" else "constant")
    R, S = E.shape[-2:]
    total = -E.copy()
    for du in range(3):
        for dv in range(3):
            total += padded[..., du:du + R, dv:dv + S]
    if border != "mean-existing":
        return total / 8.0
    count = np.full((R, S), 8.0)
    count[0, :] -= 3
    count[-1, :] -= 3
    count[:, 0] -= 3
    count[:, -1] -= 3
    count[0, 0] = count[0, -1] = count[-1, 0] = count[-1, -1] = 3
    return total / count


def excitatory_flow(E: np.ndarray, E_prev: np.ndarray, border: str) -> np.ndarray:
    """Eq. (3): ``Y_rs = E_rs - (1/8) sum_{neighbours} f(E)``, delayed lateral inhibition."""
    return E - neighbour_mean(E_prev, border)
