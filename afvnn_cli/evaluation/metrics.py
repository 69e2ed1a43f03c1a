"""Scoring detected collision regions against labelled ones.

Regions are 0-based inclusive ``(start, end)`` frame pairs; the end of a true
region is the contact. The success rule reproduces the paper's Table 2 and
Table 3 scoring (see ``docs/evaluation.md`` for the derivation):

* A detected region *touches* a true region ``T = (s, e)`` when it shares a
  frame with ``T`` widened by ``tolerance`` frames on each side.
* ``T`` is **missed** (0 %) when no detected region touches it.
* ``T`` is **found** (100 %) when the alarmed frames inside ``T`` cover at least
  :data:`MIN_COVERAGE` of its frames, and every touching detected region lies at
  least :data:`MIN_INSIDE` inside the widened ``T`` (an alarm that mostly runs
  on past the contact does not localise the collision).
* Otherwise ``T`` is **partly found** (50 %).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

Region = tuple[int, int]

#: Fewest of a true region's frames that must be alarmed for a full score. The
#: paper's narrowest full score is 18/79 = 22.8 % (Table 3, video 10), its one
#: "narrow" partial 4/23 = 17.4 % (Table 2, video 3); 20 % sits between them.
MIN_COVERAGE = 0.20
#: Least share of a touching detected region that must lie inside the (widened)
#: true region. Full scores reach down to 6/10 = 60 % (Table 3, video 2), the
#: spill scored 50 % is 6/21 = 28.6 % (Table 3, video 5).
MIN_INSIDE = 0.5

FOUND, PARTIAL, MISSED = "found", "partial", "missed"
# 3 frames at 30 fps are 0.1 s; the division must not make them fall short of it.
_SECONDS_SLACK = 1e-9
_SCORE = {FOUND: 1.0, PARTIAL: 0.5, MISSED: 0.0}


@dataclass(frozen=True)
class RegionScore:
    """How one true region was detected.

    ``latency_frames`` counts frames from the first alarm in (or up to
    ``tolerance`` frames before) the region to its end, the contact; None when
    no alarm fired there. ``latency_s`` is the same in seconds (None without fps).
    """

    start: int
    end: int
    outcome: str
    coverage: float
    detected: tuple[Region, ...]
    latency_frames: int | None
    latency_s: float | None

    @property
    def score(self) -> float:
        """1.0 found, 0.5 partly found, 0.0 missed."""
        return _SCORE[self.outcome]

    def warned(self, min_frames: int = 0, min_seconds: float | None = None) -> bool:
        """Whether an alarm came before the contact with at least the warning asked for.

        A *hit*: the region has a latency (an alarm in it, or up to ``tolerance``
        frames before it, no later than the contact) of at least ``min_frames``
        frames, or, with ``min_seconds``, of at least that many seconds (frames
        count as seconds for a video without fps, as its ``time_s`` does).
        """
        if self.latency_frames is None:
            return False
        if min_seconds is None:
            return self.latency_frames >= min_frames
        seconds = self.latency_s if self.latency_s is not None else float(self.latency_frames)
        return seconds >= min_seconds - _SECONDS_SLACK


class _FrameRates:
    """Frame-level precision, recall and F1 from the ``tp``, ``fp`` and ``fn`` counts."""

    tp: int
    fp: int
    fn: int

    @property
    def precision(self) -> float | None:
        return _ratio(self.tp, self.tp + self.fp)

    @property
    def recall(self) -> float | None:
        return _ratio(self.tp, self.tp + self.fn)

    @property
    def f1(self) -> float | None:
        return f1_score(self.precision, self.recall)


@dataclass(frozen=True)
class VideoScore(_FrameRates):
    """Every metric of one video.

    ``success`` is the mean region score (None for a negative video);
    ``tp``/``fp``/``fn`` count frames; ``false_alarms`` are detected regions
    touching no true region.
    """

    frames: int
    fps: float | None
    tolerance: int
    truth: tuple[Region, ...]
    detected: tuple[Region, ...]
    regions: tuple[RegionScore, ...]
    false_alarms: tuple[Region, ...]
    tp: int
    fp: int
    fn: int

    @property
    def negative(self) -> bool:
        return not self.truth

    @property
    def alarmed(self) -> bool:
        """Whether any alarm fired at all (for a negative: a false alarm)."""
        return bool(self.detected)

    @property
    def success(self) -> float | None:
        if not self.regions:
            return None
        return sum(r.score for r in self.regions) / len(self.regions)



@dataclass(frozen=True)
class Totals(_FrameRates):
    """Counts summed over many videos, and the ratios of those sums.

    ``success`` is the summed region score over the number of true regions, so
    a video with five regions weighs five times one with a single region.
    """

    videos: int = 0
    regions: int = 0
    found: int = 0
    partial: int = 0
    missed: int = 0
    score_sum: float = 0.0
    negatives: int = 0
    negatives_alarmed: int = 0
    false_alarms: int = 0
    tp: int = 0
    fp: int = 0
    fn: int = 0
    latencies: tuple[int, ...] = field(default=())

    @property
    def success(self) -> float | None:
        return self.score_sum / self.regions if self.regions else None


    @property
    def median_latency_frames(self) -> float | None:
        if not self.latencies:
            return None
        s = sorted(self.latencies)
        mid = len(s) // 2
        return float(s[mid]) if len(s) % 2 else (s[mid - 1] + s[mid]) / 2


def _ratio(num: int, den: int) -> float | None:
    return num / den if den else None


def f1_score(precision: float | None, recall: float | None) -> float | None:
    """Harmonic mean; None when either is undefined, 0 when both are 0."""
    if precision is None or recall is None:
        return None
    total = precision + recall
    return 2 * precision * recall / total if total else 0.0


def _union(regions: Iterable[Region], frames: int | None = None) -> list[Region]:
    """The frames of ``regions`` (clipped to ``0 .. frames-1``) as sorted disjoint runs.

    Counting is arithmetic on these runs, never frame by frame, so a region's length
    costs nothing (a label may say frame 10**23).
    """
    runs: list[Region] = []
    for a, b in sorted(regions):
        if frames is not None:
            a, b = max(a, 0), min(b, frames - 1)
        if b < a:
            continue
        if runs and a <= runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], max(runs[-1][1], b))
        else:
            runs.append((a, b))
    return runs


def _size(runs: Sequence[Region]) -> int:
    return sum(b - a + 1 for a, b in runs)


def _common(x: Sequence[Region], y: Sequence[Region]) -> int:
    """Frames shared by two lists of sorted disjoint runs."""
    i = j = total = 0
    while i < len(x) and j < len(y):
        total += _overlap(x[i], y[j])
        if x[i][1] < y[j][1]:
            i += 1
        else:
            j += 1
    return total


def clip_to_video(truth: Iterable[Region], frames: int) -> list[tuple[Region, Region | None]]:
    """The labelled regions that run past a video of ``frames`` frames, and what is scored.

    Each item is ``(region, clipped)``, ``clipped`` None when the region starts after
    the last frame (it is then ignored). Regions inside the video are not listed.
    """
    last = frames - 1
    return [((a, b), (a, last) if a <= last else None) for a, b in truth if b > last]


def clip_warnings(labels: str, video: str, truth: Iterable[Region], frames: int) -> list[str]:
    """One warning per row of ``labels`` for ``video`` that :func:`clip_to_video` clips."""
    last = frames - 1
    return [f"{labels}: row {video},{a},{b} runs past the last frame of the video ({last}); "
            + (f"scored as {a}-{last}" if clipped else "ignored")
            for (a, b), clipped in clip_to_video(truth, frames)]


def _overlap(a: Region, b: Region) -> int:
    return max(0, min(a[1], b[1]) - max(a[0], b[0]) + 1)


def _score_region(true: Region, detected: Sequence[Region], alarmed: Sequence[Region],
                  fps: float | None, tolerance: int) -> RegionScore:
    s, e = true
    wide = (s - tolerance, e + tolerance)
    touching = tuple(d for d in detected if _overlap(d, wide))
    coverage = _common(alarmed, [true]) / (e - s + 1)
    early = [d[0] for d in detected if _overlap(d, (s - tolerance, e))]
    first = max(min(early), s - tolerance) if early else None
    latency = e - first if first is not None else None
    if not touching:
        outcome = MISSED
    elif coverage >= MIN_COVERAGE and all(
        _overlap(d, wide) / (d[1] - d[0] + 1) >= MIN_INSIDE for d in touching
    ):
        outcome = FOUND
    else:
        outcome = PARTIAL
    return RegionScore(
        start=s, end=e, outcome=outcome, coverage=coverage, detected=touching,
        latency_frames=latency,
        latency_s=latency / fps if latency is not None and fps else None,
    )


def score_video(truth: list[Region], detected: list[Region], frames: int, fps: float | None,
                tolerance: int = 0) -> VideoScore:
    """Score one video's detected regions against its labelled ones.

    Parameters
    ----------
    truth, detected
        0-based inclusive ``(start, end)`` regions; ``truth == []`` is a negative.
    frames
        Frames in the video; frame counts are clipped to ``0 .. frames-1``, and so
        are true regions (one starting after the last frame is left out; see
        :func:`clip_to_video`).
    fps
        Frame rate for latencies in seconds; None when the video carries none.
    tolerance
        Frames a detected region may start or end outside a true region and
        still count as inside it (for touching, the inside share and latency;
        coverage and frame counts are exact).
    """
    if tolerance < 0:
        raise ValueError(f"tolerance must be >= 0, got {tolerance}")
    if any(a < 0 or b < a for a, b in (*truth, *detected)):
        raise ValueError("regions must be (start, end) with 0 <= start <= end")
    truth_t = tuple(sorted((int(a), int(b)) for a, b in truth))
    if frames > 0:  # a region past the video's end is scored as far as the video goes
        truth_t = tuple((a, min(b, frames - 1)) for a, b in truth_t if a < frames)
    det_t = tuple(sorted((int(a), int(b)) for a, b in detected))
    alarmed = _union(det_t, frames)
    labelled = _union(truth_t, frames)
    regions = tuple(_score_region(t, det_t, alarmed, fps, tolerance) for t in truth_t)
    false_alarms = tuple(
        d for d in det_t
        if not any(_overlap(d, (a - tolerance, b + tolerance)) for a, b in truth_t)
    )
    return VideoScore(
        frames=frames, fps=fps, tolerance=tolerance, truth=truth_t, detected=det_t,
        regions=regions, false_alarms=false_alarms,
        tp=(tp := _common(alarmed, labelled)), fp=_size(alarmed) - tp, fn=_size(labelled) - tp,
    )


def totals(scores: Iterable[VideoScore]) -> Totals:
    """Sum the counts of many videos (not a mean of per-video rates)."""
    t: dict[str, int | float] = dict.fromkeys(
        ("videos", "regions", "found", "partial", "missed", "negatives",
         "negatives_alarmed", "false_alarms", "tp", "fp", "fn"), 0)
    t["score_sum"] = 0.0
    latencies: list[int] = []
    for v in scores:
        t["videos"] += 1
        t["regions"] += len(v.regions)
        for r in v.regions:
            t[r.outcome] += 1
            t["score_sum"] += r.score
            if r.latency_frames is not None:
                latencies.append(r.latency_frames)
        t["negatives"] += v.negative
        t["negatives_alarmed"] += v.negative and v.alarmed
        t["false_alarms"] += len(v.false_alarms)
        t["tp"] += v.tp
        t["fp"] += v.fp
        t["fn"] += v.fn
    return Totals(latencies=tuple(latencies), **t)  # type: ignore[arg-type]
