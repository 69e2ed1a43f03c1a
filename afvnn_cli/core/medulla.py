"""Medulla: synthetic Reichardt correlators (Eq. 5, 6) and direction potentials (Eq. 11, 12).

Every quantity of Eq. (5) and (12) is bilinear in an LMC block now and the same
block one frame earlier, and only needs four linear features of each 3x3 block:
its centre ``c``, its sum ``S`` and the two axis projections ``h``, ``v`` of its
neighbours (Fig. 3). :func:`block_features` computes them with one matrix
product; the stepper keeps last frame's features instead of last frame's LMCs.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

_D = np.sqrt(0.5)  # cos(pi/4) = sin(pi/4)

#: Rows of :func:`block_features`: centre, sum, horizontal and vertical projection.
CENTRE, SUM, H, V = range(4)

# Weights of each feature over a 3x3 block, row-major (u, v); rows grow downward.
# Neighbour angles: up-left 3pi/4, up pi/2, up-right pi/4, right 0,
# down-right -pi/4, down -pi/2, down-left -3pi/4, left pi.
_FEATURES = np.array([
    [0, 0, 0, 0, 1, 0, 0, 0, 0],
    [1, 1, 1, 1, 1, 1, 1, 1, 1],
    [-_D, 0, _D, -1, 0, 1, -_D, 0, _D],
    [_D, 1, _D, 0, 0, 0, -_D, -1, -_D],
])


def feature_weights(signs: tuple[float, float, float] = (1.0, 1.0, 1.0),
                    dtype: npt.DTypeLike = np.float64) -> np.ndarray:
    """The ``(4, 9)`` weights of :func:`block_features`, rows ``S, h, v`` times ``signs``.

    :func:`correlate_features` is linear in each of those rows, so a sign folded
    into the weights reverses the correlator (Eq. 5) or the direction (Eq. 12)
    at no cost per frame.
    """
    w = _FEATURES.copy()
    w[SUM:] *= np.asarray(signs, dtype=np.float64)[:, None]
    return w.astype(dtype)


def block_features(x: np.ndarray, out: np.ndarray | None = None,
                   weights: np.ndarray | None = None) -> np.ndarray:
    """``(c, S, h, v)`` of every 3x3 LMC block: the ingredients of Eq. (5) and (12).

    ``h = sum_k x_k cos(theta_k)`` and ``v = sum_k x_k sin(theta_k)`` over the 8
    neighbours k of the block's centre (Fig. 3).

    Parameters
    ----------
    x
        LMC potentials, shape ``(..., 6m, 6n)``.
    out
        Optional ``(..., 4, 2m * 2n)`` array of ``x``'s dtype to write into.
    weights
        :func:`feature_weights` of ``x``'s dtype (default: unsigned).

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 4, 2m * 2n)``: rows :data:`CENTRE`, :data:`SUM`, :data:`H`,
        :data:`V`; cells row-major over the ``2m x 2n`` medulla grid.
    """
    *lead, R, S = x.shape
    # (..., p, u, q, v) -> (..., u, v, p, q): the 9 block positions as rows.
    blocks = x.reshape(*lead, R // 3, 3, S // 3, 3)
    nd = len(lead)
    rows = np.ascontiguousarray(blocks.transpose(*range(nd), nd + 1, nd + 3, nd, nd + 2))
    if weights is None:
        weights = feature_weights(dtype=x.dtype)
    return np.matmul(weights, rows.reshape(*lead, 9, -1), out=out)


def correlate_features(F: np.ndarray, F_prev: np.ndarray, out: np.ndarray | None = None,
                       work: np.ndarray | None = None) -> np.ndarray:
    """Eq. (5) and (12) from block features of this and the last frame.

    ``c(t) G(t-1) - G(t) c(t-1)`` for ``G = S, h, v``: the correlator sum of Eq. (5)
    ``m = sum_k [c(t) f(x_k) - x_k(t) f(c)]`` (the centre's own terms cancel) and
    the projections ``m2h``, ``m2v`` of Eq. (12), each with the sign that
    :func:`feature_weights` gave its row of the features (-1 reverses the printed
    correlator or direction). ``work``, of ``out``'s shape, spares a temporary.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 3, cells)``: ``m``, ``m2h``, ``m2v``.
    """
    c, c_prev = F[..., CENTRE:CENTRE + 1, :], F_prev[..., CENTRE:CENTRE + 1, :]
    out = np.multiply(c, F_prev[..., SUM:, :], out=out)
    out -= np.multiply(F[..., SUM:, :], c_prev, out=work)
    return out


def medulla_output(m: np.ndarray, sigmoid: str, out: np.ndarray | None = None) -> np.ndarray:
    """Eq. (6): ``M_pq = 1 / (1 + exp(-m_pq)) - 0.5`` (or ``exp(1 - m)`` as printed).

    Computed as the identical ``tanh(m / 2) / 2`` (``tanh((m - 1) / 2) / 2``): three
    passes instead of seven, and finite for any ``m`` with no clipping.
    """
    z = np.multiply(m, 0.5, out=out)
    if sigmoid != "exp(-m)":
        z -= 0.5
    np.tanh(z, out=z)
    z *= 0.5
    return z
