"""Object motion direction: block potentials (Eq. 13, 14) over two tilings."""

from __future__ import annotations

import functools

import numpy as np

from afvnn_cli.core.shunting import shunting_step


@functools.lru_cache(maxsize=8)
def _tilings(n: int) -> tuple[np.ndarray, np.ndarray]:
    """0/1 matrices summing ``n`` cells in runs of 8: the plain and the offset-by-4 tiling."""
    plain = np.kron(np.eye(n // 8), np.ones(8))
    offset = np.zeros(((n - 8) // 8, n))
    for i in range(offset.shape[0]):
        offset[i, 4 + 8 * i:12 + 8 * i] = 1.0
    return plain, offset


def block_sums(grid: np.ndarray) -> np.ndarray:
    """Sum ``(..., 2m, 2n)`` m2 potentials over 8x8 blocks in two tilings.

    The plain tiling gives ``mn/16`` blocks; the tiling offset by 4 cells, leaving
    out the 4 outer rows and columns, gives ``(m-4)(n-4)/16`` (Missler & Kamangar).
    Each tiling is a product with 0/1 matrices, rows then columns.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., mn/16 + (m-4)(n-4)/16)``; plain blocks first, row-major.
    """
    *lead, R, S = grid.shape
    (rp, ro), (cp, co) = _tilings(R), _tilings(S)
    plain = rp @ grid @ cp.T
    offset = ro @ grid @ co.T
    return np.concatenate([plain.reshape(*lead, -1), offset.reshape(*lead, -1)], axis=-1)


class DirectionBlocks:
    """Eq. (13), (14): one shunting neuron pair ``(X_lobh, X_lobv)`` per block.

    ``mode="difference"`` drives them by the change of the block sums, as printed;
    ``mode="level"`` by the block sums themselves.
    """

    def __init__(self, A: float, B: float, dt: float, form: str, mode: str):
        self.A, self.B, self.dt, self.form, self.mode = A, B, dt, form, mode
        self._prev: np.ndarray | None = None
        self._X: np.ndarray | None = None

    def step(self, m2: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns ``(X_lobh, X_lobv, winner)`` of the block with the largest ``|Xh| + |Xv|``.

        Parameters
        ----------
        m2
            ``(m2h, m2v)`` of Eq. (12), shape ``(B, 2, 2m, 2n)``.

        Returns
        -------
        tuple
            Shapes ``(B,)``; ``winner`` indexes :func:`block_sums`' blocks.
        """
        hv = block_sums(m2)  # (B, 2, blocks): m_lobh, m_lobv
        if self._prev is None or self._X is None:
            self._prev = hv
            self._X = np.zeros_like(hv)
        u = hv - self._prev if self.mode == "difference" else hv
        self._prev = hv
        X = self._X = shunting_step(self._X, u, self.A, self.B, self.dt, self.form)
        size = np.abs(X[:, 0])
        size += np.abs(X[:, 1])
        winner = np.argmax(size, axis=-1)
        picked = X[np.arange(X.shape[0]), :, winner]  # (B, 2)
        return picked[:, 0], picked[:, 1], winner
