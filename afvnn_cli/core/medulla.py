"""Medulla: synthetic Reichardt correlators (Eq. 5, 6) and direction potentials (Eq. 11, 12)."""

from __future__ import annotations

import numpy as np

_D = np.sqrt(0.5)  # cos(pi/4) = sin(pi/4)


def _blocks(x: np.ndarray) -> np.ndarray:
    """View LMCs ``(..., 6m, 6n)`` as 3x3 blocks ``(..., 2m, 3, 2n, 3)``."""
    *lead, R, S = x.shape
    return x.reshape(*lead, R // 3, 3, S // 3, 3)


def correlation(x: np.ndarray, x_prev: np.ndarray, sign: int) -> np.ndarray:
    """Eq. (5): ``m_pq = sum_k [c(t) f(x_k) - x_k(t) f(c)]`` over the 8 neighbours k.

    With ``S`` the 3x3 block sum and ``c`` its centre the sum equals
    ``c(t) S(t-1) - S(t) c(t-1)`` (the centre's own terms cancel). ``sign = -1``
    reverses the correlator.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., 2m, 2n)``.
    """
    b, b_prev = _blocks(x), _blocks(x_prev)
    c, c_prev = b[..., :, 1, :, 1], b_prev[..., :, 1, :, 1]
    S, S_prev = b.sum(axis=(-3, -1)), b_prev.sum(axis=(-3, -1))
    m = c * S_prev - S * c_prev
    return m if sign == 1 else -m


def medulla_output(m: np.ndarray, sigmoid: str) -> np.ndarray:
    """Eq. (6): ``M_pq = 1 / (1 + exp(-m_pq)) - 0.5`` (or ``exp(1 - m)`` as printed)."""
    z = -m if sigmoid == "exp(-m)" else 1.0 - m
    return 1.0 / (1.0 + np.exp(np.clip(z, -700.0, 700.0))) - 0.5


def _axis_filters(b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``sum_k x_k cos(theta_k)`` and ``sum_k x_k sin(theta_k)`` over each block (Fig. 3).

    Neighbour angles: up-left 3pi/4, up pi/2, up-right pi/4, right 0,
    down-right -pi/4, down -pi/2, down-left -3pi/4, left pi (rows grow downward).
    """
    ul, u, ur = b[..., :, 0, :, 0], b[..., :, 0, :, 1], b[..., :, 0, :, 2]
    l, r = b[..., :, 1, :, 0], b[..., :, 1, :, 2]
    dl, d, dr = b[..., :, 2, :, 0], b[..., :, 2, :, 1], b[..., :, 2, :, 2]
    h = _D * (ur + dr - ul - dl) + r - l
    v = _D * (ul + ur - dl - dr) + u - d
    return h, v


def direction_potentials(
    x: np.ndarray, x_prev: np.ndarray, sign: int
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (11), (12): horizontal and vertical potentials ``(m2h, m2v)`` of each m2 cell.

    ``m1_k - m1bar_k = x_0 f(x_k) - x_k f(x_0)`` projected on ``(cos, sin) theta_k``.
    The printed sum is large when activity moved *from* k *to* the centre, i.e. in
    direction ``theta_k + pi``; ``sign = -1`` flips it so that the vector points the
    way the object moves, with v positive upward.
    """
    b, b_prev = _blocks(x), _blocks(x_prev)
    c, c_prev = b[..., :, 1, :, 1], b_prev[..., :, 1, :, 1]
    h, v = _axis_filters(b)
    h_prev, v_prev = _axis_filters(b_prev)
    m2h = c * h_prev - h * c_prev
    m2v = c * v_prev - v * c_prev
    if sign == -1:
        return -m2h, -m2v
    return m2h, m2v
