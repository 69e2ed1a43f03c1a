"""The model interface shared by AFVNN and any other collision model."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import numpy as np


@dataclass(frozen=True)
class PlotStyle:
    """How the PNG plot draws a model's signal panel.

    ``potential`` and ``threshold`` name the model's columns drawn as the
    potential curve and its threshold; the labels are their legend entries.
    """

    alarm_color: str = "#e69f00"  # Okabe-Ito orange: apart from the truth's blue
    potential_label: str = "membrane potential"
    threshold_label: str = "threshold"
    potential: str = "membrane_potential"
    threshold: str = "threshold"


class Model(Protocol):
    """A stateful per-frame collision model with no I/O.

    Attributes
    ----------
    name
        Short name, e.g. ``"afvnn"``: the ``--model`` value and the prefix of its
        ``--set`` keys (``--set lgmd.T_s=0.8``).
    table
        The class of its parameter table (a :class:`~afvnn_cli.params.ParamTable`).
    style
        How the plot draws it.
    columns
        The per-frame CSV columns it produces, after ``frame,time_s``; ``alarm``
        among them gives the collision regions.
    debug_columns
        Extra per-frame values for MCAP and debugging, not in the CSV.
    params
        Its parameter table, an instance of ``table``.
    frame_size
        ``(width, height)`` of the gray frames it is fed.
    """

    name: ClassVar[str]
    table: ClassVar[type[Any]]
    style: ClassVar[PlotStyle]
    columns: tuple[str, ...]
    debug_columns: tuple[str, ...]
    params: Any

    def __init__(self, params: Any = None, batch: int = 1) -> None: ...

    @property
    def frame_size(self) -> tuple[int, int]: ...

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        """Feed frames ``(B, H, W)``; returns each column as an array of shape ``(B,)``."""
        ...

    def reset(self) -> None:
        """Forget all history."""
        ...


def tell_frame_rate(model: Any, fps: float | None) -> None:
    """Give ``model`` its source's frame rate before the first frame, if it uses one.

    Optional in the protocol: a model whose windows run in seconds (AFVNN's
    ``set_frame_rate``) needs it; one that counts frames has no such method.
    """
    set_frame_rate = getattr(model, "set_frame_rate", None)
    if set_frame_rate is not None:
        set_frame_rate(fps)


def check_frames(frames: Any, size: tuple[int, int] | None, batch: int,
                 model: str) -> np.ndarray:
    """``frames`` as given, if it is the ``(batch, height, width)`` stack a model's step reads.

    A model's arithmetic would otherwise fail deep inside (a matmul shape error)
    or, worse, broadcast a wrong shape silently. ``size`` is ``(width, height)``;
    ``None`` accepts any size (a model whose arithmetic does not depend on it).

    Raises
    ------
    ValueError
        Not a real-valued NumPy array of shape ``(batch, height, width)``.
    """
    want = (f"({batch}, {size[1]}, {size[0]})" if size is not None
            else f"({batch}, height, width)")
    if not isinstance(frames, np.ndarray):
        raise ValueError(f"{model}.step needs a NumPy array of shape {want} (streams, height, "
                         f"width) of gray levels, got {type(frames).__name__}")
    if frames.dtype.kind not in "uif":
        raise ValueError(f"{model}.step needs gray levels as integers or floats, got dtype "
                         f"{frames.dtype}")
    shape = tuple(frames.shape)
    if size is None:
        ok = len(shape) == 3 and shape[0] == batch
    else:
        ok = shape == (batch, size[1], size[0])
    if not ok:
        if len(shape) == 2 and (size is None or shape == (size[1], size[0])):
            hint = " (one gray frame: pass frame[None])"
        else:
            hint = (" (frames must be gray and at the model's size: see afvnn_cli.video.gray, "
                    "resize)")
        raise ValueError(f"{model}.step needs frames of shape {want}, got {shape}{hint}")
    return frames
