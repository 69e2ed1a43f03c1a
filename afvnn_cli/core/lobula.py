"""Lobula (LPTC): Eq. (7)."""

from __future__ import annotations

import numpy as np


def lobula_input(M: np.ndarray, total_prev: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The drive of Eq. (7): ``sum_pq M_pq - f(sum_pq M_pq)``.

    Returns
    -------
    (drive, total)
        The frame-to-frame change of the summed medulla output, and the sum itself
        (the next frame's ``f(sum M)``), both float64 whatever ``M``'s precision.
    """
    total = M.sum(axis=(-2, -1), dtype=np.float64)
    return total - total_prev, total
