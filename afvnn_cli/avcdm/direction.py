"""Object motion direction: block potentials (Eq. 13, 14) over two tilings."""

from __future__ import annotations

import numpy as np

from afvnn_cli.core.shunting import shunting_step


def block_sums(grid: np.ndarray) -> np.ndarray:
    """Sum ``(..., 2m, 2n)`` m2 potentials over 8x8 blocks in two tilings.

    The plain tiling gives ``mn/16`` blocks; the tiling offset by 4 cells, leaving
    out the 4 outer rows and columns, gives ``(m-4)(n-4)/16`` (Missler & Kamangar).

    Returns
    -------
    numpy.ndarray
        Shape ``(..., mn/16 + (m-4)(n-4)/16)``; plain blocks first, row-major.
    """
    *lead, R, S = grid.shape
    plain = grid.reshape(*lead, R // 8, 8, S // 8, 8).sum(axis=(-3, -1))
    inner = grid[..., 4:R - 4, 4:S - 4]
    offset = inner.reshape(*lead, (R - 8) // 8, 8, (S - 8) // 8, 8).sum(axis=(-3, -1))
    return np.concatenate(
        [plain.reshape(*lead, -1), offset.reshape(*lead, -1)], axis=-1
    )


class DirectionBlocks:
    """Eq. (13), (14): one shunting neuron pair ``(X_lobh, X_lobv)`` per block.

    ``mode="difference"`` drives them by the change of the block sums, as printed;
    ``mode="level"`` by the block sums themselves.
    """

    def __init__(self, A: float, B: float, dt: float, form: str, mode: str):
        self.A, self.B, self.dt, self.form, self.mode = A, B, dt, form, mode
        self._prev: tuple[np.ndarray, np.ndarray] | None = None
        self._X: tuple[np.ndarray, np.ndarray] | None = None

    def step(self, m2h: np.ndarray, m2v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns ``(X_lobh, X_lobv, winner)`` of the block with the largest ``|Xh| + |Xv|``.

        Shapes ``(B,)``; ``winner`` indexes :func:`block_sums`' blocks.
        """
        h, v = block_sums(m2h), block_sums(m2v)
        if self._prev is None:
            self._prev = (h, v)
            self._X = (np.zeros_like(h), np.zeros_like(v))
        if self.mode == "difference":
            uh, uv = h - self._prev[0], v - self._prev[1]
        else:
            uh, uv = h, v
        self._prev = (h, v)
        Xh = shunting_step(self._X[0], uh, self.A, self.B, self.dt, self.form)
        Xv = shunting_step(self._X[1], uv, self.A, self.B, self.dt, self.form)
        self._X = (Xh, Xv)
        winner = np.argmax(np.abs(Xh) + np.abs(Xv), axis=-1)
        take = np.take_along_axis
        return (take(Xh, winner[..., None], -1)[..., 0], take(Xv, winner[..., None], -1)[..., 0],
                winner)
