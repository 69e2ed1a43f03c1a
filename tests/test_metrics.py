"""Scoring detected regions against labelled ones, on hand-made region lists."""

from __future__ import annotations

import pytest

from afvnn_cli.evaluation.metrics import (
    FOUND,
    MISSED,
    PARTIAL,
    clip_to_video,
    f1_score,
    score_video,
    totals,
)

# The paper's Tables 2 and 3 in its 1-based frames: video -> (frames, true regions,
# AVCDM regions and success %, AVNS regions and success %).
PAPER = {
    1: (60, [(12, 25), (27, 52)], [(16, 24), (39, 46)], 100,
        [(15, 19), (24, 24), (39, 58)], 100),
    2: (60, [(29, 36), (48, 60)], [(32, 39), (52, 58)], 100, [(31, 40), (45, 59)], 100),
    3: (60, [(13, 35)], [(21, 23), (31, 31)], 50, [], 0),
    4: (60, [(33, 45)], [(42, 47)], 100, [(38, 49)], 100),
    5: (60, [(20, 38)], [(26, 39)], 100, [(20, 28), (33, 53)], 50),
    6: (60, [(37, 54)], [(41, 57)], 100, [(44, 60)], 100),
    7: (60, [(40, 60)], [(46, 60)], 100, [(49, 54)], 100),
    8: (60, [(37, 43)], [(37, 46)], 100, [(38, 44)], 100),
    9: (119, [(25, 39)], [(31, 38)], 100, [(36, 39)], 100),
    10: (222, [(144, 222)], [(165, 198)], 100, [(173, 189), (194, 194)], 100),
}


def _zero_based(regions: list[tuple[int, int]]) -> list[tuple[int, int]]:
    return [(a - 1, b - 1) for a, b in regions]


@pytest.mark.parametrize("table", [2, 3])
@pytest.mark.parametrize("video", sorted(PAPER))
def test_every_row_of_the_papers_tables(video: int, table: int) -> None:
    frames, truth, avcdm, avcdm_pct, avns, avns_pct = PAPER[video]
    detected, expected = (avcdm, avcdm_pct) if table == 2 else (avns, avns_pct)
    score = score_video(_zero_based(truth), _zero_based(detected), frames, 25.0)
    assert score.success is not None
    assert 100 * score.success == expected


def test_nothing_labelled_nothing_detected() -> None:
    s = score_video([], [], 50, 25.0)
    assert s.negative and not s.alarmed
    assert s.success is None and s.regions == ()
    assert (s.tp, s.fp, s.fn) == (0, 0, 0)
    assert s.precision is None and s.recall is None and s.f1 is None
    assert s.false_alarms == ()


def test_negative_with_an_alarm_is_a_false_alarm() -> None:
    s = score_video([], [(3, 5), (20, 20)], 50, 25.0)
    assert s.success is None and s.alarmed
    assert s.false_alarms == ((3, 5), (20, 20))
    assert (s.tp, s.fp, s.fn) == (0, 4, 0)
    assert s.precision == 0.0 and s.recall is None


def test_exact_detection() -> None:
    s = score_video([(10, 19)], [(10, 19)], 40, 20.0)
    (r,) = s.regions
    assert r.outcome == FOUND and r.coverage == 1.0 and r.score == 1.0
    assert (s.tp, s.fp, s.fn) == (10, 0, 0)
    assert s.precision == s.recall == s.f1 == 1.0
    # The first alarm is the region's first frame: 9 frames before the contact at 19.
    assert r.latency_frames == 9 and r.latency_s == pytest.approx(0.45)


def test_missed_region() -> None:
    s = score_video([(10, 19)], [], 40, 20.0)
    assert s.regions[0].outcome == MISSED and s.success == 0.0
    assert s.regions[0].latency_frames is None and s.regions[0].latency_s is None
    assert (s.tp, s.fp, s.fn) == (0, 0, 10)
    assert s.precision is None and s.recall == 0.0 and s.f1 is None


@pytest.mark.parametrize(("detected", "outcome"), [
    ([(5, 6)], FOUND),      # 2 of 10 frames = the 20 % minimum
    ([(5, 5)], PARTIAL),    # 1 of 10 frames: too narrow
    ([(2, 2), (7, 7)], FOUND),  # coverage counts frames, not runs
])
def test_coverage_threshold(detected: list[tuple[int, int]], outcome: str) -> None:
    s = score_video([(0, 9)], detected, 20, None)
    assert s.regions[0].outcome == outcome
    assert s.success == {FOUND: 1.0, PARTIAL: 0.5}[outcome]


def test_alarm_running_far_past_the_contact_is_partial_not_a_false_alarm() -> None:
    # 15-40 has 5 of its 26 frames in 10-19: it does not localise the collision.
    s = score_video([(10, 19)], [(15, 40)], 50, None)
    assert s.regions[0].outcome == PARTIAL and s.regions[0].coverage == 0.5
    assert s.false_alarms == ()
    assert (s.tp, s.fp, s.fn) == (5, 21, 5)


def test_shifted_detection_and_tolerance() -> None:
    truth, detected = [(10, 19)], [(5, 12)]
    # Without tolerance only 3 of 8 alarmed frames are inside: partly found.
    strict = score_video(truth, detected, 30, 25.0)
    assert strict.regions[0].outcome == PARTIAL
    assert strict.regions[0].latency_frames == 9  # alarm already on at frame 10
    # With 3 frames of tolerance 7-22 holds 6 of 8: found; the alarm counts from frame 7.
    loose = score_video(truth, detected, 30, 25.0, tolerance=3)
    assert loose.regions[0].outcome == FOUND
    assert loose.regions[0].latency_frames == 12
    assert loose.regions[0].latency_s == pytest.approx(12 / 25)
    # Frame counts stay exact whatever the tolerance.
    assert (loose.tp, loose.fp, loose.fn) == (strict.tp, strict.fp, strict.fn) == (3, 5, 7)


def test_a_near_miss_becomes_a_hit_only_with_tolerance() -> None:
    assert score_video([(10, 19)], [(21, 25)], 30, None).false_alarms == ((21, 25),)
    s = score_video([(10, 19)], [(20, 21)], 30, None, tolerance=2)
    assert s.false_alarms == ()
    # Touching within tolerance but no alarmed frame inside: partly found.
    assert s.regions[0].outcome == PARTIAL and s.regions[0].coverage == 0.0


def test_multiple_regions_and_false_alarms() -> None:
    s = score_video([(40, 49), (10, 19)], [(60, 65), (12, 18)], 80, 10.0)
    assert [r.outcome for r in s.regions] == [FOUND, MISSED]  # sorted by start
    assert s.success == 0.5
    assert s.false_alarms == ((60, 65),)
    assert (s.tp, s.fp, s.fn) == (7, 6, 13)
    assert s.precision == pytest.approx(7 / 13) and s.recall == pytest.approx(7 / 20)
    assert s.f1 == pytest.approx(2 * 7 / (2 * 7 + 6 + 13))


def test_frames_outside_the_video_are_not_counted() -> None:
    s = score_video([], [(95, 120)], 100, None)
    assert s.fp == 5


def test_negative_tolerance_is_rejected() -> None:
    with pytest.raises(ValueError, match="tolerance"):
        score_video([(1, 2)], [], 10, None, tolerance=-1)


def test_f1_edge_cases() -> None:
    assert f1_score(0.0, 0.0) == 0.0
    assert f1_score(None, 1.0) is None
    assert f1_score(0.5, 1.0) == pytest.approx(2 / 3)


def test_totals_sum_counts_not_rates() -> None:
    a = score_video([(0, 9)], [(0, 0), (1, 9)], 20, 10.0)          # 1 region, found
    b = score_video([(0, 9), (20, 29), (40, 49)], [(0, 9), (60, 68)], 70, 10.0)  # 1 of 3
    neg = score_video([], [(5, 6)], 30, 10.0)
    t = totals([a, b, neg])
    assert (t.videos, t.regions, t.found, t.partial, t.missed) == (3, 4, 2, 0, 2)
    assert (t.negatives, t.negatives_alarmed) == (1, 1)
    assert t.false_alarms == 2  # (60, 68) in b and (5, 6) in the negative
    assert (t.tp, t.fp, t.fn) == (a.tp + b.tp, a.fp + b.fp + neg.fp, a.fn + b.fn) == (20, 11, 20)
    # Region-weighted (2 of 4), not the mean of per-video rates ((1 + 1/3) / 2).
    assert t.success == 0.5
    assert t.precision == pytest.approx(20 / 31)
    assert t.latencies == (9, 9) and t.median_latency_frames == 9.0


def test_totals_of_nothing() -> None:
    t = totals([])
    assert t.videos == 0 and t.success is None and t.precision is None
    assert t.median_latency_frames is None


def test_scoring_is_arithmetic_whatever_the_regions_length() -> None:
    frames, end = 10**12, 10**15  # a per-frame count would never finish
    s = score_video([(10, end)], [(0, 10**11)], frames, None)
    tp = 10**11 - 9  # frames 10 .. 10**11
    assert (s.tp, s.fp, s.fn) == (tp, 10, (frames - 10) - tp)
    assert s.truth == ((10, frames - 1),)  # clipped to the video
    assert s.regions[0].coverage == tp / (frames - 10)
    assert s.regions[0].outcome == PARTIAL  # 10 % covered


def test_true_regions_past_the_end_are_clipped_or_left_out() -> None:
    clipped = score_video([(20, 10**23), (40, 50)], [(22, 29)], 30, 25.0)
    assert clipped == score_video([(20, 29)], [(22, 29)], 30, 25.0)
    assert clip_to_video([(1, 5), (20, 10**23), (40, 50)], 30) == [
        ((20, 10**23), (20, 29)), ((40, 50), None)]


def test_negative_frames_are_refused() -> None:
    with pytest.raises(ValueError, match="0 <= start"):
        score_video([(-3, 4)], [], 10, None)
