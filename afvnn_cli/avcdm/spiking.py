"""Spiking with an adaptive threshold: Eq. (6'), (8), (9), (10)."""

from __future__ import annotations

import numpy as np


def history_weights(l: int, lam: float) -> np.ndarray:
    """Eq. (6'): ``w_i = (1 - lam i) / sum_j (1 - lam j)``, ``i = 1..l``, newest first.

    Normalised, positive and decaying when ``lam * l < 1``.
    """
    raw = 1.0 - lam * np.arange(1, l + 1, dtype=np.float64)
    return raw / raw.sum()


def relative_change(y: np.ndarray, y_bar: np.ndarray, eps: float) -> np.ndarray:
    """Eq. (8): ``Yhat = (Y_lob - Ybar) / (Y_lob + Ybar)``, the denominator kept >= eps."""
    den = y + y_bar
    den = np.where(np.abs(den) < eps, np.where(den < 0, -eps, eps), den)
    return (y - y_bar) / den


def threshold(y: np.ndarray, y_hat: np.ndarray, tau: float) -> np.ndarray:
    """Eq. (9): the adaptive threshold sigma_th.

    ``0`` if ``Y <= 0``; ``Y + tau`` if ``Yhat <= 0``; ``|Yhat| + tau`` if
    ``Yhat > tau``; ``tau`` otherwise.
    """
    return np.where(
        y <= 0,
        0.0,
        np.where(y_hat <= 0, y + tau, np.where(y_hat > tau, np.abs(y_hat) + tau, tau)),
    )


def spikes(y: np.ndarray, sigma: np.ndarray, spike_at_zero: bool) -> np.ndarray:
    """Eq. (10): ``S = 1`` where ``Y_lob >= sigma_th``.

    Read literally, ``Y_lob = 0`` meets ``sigma_th = 0`` and spikes on every
    resting frame; unless ``spike_at_zero`` only a positive potential can spike.
    """
    s = y >= sigma
    if not spike_at_zero:
        s &= y > 0
    return s


class AdaptiveThreshold:
    """Eq. (6')-(10) over a stream: keeps the last ``l`` membrane potentials.

    Before the first frame the history is the resting potential 0.
    """

    def __init__(self, l: int, lam: float, tau: float, eps: float, spike_at_zero: bool,
                 batch: int = 1):
        self.w = history_weights(l, lam)
        self.tau, self.eps, self.spike_at_zero = tau, eps, spike_at_zero
        self.history = np.zeros((l, batch))  # row 0 = Y_lob(k-1)

    def step(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Returns ``(sigma_th, spike, Yhat, Ybar)`` for the potential ``y`` at step k."""
        y_bar = self.w @ self.history
        y_hat = relative_change(y, y_bar, self.eps)
        sigma = threshold(y, y_hat, self.tau)
        s = spikes(y, sigma, self.spike_at_zero)
        # Shift in place (NumPy copies overlapping slices safely): row 0 becomes Y_lob(k).
        self.history[1:] = self.history[:-1]
        self.history[0] = y
        return sigma, s, y_hat, y_bar
