"""A plot of one run in the style of the paper's Figs. 5-7, written atomically.

The format follows the file's suffix: ``.png`` (the default, also without a
suffix), ``.pdf`` or ``.svg``.

Top panel: membrane potential and threshold against frames, spikes as ticks,
alarmed collision regions shaded (and true regions, when given, in another
colour). Bottom panel: the object direction (X_lobh, X_lobv) and the I_D / I_P
indicators of Eq. (15), (16) as bars along its top. Frames on the x axis, with a
second axis in seconds when the fps is known.

The sink keeps only the per-frame scalars it plots, never the frames.

:class:`MultiPlotWriter` draws several models run over one decode into one PNG:
a signal panel per model (AFVNN's Y_lob and its adaptive threshold, LGMD's κ
and T_s), each with that model's alarm regions, above the direction panel of
the model that has one.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from afvnn_cli.atomic import atomic_write, check_writable
from afvnn_cli.errors import OutputError
from afvnn_cli.regions import regions_from_flags
from afvnn_cli.writers.base import RunInfo

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

Region = tuple[int, int]
# Called at close with (detected regions, frames processed, fps) -> the title's note.
TitleNote = Callable[[list[Region], int, "float | None"], "str | None"]

#: The single-model plot's alarm shading; in a multi-model plot each model's
#: :class:`~afvnn_cli.models.base.PlotStyle` gives its own. Alarm and truth are
#: the Okabe-Ito orange and blue, a pair that colour-blind readers tell apart;
#: the truth is hatched as well, so that where both overlap each stays visible.
ALARM_COLOR = "#e69f00"
TRUTH_COLOR = "#0072b2"
TRUTH_HATCH = "///"
SHADE_ALPHA = 0.25
SPIKE_COLOR = "#009e73"
# Dark grey, dashed: no colour of it can be mistaken for a shading when anti-aliased.
THRESHOLD_COLOR = "#4d4d4d"
#: Plot formats by file suffix; anything else is refused before the run.
FORMATS = {"": "png", ".png": "png", ".pdf": "pdf", ".svg": "svg"}
INDICATOR_COLORS = {"direction_ok": "#9467bd", "spike_ok": "#ff7f0e"}
_KEPT = ("frame", "spike", "direction_h", "direction_v", "direction_ok", "spike_ok", "alarm")


def _finite(values: Sequence[float]) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    return np.where(np.isfinite(a), a, np.nan)  # inf would wreck autoscaling; NaN is a gap


def _shade(ax: Axes, regions: Sequence[Region], color: str, hatch: str | None = None) -> None:
    for a, b in regions:
        ax.axvspan(a - 0.5, b + 0.5, facecolor=color, alpha=SHADE_ALPHA, lw=0, hatch=hatch,
                   edgecolor=color if hatch else None)


def _shade_truth(ax: Axes, regions: Sequence[Region]) -> None:
    _shade(ax, regions, TRUTH_COLOR, TRUTH_HATCH)


def plot_format(path: str | os.PathLike[str]) -> str:
    """The format a plot is saved in, from its suffix (``png``, ``pdf``, ``svg``).

    Raises
    ------
    OutputError
        Another suffix: the file would not be what its name says.
    """
    suffix = os.path.splitext(os.fspath(path))[1].lower()
    if suffix not in FORMATS:
        raise OutputError(f"cannot write a plot as {suffix!r}: {os.fspath(path)} (use .png, "
                          ".pdf or .svg)")
    return FORMATS[suffix]


def _save_png(fig: Figure, path: os.PathLike[str]) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    with atomic_write(path, "wb") as f:
        # No bbox_inches="tight": it would change the pixel size.
        fig.savefig(f, format=plot_format(path), dpi=100)


def _flag_regions(frames: np.ndarray, flags: Sequence[Any]) -> list[Region]:
    return [(int(frames[a]), int(frames[b])) for a, b in regions_from_flags(flags)]


class PlotWriter:
    """Collects the plotted signals per frame and draws the PNG on close.

    Parameters
    ----------
    path
        Target PNG; checked for writability at construction. ``None``: no file,
        only :meth:`figure` (as :func:`run_figure` does).
    true_regions
        Labelled collision regions (inclusive frame pairs) to shade beside the
        detected ones; ``[]`` marks a negative video, ``None`` no labels.
    title_note
        Text for the title (e.g. success figures), or a callable that builds it at
        close from the detected regions, the frame count and the fps, since the
        detection is only known then.
    size
        Image size in pixels, (width, height).
    """

    def __init__(self, path: str | os.PathLike[str] | None,
                 true_regions: list[Region] | None = None,
                 title_note: str | TitleNote | None = None,
                 size: tuple[int, int] = (1200, 700)):
        if path is not None:
            plot_format(path)
        self.path = None if path is None else check_writable(path)
        self.true_regions = true_regions
        self.title_note = title_note
        self.size = size
        self._data: dict[str, list[Any]] = {}

    def open(self, info: RunInfo) -> None:
        self.info = info
        style = info.style
        kept = (*_KEPT, style.potential, style.threshold)
        self._data = {k: [] for k in kept if k in (*info.columns, *info.debug_columns)}

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        for k, values in self._data.items():
            values.append(record[k])

    def close(self, partial: bool = False) -> None:
        if self.path is not None:
            _save_png(self.figure(partial), self.path)

    def abort(self) -> None:
        self._data = {}

    def _note(self, detected: list[Region]) -> str | None:
        if callable(self.title_note):
            return self.title_note(detected, len(self._data.get("frame", [])), self.info.fps)
        return self.title_note

    def figure(self, partial: bool = False) -> Figure:
        """The figure of the frames written so far."""
        # matplotlib is imported only when a plot is drawn: it costs every CLI start ~0.4 s.
        from matplotlib.figure import Figure

        frames = np.asarray(self._data.get("frame", []), dtype=float)
        detected = self.detected()
        fig = Figure(figsize=(self.size[0] / 100, self.size[1] / 100), dpi=100)
        top, bottom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 2]})
        for ax in (top, bottom):
            if self.true_regions:
                _shade_truth(ax, self.true_regions)
            _shade(ax, detected, ALARM_COLOR)
        self._signals_panel(top, frames)
        self._direction_panel(bottom, frames)
        self._axes(top, bottom, frames)
        fig.suptitle(self._title(detected, partial))
        fig.subplots_adjust(left=0.07, right=0.93, top=0.84, bottom=0.09, hspace=0.08)
        return fig

    def _line(self, ax: Axes, frames: np.ndarray, key: str, **style: Any) -> None:
        # A model without this column (e.g. LGMD has no direction) just lacks the curve.
        if key in self._data:
            ax.plot(frames, _finite(self._data[key]), **style)

    def _signals_panel(self, ax: Axes, frames: np.ndarray,
                       alarm_color: str = ALARM_COLOR) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        d, style = self._data, self.info.style
        self._line(ax, frames, style.potential, color="black", lw=1.4,
                   label=style.potential_label)
        self._line(ax, frames, style.threshold, color=THRESHOLD_COLOR, lw=1.0, ls="--",
                   label=style.threshold_label)
        handles, _ = ax.get_legend_handles_labels()
        if "spike" in d:
            spikes = frames[np.asarray(d["spike"], dtype=bool)]
            # Ticks in axes coordinates along the bottom, so they never hide the curves.
            ax.vlines(spikes, 0.0, 0.06, transform=ax.get_xaxis_transform(), color=SPIKE_COLOR,
                      lw=1.2)
            # The legend shows a tick, as drawn, not a line like the potential's.
            handles.append(Line2D([], [], color=SPIKE_COLOR, marker="|", ls="none",
                                  markersize=9, mew=1.5, label="spike"))
        if style.potential in d and len(d[style.potential]):
            # Eq. (9)'s threshold |Yhat| + tau can jump far above the potential (Ybar ~ 0);
            # scale to the potential so that it stays readable and cut the threshold off,
            # marking where it is above the axis so that it does not read as clipped data.
            y = _finite(d[style.potential])
            lo, hi = min(np.nanmin(y), 0.0), max(np.nanmax(y), 0.5)
            top = hi + 0.6 * (hi - lo)
            ax.set_ylim(lo - 0.1 * (hi - lo), top)
            if style.threshold in d:
                above = _finite(d[style.threshold]) > top
                if above.any():
                    ax.plot(frames[above], np.full(int(above.sum()), 0.985), ls="none",
                            marker="^", ms=4, color=THRESHOLD_COLOR, clip_on=False,
                            transform=ax.get_xaxis_transform())
                    handles.append(Line2D([], [], color=THRESHOLD_COLOR, marker="^", ls="none",
                                          ms=4, label=f"{style.threshold_label} above the axis"))
        handles.append(Patch(color=alarm_color, alpha=SHADE_ALPHA, label="alarm region"))
        if self.true_regions is not None:
            handles.append(Patch(facecolor=TRUTH_COLOR, alpha=SHADE_ALPHA, hatch=TRUTH_HATCH,
                                 edgecolor=TRUTH_COLOR, label="true region"))
        ax.legend(handles=handles, loc="upper left", fontsize=8, ncol=min(len(handles), 4))
        ax.set_ylabel("membrane potential / threshold")
        ax.grid(alpha=0.3)

    def _direction_panel(self, ax: Axes, frames: np.ndarray) -> None:
        d = self._data
        self._line(ax, frames, "direction_h", color="#8c564b", lw=1.0,
                   label="direction_h (X_lobh)")
        self._line(ax, frames, "direction_v", color="#17becf", lw=1.0,
                   label="direction_v (X_lobv)")
        # Indicators as bars in the top strip of the panel (axes coordinates in y).
        for (key, label), (lo, hi) in zip((("direction_ok", "I_D"), ("spike_ok", "I_P")),
                                          ((0.90, 0.98), (0.80, 0.88)), strict=True):
            if key not in d:
                continue
            for a, b in _flag_regions(frames, d[key]):
                ax.axvspan(a - 0.5, b + 0.5, ymin=lo, ymax=hi, color=INDICATOR_COLORS[key], lw=0)
            ax.text(1.005, (lo + hi) / 2, label, transform=ax.transAxes, va="center",
                    fontsize=8, color=INDICATOR_COLORS[key])
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + 0.3 * (hi - lo))  # room for the indicator strip above the curves
        ax.axhline(0.0, color="grey", lw=0.6)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="lower left", fontsize=8, ncol=2)
        ax.set_ylabel("direction")
        ax.grid(alpha=0.3)

    def detected(self) -> list[Region]:
        """The alarm regions of the frames written so far."""
        d = self._data
        return _flag_regions(np.asarray(d.get("frame", []), dtype=float), d["alarm"]) \
            if "alarm" in d else []

    def _axes(self, top: Axes, bottom: Axes, frames: np.ndarray) -> None:
        fps = self.info.fps
        bottom.set_xlabel("frame")
        if len(frames):
            top.set_xlim(frames[0] - 0.5, frames[-1] + 0.5)
        if fps:
            sec = top.secondary_xaxis("top", functions=(lambda f: np.asarray(f) / fps,
                                                            lambda s: np.asarray(s) * fps))
            sec.set_xlabel(f"time (s, {fps:g} fps)")

    def _title(self, detected: list[Region], partial: bool) -> str:
        lines = [f"{self.info.source}: collision alarm regions {_regions(detected)}"
                 + _truth_text(self.true_regions)]
        note = self._note(detected)
        if note:
            lines.append(note)
        if partial:
            lines.append(PARTIAL_NOTE)
        return "\n".join(lines)


def run_figure(info: RunInfo, columns: Sequence[str], rows: Sequence[Sequence[Any]],
               true_regions: list[Region] | None = None, partial: bool = False) -> Figure:
    """The figure a run's PNG shows, drawn from its rows (``RunResult.plot``)."""
    writer = PlotWriter(None, true_regions)
    writer.open(info)
    for row in rows:
        writer.write(dict(zip(columns, row, strict=True)))
    return writer.figure(partial)


PARTIAL_NOTE = "partial run: frames processed before the stop"


def _regions(regions: Sequence[Region]) -> str:
    return ", ".join(f"{a}-{b}" for a, b in regions) or "none"


def _truth_text(true_regions: list[Region] | None) -> str:
    if true_regions is None:
        return ""
    return f"; true {', '.join(f'{a}-{b}' for a, b in true_regions) or 'none (negative)'}"


class _ModelPart(PlotWriter):
    """One model's sink of a :class:`MultiPlotWriter`: collects, and tells the owner at close."""

    def __init__(self, owner: MultiPlotWriter, model: str):
        super().__init__(owner.path, owner.true_regions)
        self.owner, self.model = owner, model

    def close(self, partial: bool = False) -> None:
        self.owner.part_closed(self.model, partial)

    def abort(self) -> None:
        super().abort()
        self.owner.aborted = True


class MultiPlotWriter:
    """One PNG of several models over one decode: give each model's run ``sink(model)``.

    The PNG is drawn when the last model's sink closes, and never if any sink is
    aborted. Panels, top to bottom: each model's potential and threshold with its
    spikes and alarm regions (true regions shaded in every panel), then the
    direction panel of the first model that has one.

    Parameters
    ----------
    path
        Target PNG; checked for writability at construction.
    models
        Model names, in panel order.
    true_regions, title_note, size
        As for :class:`PlotWriter`; ``title_note`` is asked once per model.
    """

    def __init__(self, path: str | os.PathLike[str], models: Sequence[str],
                 true_regions: list[Region] | None = None,
                 title_note: str | TitleNote | None = None,
                 size: tuple[int, int] = (1200, 900)):
        self.path = check_writable(path)
        self.true_regions = true_regions
        self.size = size
        self.parts = {m: _ModelPart(self, m) for m in models}
        for part in self.parts.values():
            part.title_note = title_note
        self._closed: dict[str, bool] = {}
        self.aborted = False

    def sink(self, model: str) -> PlotWriter:
        """The sink to feed with ``model``'s records."""
        return self.parts[model]

    def part_closed(self, model: str, partial: bool) -> None:
        self._closed[model] = partial
        if len(self._closed) == len(self.parts) and not self.aborted:
            _save_png(self.figure(any(self._closed.values())), self.path)

    def figure(self, partial: bool = False) -> Figure:
        """The figure of the frames written so far."""
        from matplotlib.figure import Figure

        parts = list(self.parts.values())
        steering = next((p for p in parts if "direction_h" in p._data), None)
        ratios = [3] * len(parts) + ([2] if steering else [])
        fig = Figure(figsize=(self.size[0] / 100, self.size[1] / 100), dpi=100)
        axes = fig.subplots(len(ratios), 1, sharex=True, squeeze=False,
                            gridspec_kw={"height_ratios": ratios})[:, 0]
        lines = []
        for ax, part in zip(axes, parts, strict=False):
            color = part.info.style.alarm_color
            frames = np.asarray(part._data.get("frame", []), dtype=float)
            if self.true_regions:
                _shade_truth(ax, self.true_regions)
            _shade(ax, part.detected(), color)
            part._signals_panel(ax, frames, color)
            ax.set_ylabel(f"{part.model.upper()}\npotential / threshold")
            note = part._note(part.detected())
            lines.append(f"{part.model.upper()} alarms {_regions(part.detected())}"
                         + (f" ({note})" if note else ""))
        if steering is not None:
            frames = np.asarray(steering._data.get("frame", []), dtype=float)
            _shade(axes[-1], steering.detected(), steering.info.style.alarm_color)
            steering._direction_panel(axes[-1], frames)
        parts[0]._axes(axes[0], axes[-1], np.asarray(parts[0]._data.get("frame", []), float))
        title = [f"{parts[0].info.source}{_truth_text(self.true_regions)}", *lines]
        if partial:
            title.append(PARTIAL_NOTE)
        fig.suptitle("\n".join(title), fontsize=10)
        fig.subplots_adjust(left=0.08, right=0.93, top=0.86, bottom=0.07, hspace=0.08)
        return fig
