"""Objectives: one number per set of scored videos, for ``afvnn tune`` to maximise.

Every objective reads the :class:`~afvnn_cli.evaluation.metrics.VideoScore` of
each video, made by :func:`~afvnn_cli.evaluation.metrics.score_video` exactly as
``afvnn batch`` makes it (same tolerance), and the batch's
:func:`~afvnn_cli.evaluation.metrics.totals`; so a tuned score can be checked
with ``afvnn batch --tolerance T``. Definitions: ``docs/evaluation.md``
(*Objectives*).

- ``success``: the paper's success rate minus ``weight`` x the share of
  non-collision videos with any alarm.
- ``hits``: the share of collision regions alarmed at least ``min_warning``
  before contact (:meth:`~afvnn_cli.evaluation.metrics.RegionScore.warned`),
  minus ``weight`` x the share of non-collision videos alarmed. With tolerance
  10 and no minimum warning it is the issue's J: a hit is an alarm from 10 frames
  before the labelled region up to the contact.
- ``f1``: frame-level F1 of the alarmed against the labelled frames, summed over
  the videos (micro average).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from afvnn_cli.errors import ParamError
from afvnn_cli.evaluation.metrics import Totals, VideoScore, totals

OBJECTIVES = ("hits", "success", "f1")


@dataclass(frozen=True)
class WarningTime:
    """A minimum warning time before contact: frames, or seconds when ``seconds`` is set."""

    frames: int = 0
    seconds: float | None = None

    def __str__(self) -> str:
        return f"{self.seconds:g} s" if self.seconds is not None else f"{self.frames} frames"


def parse_warning(text: str) -> WarningTime:
    """``"3"`` or ``"3f"`` -> 3 frames, ``"0.1s"`` -> 0.1 seconds.

    Raises
    ------
    ParamError
        Not a non-negative number of frames or seconds.
    """
    m = re.fullmatch(r"\s*(\d+(?:\.\d*)?|\.\d+)\s*(s|f|frames?)?\s*", text)
    if not m:
        raise ParamError(f"--min-warning: expected frames (3) or seconds (0.1s), got {text!r}")
    number, unit = m.group(1), m.group(2) or "f"
    if unit == "s":
        return WarningTime(seconds=float(number))
    if not float(number).is_integer():
        raise ParamError(f"--min-warning: frames must be whole, got {text!r} (seconds: add 's')")
    return WarningTime(frames=int(float(number)))


@dataclass(frozen=True)
class Objective:
    """A named objective with its settings; :meth:`value` scores a set of videos."""

    name: str = "hits"
    weight: float = 1.0
    min_warning: WarningTime = WarningTime()

    def __post_init__(self) -> None:
        if self.name not in OBJECTIVES:
            raise ParamError(f"unknown objective {self.name!r}; choose from "
                             f"{', '.join(OBJECTIVES)}")
        if not self.weight >= 0:
            raise ParamError(f"objective weight must be >= 0, got {self.weight!r}")

    @property
    def worst(self) -> float:
        """Below every value the objective can take: the score of an invalid setting."""
        return -1.0 - self.weight

    def value(self, scores: Sequence[VideoScore]) -> float:
        """The objective over ``scores`` (higher is better)."""
        t = totals(scores)
        if self.name == "f1":
            return t.f1 or 0.0
        gain = t.success if self.name == "success" else self.hit_rate(scores)
        return (gain or 0.0) - self.weight * alarmed_share(t)

    def hits(self, scores: Sequence[VideoScore]) -> int:
        """Collision regions alarmed at least :attr:`min_warning` before contact."""
        w = self.min_warning
        return sum(r.warned(w.frames, w.seconds) for v in scores for r in v.regions)

    def hit_rate(self, scores: Sequence[VideoScore]) -> float | None:
        regions = sum(len(v.regions) for v in scores)
        return self.hits(scores) / regions if regions else None

    def describe(self) -> str:
        """One line saying what is maximised."""
        if self.name == "f1":
            return "frame-level F1 of alarmed vs labelled frames (micro average)"
        gain = ("the paper's success rate" if self.name == "success"
                else f"hit rate (alarm at least {self.min_warning} before contact)")
        return f"{gain} minus {self.weight:g} x share of non-collisions alarmed"


def alarmed_share(t: Totals) -> float:
    """Share of the negative videos with any alarm (0 when there is none)."""
    return t.negatives_alarmed / t.negatives if t.negatives else 0.0
