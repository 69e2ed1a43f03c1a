"""Single equations of the retina, lamina and medulla in the form the paper prints them.

The stepper (:class:`afvnn_cli.core.network.AFVNN`) fuses or rearranges these
(Eq. (1) and (2) by linearity in ``CartridgeChange``, Eq. (5) and (12) through
block features); the tests check its pieces against the equations here.
"""

from __future__ import annotations

import numpy as np

from afvnn_cli.core.lamina import NeighbourMean
from afvnn_cli.core.medulla import block_features, correlate_features, feature_weights
from afvnn_cli.core.retina import luminance_gain


def luminance(frames: np.ndarray, scale: str) -> np.ndarray:
    """Gray levels as luminance: ``g / 255`` for ``scale="unit"``, ``g`` for ``"8bit"``."""
    return np.asarray(frames, dtype=np.float64) * luminance_gain(scale)


def photoreceptors(L: np.ndarray, L_prev: np.ndarray) -> np.ndarray:
    """Eq. (1): ``p_ij(t) = (L_ij(t) + f(L_ij)) / 2``, the mean of this and the last frame."""
    return (L + L_prev) / 2


def cartridges(p: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Eq. (2): ``X[6i+k, 6j+l] = sum_{u,v=0..2} w[u, v] * p[8i+k+u, 8j+l+v]``, ``0 <= k, l < 6``.

    Each 8x8 photoreceptor block feeds a 6x6 patch of cartridges; ``p`` is
    ``(..., M, N)`` with ``M, N`` multiples of 8.
    """
    *lead, M, N = p.shape
    blocks = np.asarray(p, dtype=np.float64).reshape(*lead, M // 8, 8, N // 8, 8)
    X = np.zeros((*lead, M // 8, 6, N // 8, 6))
    for u in range(3):
        for v in range(3):
            X += w[u][v] * blocks[..., u:u + 6, :, v:v + 6]
    return X.reshape(*lead, 6 * (M // 8), 6 * (N // 8))


def neighbour_mean(E: np.ndarray, border: str) -> np.ndarray:
    """The mean of the 8 neighbours of every cartridge, as used by Eq. (3), via the core's filter.

    ``border`` says what lies outside the grid: ``"replicate"`` repeats the edge,
    ``"zero"`` puts zeros (still dividing by 8), ``"mean-existing"`` averages only
    the neighbours that exist.
    """
    nm = NeighbourMean(E.shape, border)
    pad = nm.padded()
    pad[..., 1:-1, 1:-1] = E
    return nm(pad).copy()


def excitatory_flow(E: np.ndarray, E_prev: np.ndarray, border: str) -> np.ndarray:
    """Eq. (3): ``Y_rs = E_rs - (1/8) sum_{neighbours} f(E)``, delayed lateral inhibition."""
    return E - neighbour_mean(E_prev, border)


def _correlate(x: np.ndarray, x_prev: np.ndarray,
               signs: tuple[float, float, float]) -> np.ndarray:
    weights = feature_weights(signs, x.dtype)
    return correlate_features(block_features(x, weights=weights),
                              block_features(x_prev, weights=weights))


def _grid(values: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    *lead, R, S = shape
    return values.reshape(*lead, R // 3, S // 3)


def correlation(x: np.ndarray, x_prev: np.ndarray, sign: int) -> np.ndarray:
    """Eq. (5): ``m_pq = sum_k [c(t) f(x_k) - x_k(t) f(c)]`` over the 8 neighbours k.

    Through the core's block features: with ``S`` the 3x3 block sum and ``c`` its
    centre the sum equals ``c(t) S(t-1) - S(t) c(t-1)``. ``sign = -1`` reverses
    the correlator. Shape ``(..., 2m, 2n)``.
    """
    return _grid(_correlate(x, x_prev, (sign, 1.0, 1.0))[..., 0, :], x.shape)


def direction_potentials(x: np.ndarray, x_prev: np.ndarray,
                         sign: int) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (11), (12): horizontal and vertical potentials ``(m2h, m2v)`` of each m2 cell.

    ``m1_k - m1bar_k = x_0 f(x_k) - x_k f(x_0)`` projected on ``(cos, sin) theta_k``;
    ``sign = -1`` flips the printed sum so the vector points the way the object
    moves, with v positive upward.
    """
    m = _correlate(x, x_prev, (1.0, sign, sign))
    return _grid(m[..., 1, :], x.shape), _grid(m[..., 2, :], x.shape)
