"""The time-to-contact cue (alarm_rule 'time-to-contact') and windows in seconds."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from helpers import looming_frames, texture

from afvnn_cli.avcdm.direction import (
    block_centres,
    coarse_block_count,
    coarse_block_sums,
    local_expansion,
    medulla_centre,
)
from afvnn_cli.avcdm.looming import (
    NO_CONTACT,
    BlockLooming,
    EnteringView,
    GrowthRate,
    LeavingView,
    Persistence,
    slope_span,
    time_to_contact,
    window_frames,
)
from afvnn_cli.core.retina import LAYOUT_GRID, layout_change, region_means
from afvnn_cli.frame_cache import load_frames
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.clock import NetworkClock
from afvnn_cli.params import Params, load_params
from afvnn_cli.pipeline import detect, run
from afvnn_cli.synth.registry import render
from afvnn_cli.synth.writer import write_video


def _run(model: AFVNNModel, frames: list[np.ndarray], fps: float | None) -> dict[str, np.ndarray]:
    model.set_frame_rate(fps)
    rows = [model.step(f[None]) for f in frames]
    return {k: np.concatenate([r[k] for r in rows]) for k in rows[0]}


def test_growth_rate_of_a_power_law_gives_the_time_to_contact() -> None:
    # sum M = (t_c - t)^-n: g = n / (t_c - t) exactly for a straight log; the LS slope over
    # a short span of the convex log lags a little, so allow 5 %.
    fps, n, contact = 30.0, 3.5, 3.0
    g = GrowthRate(span=slope_span(0.1, fps), fps=fps, floor=1e-12)
    times = np.arange(0, 2.9, 1 / fps)
    estimates = []
    for t in times:
        rate = g.step(np.array([(contact - t) ** -n]))
        estimates.append(float(time_to_contact(rate, n)[0]))
    # The LS slope over the last 4 instants is centred 1.5 frames back.
    true_ttc = contact - (times - 1.5 / fps)
    assert np.allclose(estimates[3:], true_ttc[3:], rtol=0.05)


def test_growth_rate_is_zero_until_the_span_is_full_and_ignores_scale() -> None:
    a, b = GrowthRate(4, 25.0, 0.05), GrowthRate(4, 25.0, 0.05 * 7)
    seq = [0.1, 0.3, 0.9, 2.7, 8.1]
    ga = [float(a.step(np.array([v]))[0]) for v in seq]
    gb = [float(b.step(np.array([7 * v]))[0]) for v in seq]
    assert ga[:3] == [0.0, 0.0, 0.0] and ga[3] > 0
    # Scaling the sum and its floor together leaves the log slope unchanged.
    assert np.allclose(ga, gb)


def test_negative_sums_read_as_zero_and_no_growth_means_no_contact() -> None:
    g = GrowthRate(3, 30.0, 0.05)
    rates = [g.step(np.array([v])) for v in (-5.0, -1.0, -0.5, 0.0)]
    assert np.allclose([float(r[0]) for r in rates], 0.0, atol=1e-12)
    ttc = time_to_contact(np.array([0.0, -3.0, 7.0]), 3.5)
    assert ttc.tolist() == [NO_CONTACT, NO_CONTACT, 0.5]


def test_time_to_contact_keeps_the_cap_for_a_subnormal_exponent() -> None:
    # n / NO_CONTACT underflows to 0 here; a floor of 0 would divide by zero (CI, stop 24).
    tiny = float(np.nextafter(0.0, 1.0))
    with np.errstate(divide="raise", over="raise", invalid="raise"):
        ttc = time_to_contact(np.array([0.0, -1.0, 1e-300, 2.0]), tiny)
    assert ttc[:2].tolist() == [NO_CONTACT, NO_CONTACT]
    assert 0 < ttc[2] <= NO_CONTACT and ttc[3] <= tiny
    assert time_to_contact(np.array([7.0], np.float32), 3.5).dtype == np.float32


def test_growth_rate_stays_finite_when_its_floor_underflows() -> None:
    # The block cue scales growth_floor by 64/1024: a subnormal floor becomes 0 (CI, stop 24).
    g = GrowthRate(3, 30.0, float(np.nextafter(0.0, 1.0)) * 0.0625)
    with np.errstate(divide="raise", invalid="raise"):
        rates = [float(g.step(np.array([0.0]))[0]) for _ in range(4)]
    assert np.allclose(rates, 0.0, atol=1e-9)  # a constant log, whatever its value


def test_persistence_counts_consecutive_frames() -> None:
    p = Persistence(3)
    seq = [1, 1, 0, 1, 1, 1, 1, 0]
    assert [bool(p.step(np.array([bool(v)]))[0]) for v in seq] == [
        False, False, False, False, False, True, True, False]


def test_persistence_over_network_steps_ignores_held_frames() -> None:
    # Three frames in a row, two of them with a step: a held frame confirms nothing.
    p = Persistence(3, steps=2)
    stepped = [True, False, False, False, True, True, False]
    assert [bool(p.step(np.array([True]), s)[0]) for s in stepped] == [
        False, False, False, False, True, True, True]
    # A break in the condition starts both counts again.
    assert not p.step(np.array([False]), True)[0]
    assert not p.step(np.array([True]), True)[0]
    # At most the frames' span: one frame at 10 fps asks for one step, not two.
    assert Persistence(1, steps=2).step(np.array([True]), True)[0]


def test_persist_share_waits_a_share_of_the_time_to_contact() -> None:
    # 0.1 s at 60 fps is 6 frames; a quarter of 0.2 s to contact is 3 frames.
    def first_alarm(ttc: float, share: float, stepped: tuple[bool, ...] = (True,) * 8) -> int:
        p = Persistence(6, steps=2, share=share, fps=60.0)
        alarms = [bool(p.step(np.array([True]), s, ttc=np.array([ttc]))[0]) for s in stepped]
        return alarms.index(True) + 1 if True in alarms else 0

    assert first_alarm(0.2, 0.0) == 6
    assert first_alarm(0.2, 0.25) == 3
    assert first_alarm(1.0, 0.25) == 6  # 15 frames: never longer than the span
    # Never fewer frames than the steps asked for, and those steps are still asked for.
    assert first_alarm(0.01, 0.25) == 2
    assert first_alarm(0.01, 0.25, (True, False, False, True)) == 4


def test_persist_share_only_adds_alarm_frames() -> None:
    rng = np.random.default_rng(0)
    n, batch = 400, 8
    condition = rng.random((n, batch)) < 0.8
    ttc = rng.uniform(0.0, 1.0, (n, batch))
    stepped = rng.random(n) < 0.7
    plain = Persistence(6, batch, steps=2, fps=60.0)
    shared = Persistence(6, batch, steps=2, share=0.25, fps=60.0)
    frames = list(zip(condition, stepped, ttc, strict=True))
    a = np.array([plain.step(c, s, ttc=t) for c, s, t in frames])
    b = np.array([shared.step(c, s, ttc=t) for c, s, t in frames])
    assert not (a & ~b).any()  # every frame alarmed without the share is alarmed with it
    assert (b & ~a).any()
    # Where the share asks for the whole span (ttc >= 0.4 s here), it changes nothing.
    long = ttc >= 6 / (0.25 * 60.0)
    assert np.array_equal(a[long], b[long])


@pytest.mark.parametrize(("seconds", "fps", "frames"), [(0.1, 30.0, 3), (0.1, 25.0, 3),
                                                        (0.1, 20.0, 2), (0.0, 30.0, 1)])
def test_window_frames_cover_the_span(seconds: float, fps: float, frames: int) -> None:
    assert window_frames(seconds, fps) == frames


def test_time_to_contact_alarms_before_contact_where_the_paper_rule_does_not() -> None:
    frames = looming_frames(n=40, contact=36)
    paper = _run(AFVNNModel(Params()), frames, 25.0)
    cue = _run(AFVNNModel(Params(alarm_rule="time-to-contact")), frames, 25.0)
    first = np.flatnonzero(cue["alarm"])
    assert len(first) and first[0] <= 36 - 3, cue["alarm"]
    assert not paper["alarm"][:36 - 3].any()
    assert np.all(np.isfinite(cue["time_to_contact"]))
    assert cue["time_to_contact"][first[0]] <= 0.8


def test_time_to_contact_is_silent_on_a_static_scene() -> None:
    still = [looming_frames(n=1)[0]] * 30
    out = _run(AFVNNModel(Params(alarm_rule="time-to-contact")), still, 30.0)
    assert not out["alarm"].any()
    assert np.allclose(out["growth_rate"], 0.0, atol=1e-12)
    assert np.all(out["time_to_contact"] == NO_CONTACT)


def _translating_texture(n: int, px_per_frame: int = 2) -> list[np.ndarray]:
    rng = np.random.default_rng(3)
    strip = np.repeat(rng.integers(60, 200, (128, 128 + n * px_per_frame // 4 + 1)), 4, axis=1)
    return [strip[:, i * px_per_frame:i * px_per_frame + 128].astype(np.uint8) for i in range(n)]


def test_the_network_priming_is_not_read_as_growth() -> None:
    # Steady motion from the first frame: sum M jumps from the priming zeros to its
    # steady level. Read as growth, that jump would be an approach at the stream's start.
    frames = _translating_texture(30)
    P = Params(alarm_rule="time-to-contact", ttc_min_level=0.0, ttc_expansion_gate=-1.0,
               growth_floor=1e-3, ttc_persist=0.0)
    model = AFVNNModel(P)
    out = _run(model, frames, 30.0)
    assert np.all(out["medulla_sum"][:2] == 0.0) and np.all(out["medulla_sum"][2:] > 0.0)
    span = slope_span(P.growth_window, 30.0)
    # No slope until `span` frames of real output (from the third step on) are in.
    assert np.all(out["growth_rate"][:2 + span - 1] == 0.0)
    assert not out["alarm"].any()  # alarms on frames 9 and 10 if the zeros count
    assert model.network.steps == 30
    model.reset()
    assert model.network.steps == 0


def test_the_border_gate_refuses_an_object_entering_the_view() -> None:
    cue = dict(alarm_rule="time-to-contact", medulla_response="rectified")
    # A large disc entering a still, textured view from the left at 2.6 px per frame.
    stream, _ = render("translation-near", size=(128, 128), frames=80, fps=25.0, seed=3,
                       radius=0.18, speed=0.02)
    entering = list(stream)
    assert _run(AFVNNModel(Params(**cue)), entering, 25.0)["alarm"].any()
    gated = AFVNNModel(Params(**cue, ttc_border_gate=0.23))
    assert not _run(gated, entering, 25.0)["alarm"].any()
    # A centred approach still alarms before contact through the gate.
    loom = _run(AFVNNModel(Params(**cue, ttc_border_gate=0.23)), looming_frames(n=40, contact=36),
                25.0)
    first = np.flatnonzero(loom["alarm"])
    assert len(first) and first[0] <= 36 - 3


def _at_retina_size(stream: Iterable[np.ndarray]) -> list[np.ndarray]:
    """Frames resized to the retina's 128 x 128 by area, as the pipeline resizes them."""
    return [cv2.resize(f, (128, 128), interpolation=cv2.INTER_AREA) for f in stream]


def test_the_leaving_gate_silences_a_near_miss_that_passes_wide() -> None:
    # A disc passing 10 radii beside the lens: its image drifts outward ever faster, and
    # the correlators read the rising speed as growth (frames ~48-53) just before the
    # image leaves the medulla's view (docs/model.md, round 18). Then the image is at the
    # edge, which the entering gate refuses as well: this is the leaving gate alone.
    base = replace(load_params("forward-camera"), ttc_entering_gate=0.0)
    stream, _ = render("ttc-near-miss", size=(320, 240), frames=90, fps=30.0, seed=1,
                       offset=10.0)
    miss = _at_retina_size(stream)
    ungated = _run(AFVNNModel(replace(base, ttc_leaving_gate=0.0)), miss, 30.0)
    assert ungated["alarm"].any()
    gated = _run(AFVNNModel(replace(base, ttc_leaving_gate=0.15)), miss, 30.0)
    assert not gated["alarm"].any()
    leaving = gated["time_to_leave"][ungated["alarm"] > 0]
    assert (leaving < gated["time_to_contact"][ungated["alarm"] > 0]).any()


def test_the_leaving_gate_keeps_an_off_centre_approach() -> None:
    # On a collision course the image grows about a point that stays put, off centre or not.
    shipped = load_params("forward-camera")
    stream, regions = render("ttc-looming", size=(320, 240), frames=90, fps=30.0, seed=1,
                             cx=0.25, cy=0.35)
    approach = _at_retina_size(stream)
    contact = regions[0][1]
    ungated = _run(AFVNNModel(replace(shipped, ttc_leaving_gate=0.0)), approach, 30.0)
    gated = _run(AFVNNModel(replace(shipped, ttc_leaving_gate=0.15)), approach, 30.0)
    assert np.array_equal(gated["alarm"], ungated["alarm"])
    first = np.flatnonzero(gated["alarm"])
    assert len(first) and first[0] <= contact - 3


def test_leaving_view_needs_a_centre_moving_out_near_an_edge() -> None:
    leaving = LeavingView(span=3, fps=10.0, margin=0.15, batch=3)
    M = np.zeros((3, 10, 10))
    times = []
    for frame, col in enumerate((9, 9, 8, 7)):
        M[:] = 0.0
        M[0, 5, col] = 1.0  # at the right edge, moving in
        M[1, 5, 9] = 1.0  # held at the edge
        M[2, 5, 2 + frame] = 1.0  # moving out fast, but in the middle
        times.append(leaving.step(*medulla_centre(M)))
    assert np.isinf(np.array(times)).all()
    M[:] = 0.0
    M[0, 5, 6] = 1.0  # further in
    M[1:, 5, 9] = 1.0  # both at the right edge; only stream 2 came fast from inside
    t = leaving.step(*medulla_centre(M))
    assert np.isinf(t[:2]).all() and 0 < t[2] < 0.2


def test_entering_view_needs_the_growth_window_clear_of_the_edges() -> None:
    entering = EnteringView(span=3, margin=0.15, batch=3)
    M = np.zeros((3, 10, 10))
    clear = []
    for col in (0, 3, 4, 5, 5):
        M[:] = 0.0
        M[0, 5, col] = 1.0  # comes in at the left edge, then moves inward
        M[1, 5, 5] = 1.0  # in the middle throughout
        clear.append(entering.step(*medulla_centre(M)))  # stream 2: no activity at all
    # Stream 0 is clear once the edge frame has left the 3-frame window: the fourth frame.
    assert [bool(c[0]) for c in clear] == [False, False, False, True, True]
    assert all(c[1] and c[2] for c in clear)
    # The margin is a fraction of the side on either axis: 0.85 of the way down is an edge.
    M[:] = 0.0
    M[:, 9, 5] = 1.0
    assert not entering.step(*medulla_centre(M)).any()


@pytest.mark.parametrize("radius", [0.1, 0.18])
def test_the_entering_gate_silences_an_object_coming_into_a_textured_view(radius: float) -> None:
    # A disc sweeping into a still textured view at 5 px a frame of the retina, at 30 fps:
    # its sum M grows over the four or five steps it takes to come in, too evenly for the
    # onset gate, and the log slope still reads that growth once the leaving gate (which
    # the jump of the centre to the edge sets off) has let go (docs/evaluation.md).
    shipped = load_params("forward-camera")
    assert shipped.ttc_entering_gate == 0.15
    stream, _ = render("translation-near", size=(256, 256), frames=80, fps=30.0, seed=3,
                       radius=radius, speed=0.04)
    entering = _at_retina_size(stream)
    ungated = _run(AFVNNModel(replace(shipped, ttc_entering_gate=0.0)), entering, 30.0)
    assert ungated["alarm"].any()
    assert not _run(AFVNNModel(shipped), entering, 30.0)["alarm"].any()


@pytest.mark.parametrize("centre", [(0.5, 0.5), (0.25, 0.35)])
def test_the_entering_gate_keeps_an_approach(centre: tuple[float, float]) -> None:
    # An approach grows where it is, inside the view: every alarm the same, gate or not.
    shipped = load_params("forward-camera")
    stream, regions = render("ttc-looming", size=(320, 240), frames=90, fps=30.0, seed=1,
                             cx=centre[0], cy=centre[1])
    approach = _at_retina_size(stream)
    gated = _run(AFVNNModel(shipped), approach, 30.0)["alarm"]
    ungated = _run(AFVNNModel(replace(shipped, ttc_entering_gate=0.0)), approach, 30.0)["alarm"]
    assert np.array_equal(gated, ungated)
    first = np.flatnonzero(gated)
    assert len(first) and first[0] <= regions[0][1] - 3


def test_falling_needs_a_fall_over_every_frame_held_frames_neither_rise_nor_fall() -> None:
    g = GrowthRate(span=10, fps=30.0, floor=1e-12)
    falling = []
    # A rise, then falls at every other frame with the sum held between (a 15 fps clock
    # in a 30 fps stream), then a rise again.
    for value in (1.0, 2.0, 4.0, 3.0, 3.0, 2.0, 2.0, 1.0, 1.5, 1.2):
        g.step(np.array([value]))
        falling.append(bool(g.falling(4)[0]))
    # 4 -> 3 -> 3 -> 2 -> 2 fell over the 4 frames after the peak; so did 3 ... 1; the
    # rise to 1.5 breaks it, and a frame held after a peak is no fall either.
    assert falling == [False] * 6 + [True, True, False, False]
    held = GrowthRate(span=10, fps=30.0, floor=1e-12)
    for value in (3.0, 3.0, 3.0, 3.0, 3.0):
        held.step(np.array([value]))
    assert not held.falling(4).any()


@pytest.mark.parametrize(("fps", "frames"), [(30.0, 4), (25.0, 4), (20.0, 3), (15.0, 2),
                                             (10.0, 1)])
def test_the_falling_gate_reads_half_the_growth_window(fps: float, frames: int) -> None:
    # A least-squares slope crosses zero half its span after a symmetric peak: that half
    # is the gate's window, whatever the frame rate.
    model = AFVNNModel(load_params("forward-camera"))
    model.set_frame_rate(fps)
    assert model._falling_frames == frames


def test_the_falling_gate_refuses_a_walkers_stride(tmp_path: Path) -> None:
    # A figure walking across a still view at 25 fps: each stride swings sum M up and
    # down (0.06 -> 0.44 -> 0.28 over frames 68-76), and the slope over 0.3 s still reads
    # the stride's rise as a time to contact of 0.6-0.8 s at frame 76, four frames after
    # the sum turned down (docs/model.md, ttc_falling_gate).
    stream, _ = render("crossing-walker", size=(256, 256), frames=80, fps=25.0, seed=2)
    path = tmp_path / "walker.mp4"
    write_video(path, stream, 25.0, (256, 256))
    shipped = load_params("forward-camera")
    assert shipped.ttc_falling_gate
    ungated = run(path, replace(shipped, ttc_falling_gate=False)).table
    assert np.flatnonzero(ungated["alarm"]).tolist() == [76]
    assert (np.diff(ungated["medulla_sum"][72:77]) < 0).all()
    assert not detect(path, shipped)["alarm"].any()


@pytest.mark.parametrize("fps", [25.0, 30.0])
def test_the_falling_gate_keeps_an_approach(fps: float) -> None:
    # A loom's sum rises to contact: every alarm the same, gate or not.
    shipped = load_params("forward-camera")
    loom = looming_frames(n=40, contact=36)
    gated = _run(AFVNNModel(shipped), loom, fps)["alarm"]
    ungated = _run(AFVNNModel(replace(shipped, ttc_falling_gate=False)), loom, fps)["alarm"]
    assert np.array_equal(gated, ungated)
    assert np.flatnonzero(gated)[0] <= 36 - 3
    assert not Params().ttc_falling_gate  # the paper's table leaves it off


def _zoom_burst(rates: tuple[float, ...], n: int = 40, start: int = 20,
                size: int = 128) -> list[np.ndarray]:
    """A still texture under sensor noise, zoomed about its centre by ``rates[k]`` on
    frame ``start + k``, then still again."""
    rng = np.random.default_rng(1)
    scene = cv2.GaussianBlur(texture(size, 0).astype(np.float32), (0, 0), 1.0)
    frames, scale = [], 1.0
    for t in range(n):
        if 0 <= t - start < len(rates):
            scale *= rates[t - start]
        zoom = cv2.getRotationMatrix2D((size / 2 - 0.5, size / 2 - 0.5), 0, scale)
        frame = cv2.warpAffine(scene, zoom, (size, size), borderMode=cv2.BORDER_REFLECT)
        frames.append(np.clip(frame + rng.normal(0, 2.0, frame.shape), 0, 255).astype(np.uint8))
    return frames


def test_the_collapse_gate_ends_the_alarm_with_the_motion() -> None:
    # A view zoomed over three frames, faster each (1, 2 and 4 %), then still: sum M rises
    # 50-fold over four steps, falls 6.6-fold in one (frame 25) and 5.9-fold in the next,
    # and the slope over 0.3 s still reads the rise as 0.3-0.5 s to contact on both. The
    # falling gate waits for four falls; the collapse gate refuses the first.
    burst = _zoom_burst((1.01, 1.02, 1.04))
    shipped = load_params("forward-camera")
    assert shipped.ttc_collapse_gate == 3.0
    ungated = replace(shipped, ttc_collapse_gate=0.0)
    without_gate = _run(AFVNNModel(ungated), burst, 30.0)
    assert np.flatnonzero(without_gate["alarm"]).tolist() == [24, 25, 26]
    falls = without_gate["medulla_sum"][24:26] / without_gate["medulla_sum"][25:27]
    assert (falls > 5).all()
    gated = _run(AFVNNModel(shipped), burst, 30.0)
    assert np.flatnonzero(gated["alarm"]).tolist() == [24]
    # A loom's sum rises to contact: the same alarms, gate or not.
    loom = looming_frames(n=40, contact=36)
    for fps in (25.0, 30.0):
        with_gate = _run(AFVNNModel(shipped), loom, fps)["alarm"]
        without = _run(AFVNNModel(ungated), loom, fps)["alarm"]
        assert np.array_equal(with_gate, without)
        assert np.flatnonzero(with_gate)[0] <= 36 - 3
    assert Params().ttc_collapse_gate == 0.0  # the paper's table leaves it off


def test_latest_change_skips_the_frames_the_clock_holds() -> None:
    g = GrowthRate(span=5, fps=30.0, floor=1e-12, batch=2)
    changes = []
    for value in (1.0, 2.0, 2.0, 2.0, 0.5, 0.5):
        g.step(np.array([value, 1.0]))
        changes.append(g.latest_change().tolist())
    # The held 2.0s repeat ln 2; a stream that never changed reads 0.
    assert np.allclose(changes, [[0, 0], [np.log(2), 0], [np.log(2), 0], [np.log(2), 0],
                                 [np.log(0.25), 0], [np.log(0.25), 0]])


def test_the_flicker_gate_refuses_a_brightness_step() -> None:
    # A still texture whose brightness steps every 10 frames: sum M jumps at each step,
    # and the log slope across the jump reads as an approach (here on frames 12-14).
    stream, _ = render("flicker", size=(128, 128), frames=40, fps=25.0, seed=0)
    flicker = list(stream)
    shipped = load_params("forward-camera")
    # The step makes sum M leap too, which the onset gate refuses as well: this is the
    # flicker gate alone.
    alone = replace(shipped, ttc_onset_gate=0.0)
    ungated = AFVNNModel(replace(alone, ttc_flicker_gate=0.0))
    assert _run(ungated, flicker, 25.0)["alarm"].any()
    assert not _run(AFVNNModel(alone), flicker, 25.0)["alarm"].any()
    assert not _run(AFVNNModel(shipped), flicker, 25.0)["alarm"].any()
    # An approach changes part of the view, not all of it: the same alarms, gate or not.
    loom = looming_frames(n=40, contact=36)
    with_gate = _run(AFVNNModel(shipped), loom, 25.0)["alarm"]
    assert np.array_equal(with_gate, _run(ungated, loom, 25.0)["alarm"])
    assert np.flatnonzero(with_gate)[0] <= 36 - 3


def test_largest_step_is_the_largest_rise_of_the_log_in_the_window() -> None:
    g = GrowthRate(span=3, fps=30.0, floor=1e-12)
    steps = []
    for value in (1.0, 20.0, 10.0, 30.0, 31.0):
        g.step(np.array([value]))
        steps.append(float(g.largest_step()[0]))
    # One value: no step yet. Then ln 20 while the rise 1 -> 20 is in the 3-frame window,
    # then ln 3 (10 -> 30) once it has left.
    assert steps[0] == 0.0
    assert np.allclose(steps[1:], [np.log(20), np.log(20), np.log(3), np.log(3)])


def test_the_onset_gate_refuses_an_object_entering_the_view(tmp_path: Path) -> None:
    # A large disc sweeping into a still textured view: its sum M leaps from the codec
    # noise to 50-100 times that in one step, and the log slope across the leap reads
    # as a time to contact of 0.2 s (frames 12-17). No approach grows 20-fold in one step
    # before its last frame.
    stream, _ = render("translation-near", size=(256, 256), frames=80, fps=30.0, seed=0)
    path = tmp_path / "entering.mp4"
    write_video(path, stream, 30.0, (256, 256))
    shipped = load_params("forward-camera")
    assert shipped.ttc_onset_gate == 20.0
    # The entry's activity leaps to the edge, which the leaving and entering gates refuse
    # as well: this is the onset gate alone.
    alone = replace(shipped, ttc_leaving_gate=0.0, ttc_entering_gate=0.0)
    ungated = replace(alone, ttc_onset_gate=0.0)
    assert np.flatnonzero(detect(path, ungated)["alarm"]).tolist() == [12, 13, 14, 15, 16, 17]
    assert not detect(path, alone)["alarm"].any()
    assert not detect(path, shipped)["alarm"].any()
    # An approach's sum grows smoothly: the same alarms, gate or not.
    loom = looming_frames(n=40, contact=36)
    with_gate = _run(AFVNNModel(alone), loom, 25.0)["alarm"]
    assert np.array_equal(with_gate, _run(AFVNNModel(ungated), loom, 25.0)["alarm"])
    assert np.flatnonzero(with_gate)[0] <= 36 - 3


def _layout_change(before: np.ndarray, now: np.ndarray) -> float:
    grid = (region_means(f[None], LAYOUT_GRID) for f in (now, before))
    return float(layout_change(*grid)[0])


def test_layout_change_tells_a_cut_from_motion_within_a_shot() -> None:
    scene, other = texture(128, 1), texture(128, 2)
    assert _layout_change(scene, other) > 0.7  # a cut to another scene
    assert _layout_change(scene, np.roll(scene, 1, axis=1)) < 0.1  # a pan of 1 px
    brighter = np.clip(scene.astype(np.int64) + 40, 0, 255).astype(np.uint8)
    assert _layout_change(scene, brighter) == 0.0  # the flicker gate's, not this one's
    # A small disc jumping 3 px over uniform gray is most of that view's layout; the
    # contrast floor keeps it from reading as a new scene.
    dot, moved = np.full((2, 128, 128), 200, np.uint8)
    cv2.circle(dot, (64, 64), 4, 0, -1)
    cv2.circle(moved, (67, 64), 4, 0, -1)
    assert _layout_change(dot, moved) < 0.2


def test_the_cut_gate_refuses_an_approach_begun_across_a_cut() -> None:
    # A far object drifting across a still view, then a cut to a pan over another texture:
    # every cell's motion jumps at once, and the log slope across the jump reads as a time
    # to contact of about 0.2 s, 2-8 frames after the cut.
    def shot(name: str, seed: int) -> list[np.ndarray]:
        return list(render(name, size=(128, 128), frames=45, fps=30.0, seed=seed)[0])
    frames = shot("translation-far", 1) + shot("pan", 2)
    shipped = load_params("forward-camera")
    assert shipped.ttc_cut_gate == 0.4
    assert _layout_change(frames[44], frames[45]) > shipped.ttc_cut_gate
    ungated = _run(AFVNNModel(replace(shipped, ttc_cut_gate=0.0)), frames, 30.0)["alarm"]
    assert np.flatnonzero(ungated).tolist() == [47, 50, 51, 52, 53]
    assert not _run(AFVNNModel(shipped), frames, 30.0)["alarm"].any()


def test_an_approach_goes_on_across_its_own_last_frames() -> None:
    # In its last frames an approaching disc changes the view's layout as much as a cut;
    # the gate refuses only a cue that begins across one, so the alarm begun earlier holds.
    loom = looming_frames(n=40, contact=36)
    shipped = load_params("forward-camera")
    with_gate = _run(AFVNNModel(shipped), loom, 25.0)["alarm"]
    ungated = _run(AFVNNModel(replace(shipped, ttc_cut_gate=0.0)), loom, 25.0)["alarm"]
    assert np.array_equal(with_gate, ungated)
    assert with_gate[33:40].all() and _layout_change(loom[33], loom[34]) > shipped.ttc_cut_gate
    assert np.flatnonzero(with_gate)[0] <= 36 - 3


def test_persistence_refused_its_start_waits_for_a_frame_it_may_begin_on() -> None:
    p = Persistence(span=2)
    allowed = [False, False, True, False, False]
    got = [bool(p.step(np.array([True]), start=np.array([ok]))[0]) for ok in allowed]
    # The run begins on the third frame, the first it may begin on, and then goes on.
    assert got == [False, False, False, True, True]
    assert not p.step(np.array([False]), start=np.array([True]))[0]
    assert not p.step(np.array([True]), start=np.array([False]))[0]  # lapsed: must begin anew


def test_the_expansion_window_carries_the_gate_over_a_one_step_dip() -> None:
    # A ball rolling toward a low camera, at 60 fps: as its image crosses the direction
    # blocks' tiling, one network step's expansion index dips below 0 five frames before
    # contact and resets the persistence, so the cue alarms only after contact. The
    # index averaged over 0.1 s stays positive, and the alarm comes 5 frames early.
    stream, regions = render("ttc-ground", size=(320, 240), frames=180, fps=60.0, seed=3)
    frames = _at_retina_size(stream)
    (start, contact), = regions
    # The whole view's cue alone: the block cue has an expansion gate of its own. And the
    # whole 0.1 s of persistence: ttc_persist_share would shorten the wait after the reset.
    shipped = replace(load_params("forward-camera"), ttc_local_threshold=0.0,
                      ttc_persist_share=0.0)
    assert shipped.ttc_expansion_window == 0.1
    one_frame = _run(AFVNNModel(replace(shipped, ttc_expansion_window=0.0)), frames, 60.0)
    assert not one_frame["alarm"][:contact + 1].any()
    assert (one_frame["expansion_index"][start:contact] < 0).any()
    first = np.flatnonzero(_run(AFVNNModel(shipped), frames, 60.0)["alarm"])[0]
    assert start - 10 <= first <= contact - 3


def test_the_floor_and_level_let_a_small_disc_warn_a_frame_earlier(tmp_path: Path) -> None:
    # benchmarks/approach_sensitivity.sh's default disc, encoded as a user's file would be:
    # its sum M rises out of the codec noise (~0.001) about 8 frames before contact. A floor
    # at that noise flattened the log's first rise and a level at 10x it held the cue back,
    # so the alarm came 3 frames before contact; the shipped 0.0003 and 0.005 give 4.
    stream, regions = render("ttc-looming", size=(320, 240), frames=90, fps=30.0, seed=11)
    path = tmp_path / "disc.mp4"
    write_video(path, stream, 30.0, (320, 240))
    (start, contact), = regions
    shipped = load_params("forward-camera")
    assert (shipped.growth_floor, shipped.ttc_min_level) == (0.0003, 0.005)
    whole_view = replace(shipped, ttc_local_threshold=0.0)  # the whole view's cue alone

    def warning(params: Params) -> int:
        alarm = detect(path, params)["alarm"].to_numpy()
        return contact - (start - 10 + int(np.flatnonzero(alarm[start - 10:contact + 1])[0]))

    assert warning(replace(whole_view, growth_floor=0.001, ttc_min_level=0.01)) == 3
    assert warning(whole_view) == 4
    # The disc's own block, with 1/16 of the texture's noise, rises a frame earlier still.
    assert warning(shipped) == 5


def test_new_options_change_nothing_while_off() -> None:
    frames = looming_frames(n=40, contact=36)
    base = _run(AFVNNModel(Params()), frames, 25.0)
    # Every cue parameter moved, but alarm_rule is the paper's: same records, same columns.
    moved = Params(ttc_threshold=5.0, ttc_exponent=1.0, growth_window=1.0, growth_floor=1.0,
                   ttc_min_level=0.0, ttc_expansion_gate=-1.0, ttc_persist=0.0, ttc_border_gate=0.3,
                   ttc_flicker_gate=0.1, ttc_onset_gate=2.0, ttc_cut_gate=0.05,
                   ttc_expansion_window=0.5, ttc_persist_steps=3, ttc_persist_share=0.5,
                   reference_fps=60.0,
                   network_rate="reference", ttc_local_threshold=0.5,
                   ttc_local_expansion_gate=0.0, ttc_local_radius=3.0)
    other = _run(AFVNNModel(moved), frames, 25.0)
    assert AFVNNModel(moved).debug_columns == AFVNNModel(Params()).debug_columns
    assert base.keys() == other.keys()
    for key in base:
        assert np.array_equal(base[key], other[key]), key
    # windows 'seconds' at the reference rate is windows 'frames'.
    secs = _run(AFVNNModel(Params(windows="seconds", reference_fps=25.0)), frames, 25.0)
    for key in base:
        assert np.array_equal(base[key], secs[key]), key


def test_windows_in_seconds_rescale_l_S_p_N_p_to_the_video() -> None:
    m = AFVNNModel(Params(windows="seconds", reference_fps=30.0))
    m.set_frame_rate(60.0)
    # Eq. (16) sums S_p + 1 frames; at twice the rate S_p = 16 and N_p = 10.
    assert m.window.window.shape[0] == 2 * 8 + 1
    assert m.window.N_p == 10
    m.set_frame_rate(None)  # no fps: counted at reference_fps, as the paper
    assert m.window.window.shape[0] == 8 + 1 and m.window.N_p == 5


REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(("video", "start", "contact"), [("car_approach.mp4", 46, 71),
                                                         ("looming_disc.mp4", 46, 71)])
def test_forward_camera_config_warns_before_contact(video: str, start: int,
                                                     contact: int) -> None:
    # A hit as docs/evaluation.md scores it (from 10 frames before the labelled region),
    # at least 3 frames before contact.
    params = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    assert params.alarm_rule == "time-to-contact"
    df = detect(REPO / "sample_videos" / video, params)
    first = df.index[df["alarm"] == 1]
    assert len(first) and start - 10 <= df["frame"][first[0]] <= contact - 3


@pytest.mark.parametrize("video", ["receding.mp4", "static_noise.mp4"])
def test_forward_camera_config_is_quiet_on_receding_and_static(video: str) -> None:
    shipped = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    df = run(REPO / "sample_videos" / video, shipped).table
    assert len(df) > 50 and not df["alarm"].any()
    # Nothing looms, so no block's time to contact comes near the block cue's threshold.
    ttc = df["block_time_to_contact"].to_numpy()
    assert np.all(np.isfinite(ttc)) and np.all(ttc > shipped.ttc_local_threshold)


@pytest.mark.parametrize(("video", "contact"), [("car_approach.mp4", 71),
                                              ("ground_approach.mp4", 71),
                                              ("receding.mp4", None), ("static_noise.mp4", None)])
def test_forward_camera_at_half_the_frame_rate(video: str, contact: int | None,
                                               tmp_path: Path) -> None:
    # The 25 fps samples thinned to 12.5 fps: below retina_pool_below_fps, so the shipped
    # table runs a 64 x 64 retina (16 x 16 medulla cells, 5 direction blocks).
    params = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    clip = load_frames(REPO / "sample_videos" / video, cache_dir=tmp_path)  # not the user's
    assert clip.fps is not None and clip.fps / 2 < params.retina_pool_below_fps
    df = run(clip.frames[::2], params, fps=clip.fps / 2).table
    alarms = 2 * np.flatnonzero(df["alarm"].to_numpy())  # in the original's frames
    assert np.all(np.isfinite(df["block_time_to_contact"]))
    if contact is None:
        assert len(df) == 40 and len(alarms) == 0
    else:
        assert len(alarms) and contact - 20 <= alarms[0] <= contact - 6  # >= 3 of its frames


def test_the_pooled_retina_is_a_64_retina_fed_the_2x2_means() -> None:
    frames = looming_frames(n=40, contact=36)
    shipped = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    assert shipped.retina_pool_below_fps == 28.0
    pooled = _run(AFVNNModel(shipped), frames, 15.0)
    # By hand: the mean of each 2 x 2 pixels, into a model built at 64 x 64 without pooling,
    # whose growth floor is the table's per cell (a quarter of the cells, a quarter of the
    # sum).
    means = [f.reshape(64, 2, 64, 2).mean(axis=(1, 3)) for f in frames]
    small = replace(shipped, width=64, height=64, retina_pool_below_fps=0.0,
                    growth_floor=shipped.growth_floor / 4)
    by_hand = _run(AFVNNModel(small), means, 15.0)
    # The record says which retina ran, where it may pool; the rest is the 64 x 64 model's.
    assert np.all(pooled.pop("retina_pool") == 2) and "retina_pool" not in by_hand
    assert pooled.keys() == by_hand.keys()
    for key in pooled:
        assert np.array_equal(pooled[key], by_hand[key]), key
    assert pooled["alarm"].any()  # the looming disc is still seen
    assert np.all(_run(AFVNNModel(shipped), frames, 25.0)["retina_pool"] == 2)  # PAL's rate
    # At 28 fps and above (NTSC's 29.97) the retina is the full one: exactly the table
    # without the option.
    full = replace(shipped, retina_pool_below_fps=0.0)
    for fps in (28.0, 29.97, 30.0):
        on, off = _run(AFVNNModel(shipped), frames, fps), _run(AFVNNModel(full), frames, fps)
        assert np.all(on.pop("retina_pool") == 1)
        assert on.keys() == off.keys()
        for key in on:
            assert np.array_equal(on[key], off[key]), (fps, key)
    assert not np.array_equal(pooled["medulla_sum"], _run(AFVNNModel(full), frames, 15.0)[
        "medulla_sum"])


@pytest.mark.parametrize("seed", [1, 2])
def test_an_object_entering_a_still_view_at_25_fps_is_no_approach(seed: int) -> None:
    # forward-camera pools the retina at 25 fps. Its floor is per cell, so the sum's leap
    # as the object sweeps in stays an onset (ttc_onset_gate); with the full retina's floor
    # over a quarter of the cells the leap read 18-fold, under the gate's 20, and the
    # entry alarmed on frames 11-15.
    stream, regions = render("translation-near", size=(256, 256), frames=80, fps=25.0,
                             seed=seed)
    assert regions == []
    table = run(np.stack(list(stream)), load_params("forward-camera"), fps=25.0).table
    assert np.all(table["retina_pool"] == 2)
    assert table["medulla_sum"].max() > 0.05 and not table["alarm"].any()


def test_repeated_content_pools_the_retina_once_its_step_rate_is_known() -> None:
    # 15 fps content in a 30 fps file (each frame twice): the network steps at 15 fps.
    # Sensor noise makes every new frame differ from the last by more than repeat_threshold.
    rng = np.random.default_rng(0)
    frames = [np.clip(f + rng.normal(0, 3, f.shape), 0, 255).astype(np.uint8)
              for f in looming_frames(n=60, contact=56)]
    doubled = [frames[i // 2] for i in range(len(frames))]
    steps = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    assert steps.retina_pool_rate == "steps"
    by_fps = replace(steps, retina_pool_rate="fps")
    on = AFVNNModel(steps)
    on.set_frame_rate(30.0)
    pools = [int(on.step(f[None])["retina_pool"][0]) for f in doubled]
    # 8 gaps of 2 frames after the first step: pooled from frame 16 on, not before.
    assert pools == [1] * 16 + [2] * 44 and on.pool == 2
    got = _run(AFVNNModel(steps), doubled, 30.0)
    full = _run(AFVNNModel(by_fps), doubled, 30.0)  # the file's 30 fps: never pooled
    pooled = _run(AFVNNModel(by_fps, pool=2), doubled, 30.0)
    for key in got:
        # Until then the full retina's records; from then on the pooled twin's, whose
        # state followed the stream from its first frame.
        assert np.array_equal(got[key][:16], full[key][:16]), key
        assert np.array_equal(got[key][16:], pooled[key][16:]), key
    assert not np.array_equal(full["medulla_sum"][16:], pooled["medulla_sum"][16:])
    # Content at the file's own rate steps at 30 fps: exactly the table without the option.
    same, before = _run(AFVNNModel(steps), frames, 30.0), _run(AFVNNModel(by_fps), frames, 30.0)
    for key in same:
        assert np.array_equal(same[key], before[key]), key


def test_step_rate_counts_the_gaps_of_motion_not_of_stillness() -> None:
    still = np.zeros((1, 8, 8), np.uint8)
    clock = NetworkClock(every=1, repeat_threshold=0.5, fps=30.0)
    # A still stretch of 10 frames (a gap of 11 > 0.15 s), then new content every 3 frames.
    stream = [still] * 11 + [np.full((1, 8, 8), 9 * (1 + i // 3), np.uint8) for i in range(30)]
    for frame in stream[:-6]:
        clock.ticks(frame)
    assert clock.step_rate() is None  # 7 gaps of motion so far
    for frame in stream[-6:]:
        clock.ticks(frame)
    assert clock.step_rate() == 10.0
    # A scene that changes by 0.15 gray levels a frame steps every 2nd frame, but its change
    # creeps past the threshold (0.3, not 5 x 0.2): slow content at the file's rate.
    offsets = np.random.default_rng(0).random((1, 100, 100))
    creeping = NetworkClock(every=1, repeat_threshold=0.2, fps=30.0)
    ticks = [creeping.ticks(np.floor(0.15 * i + offsets).astype(np.uint8)) for i in range(20)]
    assert ticks[:5] == [True, False, True, False, True]
    assert creeping.step_rate() == 30.0
    # At 60 fps on the reference clock (every 2nd frame) the network steps at 30.
    fast = NetworkClock(every=2, repeat_threshold=0.0, fps=60.0)
    for i in range(20):
        fast.ticks(np.full((1, 8, 8), i, np.uint8))
    assert fast.step_rate() == 30.0


def test_network_clock_steps_every_kth_frame_and_skips_repeats() -> None:
    a = np.zeros((1, 8, 8), np.uint8)
    b = np.full((1, 8, 8), 9, np.uint8)
    clock = NetworkClock(every=1, repeat_threshold=0.5)
    # A repeat of the last frame the network saw is skipped, a change is not.
    assert [clock.ticks(f) for f in (a, a, b, b, a)] == [True, False, True, False, True]
    off = NetworkClock(every=1, repeat_threshold=0.0)
    assert all(off.ticks(a) for _ in range(4))


def test_reference_rate_makes_60_fps_read_as_30() -> None:
    frames = looming_frames(n=40, contact=36)
    doubled = [f for f in frames for _ in (0, 1)]
    P = Params(alarm_rule="time-to-contact", network_rate="reference", reference_fps=30.0)
    at30 = _run(AFVNNModel(P), frames, 30.0)
    at60 = _run(AFVNNModel(P), doubled, 60.0)
    # Every other 60 fps frame is the 30 fps frame: the network's output is the same.
    assert np.allclose(at60["medulla_sum"][::2], at30["medulla_sum"])
    assert np.array_equal(at60["medulla_sum"][1::2], at60["medulla_sum"][::2])


def _jittering_disc(seed: int, fps: float = 60.0, w: int = 320, h: int = 240,
                    n: int = 120) -> list[np.ndarray]:
    """A dark disc on uniform gray, its position new every frame (std 0.005 of the width),
    not approaching; sensor noise of std 2, which mp4v removes."""
    rng = np.random.default_rng([seed, round(fps)])
    frames = []
    for _ in range(n):
        dx, dy = rng.normal(0.0, 0.005 * w, 2)
        mask = np.zeros((h, w), np.uint8)
        cv2.circle(mask, (round((w / 2 + dx) * 16), round((h / 2 + dy) * 16)),
                   round(0.05 * w * 16), 255, -1, cv2.LINE_AA, 4)
        alpha = mask.astype(np.float32) / 255.0
        image = 200.0 * (1.0 - alpha) + 2.0 * rng.standard_normal((h, w), dtype=np.float32)
        frames.append(np.clip(np.rint(image), 0, 255).astype(np.uint8))
    return frames


def test_persist_steps_quiets_a_jittering_disc_the_clock_holds(tmp_path: Path) -> None:
    # On clean footage repeat_threshold skips frames until the change adds up, so the
    # time-to-contact cue held for 0.1 s of frames can rest on one measurement. Two draws
    # where that alarms (benchmarks/independent_stimuli.py measures the rate: 3 of 10
    # seeds at 60 fps, none with the steps asked for).
    shipped = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    assert shipped.ttc_persist_steps == 2
    for seed in (1, 7):
        path = tmp_path / f"jitter{seed}.mp4"
        write_video(path, _jittering_disc(seed), 60.0, (320, 240))
        assert detect(path, replace(shipped, ttc_persist_steps=0))["alarm"].any(), seed
        assert not detect(path, shipped)["alarm"].any(), seed


def test_persist_steps_change_nothing_where_every_frame_steps() -> None:
    # Sensor noise changes every frame by more than repeat_threshold: no frame is held.
    rng = np.random.default_rng(1)
    frames = [np.clip(f + rng.normal(0, 3, f.shape), 0, 255).astype(np.uint8)
              for f in looming_frames(n=60, contact=56)]
    shipped = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    on = _run(AFVNNModel(shipped), frames, 30.0)
    off = _run(AFVNNModel(replace(shipped, ttc_persist_steps=0)), frames, 30.0)
    assert on["alarm"].any()
    for key in on:
        assert np.array_equal(on[key], off[key]), key


def test_persist_share_warns_the_suites_shaken_disc_three_frames_early(tmp_path: Path) -> None:
    # The approach suite's ttc_disc_jitter at 30 fps (seed 1): the cue holds from 4 frames
    # before contact, so 0.1 s of it (3 frames) alarms 2 frames before; its time to contact
    # reads under 0.27 s by then, a quarter of which is 2 frames: 3 frames before.
    stream, regions = render("ttc-looming", size=(320, 240), frames=90, fps=30.0, seed=1,
                             shake=0.008)
    path = tmp_path / "jitter.mp4"
    write_video(path, stream, 30.0, (320, 240))
    (start, contact), = regions
    shipped = load_params("forward-camera")
    assert shipped.ttc_persist_share == 0.25

    def warning(params: Params) -> int:
        alarm = detect(path, params)["alarm"].to_numpy()
        return contact - (start - 10 + int(np.flatnonzero(alarm[start - 10:contact + 1])[0]))

    assert warning(replace(shipped, ttc_persist_share=0.0)) == 2
    assert warning(shipped) == 3


def test_repeated_frames_hold_the_network() -> None:
    frames = looming_frames(n=40, contact=36)
    repeated = [f for f in frames for _ in (0, 1)]
    P = Params(alarm_rule="time-to-contact", repeat_threshold=0.2)
    once = _run(AFVNNModel(P), frames, 30.0)
    twice = _run(AFVNNModel(P), repeated, 60.0)
    assert np.allclose(twice["medulla_sum"][::2], once["medulla_sum"])


def _coarse_corners(R: int, S: int) -> list[tuple[int, int]]:
    """Top-left cells of the 16x16 coarse blocks, one every 8 cells, row-major."""
    return [(r, c) for r in range(0, R - 15, 8) for c in range(0, S - 15, 8)]


def _direct_local_expansion(m2: np.ndarray, M: np.ndarray, radius: float,
                            coarse: bool = False) -> np.ndarray:
    """local_expansion by its definition, one block and one cell at a time."""
    R, S = M.shape
    out = []
    blocks = ([(r + 8, c + 8) for r, c in _coarse_corners(R, S)] if coarse
              else block_centres(R, S))
    half = 8 if coarse else 4
    for r0, c0 in blocks:
        cells = [(r, c) for r in range(int(r0) - half, int(r0) + half)
                 for c in range(int(c0) - half, int(c0) + half)]
        mass = sum(M[r, c] for r, c in cells)
        if mass == 0:
            out.append(0.0)
            continue
        cy = sum(M[r, c] * r for r, c in cells) / mass
        cx = sum(M[r, c] * c for r, c in cells) / mass
        radial = size = 0.0
        for r in range(R):
            for c in range(S):
                dx, dy = c - cx, cy - r
                if abs(dx) <= radius and abs(dy) <= radius:
                    dist = np.hypot(dx, dy) or 1.0
                    radial += (m2[0, r, c] * dx + m2[1, r, c] * dy) / dist
                    size += np.hypot(m2[0, r, c], m2[1, r, c])
        out.append(radial / size if size > 0 else 0.0)
    return np.array(out)


def test_local_expansion_is_its_definition() -> None:
    rng = np.random.default_rng(5)
    M = rng.random((2, 32, 32))
    M[1, :, :12] = 0.0  # silent blocks give 0
    m2 = rng.standard_normal((2, 2, 32, 32))
    got = local_expansion(m2, M, 4.5)
    for i in range(2):
        assert np.allclose(got[i], _direct_local_expansion(m2[i], M[i], 4.5), atol=1e-12)
    assert got[1, 0] == 0.0 and np.all(np.abs(got) <= 1.0)


def test_coarse_blocks_are_their_definition() -> None:
    rng = np.random.default_rng(6)
    M = rng.random((2, 32, 48))
    M[1, :, :20] = 0.0
    m2 = rng.standard_normal((2, 2, 32, 48))
    corners = _coarse_corners(32, 48)
    assert coarse_block_count(32, 48) == len(corners) == 3 * 5
    sums = coarse_block_sums(M)
    assert sums.shape == (2, 15)
    for k, (r, c) in enumerate(corners):
        assert np.isclose(sums[0, k], M[0, r:r + 16, c:c + 16].sum())
    got = local_expansion(m2, M, 9.0, coarse=True)
    for i in range(2):
        assert np.allclose(got[i], _direct_local_expansion(m2[i], M[i], 9.0, coarse=True),
                           atol=1e-12)
    assert got[1, 0] == 0.0 and np.all(np.abs(got) <= 1.0)


def test_local_expansion_reads_a_translation_as_neither_way() -> None:
    M = np.zeros((1, 32, 32))
    M[0, 14:18, 14:18] = 1.0  # centred on the middle offset block's centre
    right = np.zeros((1, 2, 32, 32))
    right[0, 0] = 1.0  # every cell moving right
    assert abs(local_expansion(right, M, 6)[0, 20]) < 1e-12


def _street_obstacle(tmp_path: Path) -> tuple[Path, int, int]:
    # The approach suite's ego_obstacle at 30 fps: a pedestrian-sized box ahead of a camera
    # moving at 12 m/s, closing at 15 m/s.
    stream, regions = render("ego-approach", size=(320, 240), frames=90, fps=30.0, seed=4)
    path = tmp_path / "ego_obstacle.mp4"
    write_video(path, stream, 30.0, (320, 240))
    (start, contact), = regions
    return path, start, contact


def test_the_block_cue_warns_the_obstacle_ahead_of_a_moving_camera(tmp_path: Path) -> None:
    # The street's own sum M halves while the obstacle grows, so the whole view's slope
    # stays flat until contact (docs/evaluation.md); the obstacle's block grows, and the
    # directions around it point outward.
    path, start, contact = _street_obstacle(tmp_path)
    # The block cue apart from the surface and patch cues (rounds 24 and 27), which also
    # read the obstacle: once it fills the view's lower quadrants, or a patch.
    surface_on = load_params("forward-camera")
    shipped = replace(surface_on, ttc_surface_threshold=0.0, ttc_patch_threshold=0.0)
    assert shipped.ttc_local_threshold == 0.5

    def warning(params: Params) -> int | None:
        alarm = detect(path, params)["alarm"].to_numpy()
        hits = np.flatnonzero(alarm[start - 10:contact + 1])
        return None if len(hits) == 0 else contact - (start - 10 + int(hits[0]))

    # Without the block cue the whole view's cue alarms only at contact, where the obstacle
    # fills the view: a change of layout that ttc_cut_gate refuses to let a cue begin on.
    alone = replace(shipped, ttc_local_threshold=0.0)
    assert warning(replace(alone, ttc_cut_gate=0.0)) == 0
    assert warning(alone) is None
    assert warning(shipped) >= 3
    assert (warning(surface_on) or 0) >= warning(shipped)


def test_the_block_cue_changes_nothing_while_off() -> None:
    frames = looming_frames(n=40, contact=36)
    off = replace(load_params("forward-camera"), ttc_local_threshold=0.0)
    moved = replace(off, ttc_local_expansion_gate=-0.5, ttc_local_radius=2.0)
    a, b = _run(AFVNNModel(off), frames, 25.0), _run(AFVNNModel(moved), frames, 25.0)
    assert "block_time_to_contact" not in a
    assert AFVNNModel(off).debug_columns == AFVNNModel(moved).debug_columns
    for key in a:
        assert np.array_equal(a[key], b[key]), key


def test_coarse_blocks_warn_a_stopped_car_ahead_earlier(tmp_path: Path) -> None:
    # The approach suite's ego_stopped_car: the car straight ahead images where four 8x8
    # blocks meet, and outgrows the central offset block while the street's flow keeps the
    # whole view's slope long (docs/model.md, "Coarse blocks").
    stream, regions = render("ego-approach", size=(320, 240), frames=90, fps=30.0, seed=1,
                             speed=10, object_speed=0, object_size=0.9, object_height=1.5)
    path = tmp_path / "stopped_car.mp4"
    write_video(path, stream, 30.0, (320, 240))
    (start, contact), = regions
    # The coarse blocks apart from the surface and patch cues (rounds 24 and 27), which
    # warn the car too.
    surface_on = load_params("forward-camera")
    shipped = replace(surface_on, ttc_surface_threshold=0.0, ttc_patch_threshold=0.0)
    assert shipped.ttc_coarse_blocks

    def warning(params: Params) -> int | None:
        alarm = detect(path, params)["alarm"].to_numpy()
        hits = np.flatnonzero(alarm[start - 10:contact + 1])
        return None if len(hits) == 0 else contact - (start - 10 + int(hits[0]))

    assert warning(replace(shipped, ttc_coarse_blocks=False)) == 3
    assert (warning(shipped) or 0) >= 5
    assert (warning(surface_on) or 0) >= (warning(shipped) or 0)


def test_coarse_blocks_change_nothing_while_off_or_on_a_pooled_retina() -> None:
    frames = looming_frames(n=40, contact=36)
    shipped = load_params("forward-camera")
    for base in (replace(shipped, ttc_local_threshold=0.0), replace(shipped, width=64, height=64),
                 replace(shipped, alarm_rule="direction-and-spikes", ttc_local_threshold=0.0)):
        off = replace(base, ttc_coarse_blocks=False)
        sized = [cv2.resize(f, (base.width, base.height), interpolation=cv2.INTER_AREA)
                 for f in frames]
        a = _run(AFVNNModel(off), sized, 30.0)
        b = _run(AFVNNModel(replace(off, ttc_coarse_blocks=True)), sized, 30.0)
        assert a.keys() == b.keys()
        for key in a:
            assert np.array_equal(a[key], b[key]), key
    # Pooled below 28 fps, a 16x16 medulla: its 8x8 blocks are the coarse blocks' size.
    pooled = _run(AFVNNModel(shipped), frames, 20.0)
    pooled_off = _run(AFVNNModel(replace(shipped, ttc_coarse_blocks=False)), frames, 20.0)
    for key in pooled:
        assert np.array_equal(pooled[key], pooled_off[key]), key


def test_coarse_blocks_are_silent_and_finite_on_a_static_scene() -> None:
    still = [texture(128, 2)] * 30
    out = _run(AFVNNModel(load_params("forward-camera")), still, 30.0)
    assert not out["alarm"].any()
    assert np.all(np.isfinite(out["block_time_to_contact"]))
    assert np.all(out["block_time_to_contact"] == NO_CONTACT)


def _block_alarms(onset: float, sums: list[float]) -> np.ndarray:
    """The block cue's alarms as the top-left 8 x 8 medulla cells hold ``sums`` in turn."""
    cue = BlockLooming(span=9, fps=30.0, floor=1e-4, level=1e-3, threshold=0.8,
                       exponent=3.5, gate=-0.5, radius=6.0, expansion_frames=3,
                       persist_frames=3, persist_steps=0, persist_share=0.0, batch=1,
                       blocks=len(block_centres(32, 32)), onset=onset)
    # No directions at all: every block's expansion index is 0, over the gate of -0.5.
    m2 = np.zeros((1, 2, 32, 32))
    alarms = []
    for total in sums:
        M = np.zeros((1, 32, 32))
        M[0, :8, :8] = total / 64
        alarms.append(cue.step(M, m2, True, np.array([True]))[0][0])
    return np.array(alarms)


def test_the_block_onset_gate_refuses_a_block_whose_sum_leaps() -> None:
    # A vehicle driving into a block: its sum leaps 500-fold in one step, then barely
    # grows. Across the leap the slope reads contact in a few frames; the gate refuses
    # the block until the leap has left the 9-frame window, and then the sum's 2 % a
    # step is 3.5 / (30 ln 1.02) = 5.9 s from contact.
    leap = [1e-4] * 10 + [0.05 * 1.02 ** k for k in range(20)]
    assert _block_alarms(0.0, leap).any()
    assert not _block_alarms(20.0, leap).any()
    # An approach's sum grows 1.3-fold a step (3.5 / (30 ln 1.3) = 0.44 s): both alarm.
    approach = [1e-3 * 1.3 ** k for k in range(30)]
    assert _block_alarms(0.0, approach).any()
    assert np.array_equal(_block_alarms(20.0, approach), _block_alarms(0.0, approach))
