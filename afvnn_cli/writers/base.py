"""The sink interface every writer implements, and what it is told about a run."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from afvnn_cli.models.base import PlotStyle


@dataclass
class RunInfo:
    """Facts about one run, known before the first frame.

    ``columns`` are the CSV columns (``frame``, ``time_s`` then the model's);
    ``debug_columns`` the extra per-record values some writers keep; ``style``
    how the plot draws the model.
    """

    source: str
    fps: float | None
    width: int
    height: int
    frame_count: int | None
    model: str
    params: dict[str, Any]
    columns: tuple[str, ...]
    debug_columns: tuple[str, ...] = ()
    version: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    style: PlotStyle = field(default_factory=PlotStyle)


class Sink(Protocol):
    """A writer fed one record per frame.

    ``open`` is called once before the first record, ``close`` once after the last
    (``partial=True`` when the run was interrupted or the video was damaged), and
    ``abort`` instead of ``close`` when nothing valid can be written.

    Optional attributes, read with ``getattr``: ``wants_source`` (true: ``frame`` is
    the input at its own size and colour, not the model's gray frame) and
    ``reads_model`` (true: ``write`` reads the model's state, so each record must
    come before the model steps the next frame).
    """

    def open(self, info: RunInfo) -> None: ...

    def write(self, record: dict[str, Any], frame: Any = None) -> None: ...

    def close(self, partial: bool = False) -> None: ...

    def abort(self) -> None: ...
