"""The model interface shared by AFVNN and any other collision model."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class Model(Protocol):
    """A stateful per-frame collision model with no I/O.

    Attributes
    ----------
    name
        Short name, e.g. ``"afvnn"``.
    columns
        The per-frame CSV columns it produces, after ``frame,time_s``.
    debug_columns
        Extra per-frame values for MCAP and debugging, not in the CSV.
    params
        Its parameter table (a dataclass with ``to_dict()``).
    """

    name: str
    columns: tuple[str, ...]
    debug_columns: tuple[str, ...]
    params: Any

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        """Feed frames ``(B, H, W)``; returns each column as an array of shape ``(B,)``."""
        ...

    def reset(self) -> None:
        """Forget all history."""
        ...
