"""Object motion direction: block potentials (Eq. 13, 14) over two tilings."""

from __future__ import annotations

import functools

import numpy as np

from afvnn_cli.core.shunting import shunting_step


def _runs(n: int, side: int, first: int = 0, end: int | None = None) -> np.ndarray:
    """0/1 matrix summing ``n`` cells in runs of ``side``, one every 8 cells from ``first``,
    each ending by ``end`` (default ``n``)."""
    starts = range(first, (n if end is None else end) - side + 1, 8)
    out = np.zeros((len(starts), n))
    for i, start in enumerate(starts):
        out[i, start:start + side] = 1.0
    return out


@functools.lru_cache(maxsize=8)
def _tilings(n: int) -> tuple[np.ndarray, np.ndarray]:
    """0/1 matrices summing ``n`` cells in runs of 8: the plain and the offset-by-4 tiling."""
    return _runs(n, 8), _runs(n, 8, first=4, end=n - 4)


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


#: Side, in medulla cells, of the block cue's coarse blocks (ttc_coarse_blocks), one every 8.
COARSE_SIDE = 16


@functools.lru_cache(maxsize=8)
def _windows(n: int) -> np.ndarray:
    """0/1 matrix summing ``n`` cells in runs of ``COARSE_SIDE``, one every 8 cells."""
    return _runs(n, COARSE_SIDE)


def coarse_block_sums(grid: np.ndarray) -> np.ndarray:
    """Sum ``(..., R, S)`` cells over 16x16 blocks, one every 8 cells each way (ours).

    Not in the paper: the coarse blocks of the block cue (``ttc_coarse_blocks``),
    ``((R - 8) / 8) * ((S - 8) / 8)`` of them, row-major (9 on a 32x32 medulla).

    Examples
    --------
    >>> grid = np.arange(32 * 32, dtype=float).reshape(32, 32)
    >>> sums = coarse_block_sums(grid)
    >>> sums.shape, bool(sums[4] == grid[8:24, 8:24].sum())  # the central block
    ((9,), True)
    """
    *lead, R, S = grid.shape
    return (_windows(R) @ grid @ _windows(S).T).reshape(*lead, -1)


def coarse_block_count(R: int, S: int) -> int:
    """How many blocks :func:`coarse_block_sums` gives on an ``R x S`` medulla."""
    return len(_windows(R)) * len(_windows(S))


@functools.lru_cache(maxsize=8)
def block_centres(R: int, S: int) -> np.ndarray:
    """Centres ``(row, col)`` in medulla cells of :func:`block_sums`' blocks, in its order."""
    plain = [((i + 0.5) * 8, (j + 0.5) * 8) for i in range(R // 8) for j in range(S // 8)]
    offset = [(4 + (i + 0.5) * 8, 4 + (j + 0.5) * 8)
              for i in range((R - 8) // 8) for j in range((S - 8) // 8)]
    return np.array(plain + offset)


def activity_centre(X: np.ndarray, centres: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre of activity ``c = sum w_b p_b / sum w_b``, ``w_b = |(X_lobh, X_lobv)|`` (ours).

    Parameters
    ----------
    X
        Block potentials ``(X_lobh, X_lobv)``, shape ``(B, 2, blocks)``.
    centres
        :func:`block_centres`, shape ``(blocks, 2)``.

    Returns
    -------
    c, total
        ``c`` ``(row, col)`` in medulla cells, shape ``(B, 2)`` (the grid's origin where
        no block is active), and ``sum w_b``, shape ``(B,)``.
    """
    w = np.hypot(X[:, 0], X[:, 1])  # (B, blocks)
    total = w.sum(axis=-1)
    safe = np.where(total > 0, total, 1.0)
    return (w @ centres) / safe[:, None], total


def border_margin(X: np.ndarray, centres: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Distance of the centre of activity from the nearest edge, a fraction of the side (ours).

    0 at an edge, 0.5 at the middle of the medulla's ``shape`` ``(R, S)`` grid, and 0
    where no block is active. An object entering the view has its activity at the
    edge it enters by; an approaching object's grows from where its image is.

    Examples
    --------
    >>> X = np.zeros((1, 2, 25)); X[0, 0, 0] = 1.0  # only the top-left block, centre (4, 4)
    >>> border_margin(X, block_centres(32, 32), (32, 32)).tolist()
    [0.125]
    """
    c, total = activity_centre(X, centres)
    size = np.asarray(shape, dtype=np.float64)
    margin = np.minimum(c / size, 1.0 - c / size).min(axis=-1)
    return np.where(total > 0, margin, 0.0)


def medulla_centre(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre of the medulla's activity, ``max(M, 0)``-weighted, from the grid's middle (ours).

    Finer than :func:`activity_centre`, which weighs 25 blocks: a small object's image
    moves a fraction of a block a frame.

    Parameters
    ----------
    M
        Medulla output of Eq. (6), shape ``(B, R, S)``.

    Returns
    -------
    c, total
        ``c`` ``(row, col)`` as fractions of the grid's height and width from its middle,
        in ``[-0.5, 0.5]``, shape ``(B, 2)`` (0 where no cell is active), and
        ``sum max(M, 0)``, shape ``(B,)``.

    Examples
    --------
    >>> M = np.zeros((1, 4, 4)); M[0, 0, 3] = 1.0  # the top-right cell
    >>> medulla_centre(M)[0].tolist()
    [[-0.375, 0.375]]
    """
    w = np.maximum(M, 0.0).astype(np.float64)
    R, S = w.shape[-2:]
    total = w.sum(axis=(-2, -1))
    safe = np.where(total > 0, total, 1.0)
    rows = (np.arange(R) + 0.5) / R - 0.5
    cols = (np.arange(S) + 0.5) / S - 0.5
    c = np.stack([w.sum(axis=-1) @ rows, w.sum(axis=-2) @ cols], axis=-1) / safe[:, None]
    return c, total


def expansion_index(X: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """How much the block directions point away from the centre of activity (ours).

    Not in the paper: an approaching object's image expands, so its blocks'
    ``(X_lobh, X_lobv)`` point outward from the object, whereas a translating
    object's all point one way. With the centre of activity ``c``
    (:func:`activity_centre`) and ``r_b`` the unit vector from ``c`` to the block
    centre ``p_b`` (v upward), the index is ``sum_b (X_b . r_b) / sum_b w_b``, in
    ``[-1, 1]``: positive for expansion, negative for contraction, near 0 for
    translation.

    Parameters
    ----------
    X
        Block potentials ``(X_lobh, X_lobv)``, shape ``(B, 2, blocks)``.
    centres
        :func:`block_centres`, shape ``(blocks, 2)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(B,)``; 0 where no block is active.
    """
    c, total = activity_centre(X, centres)
    safe = np.where(total > 0, total, 1.0)
    dx = centres[None, :, 1] - c[:, None, 1]
    dy = c[:, None, 0] - centres[None, :, 0]  # rows grow downward, v upward
    dist = np.hypot(dx, dy)
    dist[dist == 0] = 1.0
    radial = (X[:, 0] * dx + X[:, 1] * dy) / dist
    return np.where(total > 0, radial.sum(axis=-1) / safe, 0.0)


@functools.lru_cache(maxsize=8)
def _neighbourhoods(R: int, S: int, radius: float, coarse: bool) -> tuple[np.ndarray, ...]:
    """For :func:`local_expansion`: per block of :func:`block_sums` (``coarse``: of
    :func:`coarse_block_sums`), its cells and the cells that can lie within ``radius`` of
    a centre inside it.

    Returns ``(members, rows, cols, near, near_rows, near_cols)``: ``members`` the
    ``(blocks, R * S)`` 0/1 rows of the blocks, ``rows``/``cols`` each cell's position,
    ``near`` ``(blocks, K)`` cell indices padded with ``R * S`` (a cell with no motion,
    placed too far away to count) and their positions.
    """
    if coarse:
        members = np.einsum("ir,js->ijrs", _windows(R), _windows(S)).reshape(-1, R * S)
    else:
        (rp, ro), (cp, co) = _tilings(R), _tilings(S)
        members = np.concatenate([np.einsum("ir,js->ijrs", rp, cp).reshape(-1, R * S),
                                  np.einsum("ir,js->ijrs", ro, co).reshape(-1, R * S)])
    rows, cols = np.divmod(np.arange(R * S, dtype=np.float64), S)
    lists = []
    for block in members.astype(bool):
        r, c = rows[block], cols[block]
        lists.append(np.flatnonzero((rows >= r.min() - radius) & (rows <= r.max() + radius)
                                    & (cols >= c.min() - radius) & (cols <= c.max() + radius)))
    near = np.full((len(lists), max(map(len, lists))), R * S)
    for i, cells in enumerate(lists):
        near[i, :len(cells)] = cells
    far = np.r_[rows, 1e9], np.r_[cols, 1e9]
    return members, rows, cols, near, far[0][near], far[1][near]


def local_expansion(m2: np.ndarray, M: np.ndarray, radius: float,
                    coarse: bool = False) -> np.ndarray:
    """How much the medulla's directions point away from each block's own centre (ours).

    Not in the paper. An approaching object's image expands about itself, so around it
    the direction potentials of Eq. (12) point outward on every side; a texture flowing
    past a moving camera, a translating object or a shaking view point one way in any
    small neighbourhood. For each block of :func:`block_sums`, ``c`` is the centre of
    the medulla output ``M`` inside it and the index is
    ``sum_k (m2_k . r_k) / sum_k |m2_k|`` over the cells ``k`` at most ``radius`` cells
    from ``c`` along either axis, ``r_k`` the unit vector from ``c`` to cell ``k`` (v
    upward): in ``[-1, 1]``, +1 for a pure expansion about ``c``, near 0 for a
    translation.

    Parameters
    ----------
    m2
        ``(m2h, m2v)`` of Eq. (12), shape ``(B, 2, R, S)``.
    M
        Medulla output of Eq. (6), shape ``(B, R, S)``, the weights of the centres.
    radius
        Half-side of the neighbourhood, in medulla cells.
    coarse
        For the blocks of :func:`coarse_block_sums` instead.

    Returns
    -------
    numpy.ndarray
        Shape ``(B, blocks)``; 0 where a block or its neighbourhood is silent.

    Examples
    --------
    >>> rows, cols = np.mgrid[0:32, 0:32] + 0.5  # about the grid's centre, (16, 16)
    >>> m2 = np.stack([cols - 16, 16 - rows])[None]  # pointing away from it (v up)
    >>> M = np.zeros((1, 32, 32)); M[0, 15:17, 15:17] = 1.0
    >>> bool(abs(local_expansion(m2, M, 6)[0, -5] - 1.0) < 1e-12)  # the central offset block
    True
    >>> bool(abs(local_expansion(-m2, M, 6)[0, -5] + 1.0) < 1e-12)  # contraction
    True
    >>> bool(abs(local_expansion(m2, M, 12, coarse=True)[0, 4] - 1.0) < 1e-12)  # coarse centre
    True
    """
    B, R, S = M.shape
    members, rows, cols, near, near_rows, near_cols = _neighbourhoods(R, S, float(radius),
                                                                      coarse)
    weights = M.reshape(B, -1).astype(np.float64)
    mass = weights @ members.T  # (B, blocks)
    safe = np.where(mass > 0, mass, 1.0)
    cy = (weights * rows) @ members.T / safe
    cx = (weights * cols) @ members.T / safe
    h, v = np.concatenate([m2.reshape(B, 2, -1), np.zeros((B, 2, 1))], axis=-1).transpose(1, 0, 2)
    w = np.hypot(h, v)[:, near]  # (B, blocks, K)
    h, v = h[:, near], v[:, near]
    dx = near_cols - cx[..., None]
    dy = cy[..., None] - near_rows  # rows grow downward, v upward
    inside = (np.abs(dx) <= radius) & (np.abs(dy) <= radius)
    dist = np.hypot(dx, dy)
    dist[dist == 0] = 1.0
    radial = (inside * (h * dx + v * dy) / dist).sum(axis=-1)
    size = (inside * w).sum(axis=-1)
    active = (mass > 0) & (size > 0)
    return np.where(active, radial / np.where(active, size, 1.0), 0.0)


class DirectionBlocks:
    """Eq. (13), (14): one shunting neuron pair ``(X_lobh, X_lobv)`` per block.

    ``mode="difference"`` drives them by the change of the block sums, as printed;
    ``mode="level"`` by the block sums themselves.
    """

    def __init__(self, A: float, B: float, dt: float, form: str, mode: str):
        self.A, self.B, self.dt, self.form, self.mode = A, B, dt, form, mode
        self._prev: np.ndarray | None = None
        self._X: np.ndarray | None = None

    @property
    def potentials(self) -> np.ndarray:
        """Every block's ``(X_lobh, X_lobv)`` after the last step, shape ``(B, 2, blocks)``."""
        if self._X is None:
            raise RuntimeError("no block potentials before the first step")
        return self._X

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
