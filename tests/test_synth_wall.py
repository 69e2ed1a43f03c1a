"""A camera flying into a textured wall (``wall-*`` scenarios and ``--suite wall``)."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from afvnn_cli import pipeline
from afvnn_cli.cli.main import cli
from afvnn_cli.labels import read_labels
from afvnn_cli.params import load_params
from afvnn_cli.synth import render
from afvnn_cli.synth.suite import suite
from afvnn_cli.synth.writer import write_video

CLEAN = {"size": (96, 64), "fps": 30.0, "noise": 0.0}


def frames_of(name: str, **kwargs: object) -> list[np.ndarray]:
    stream, _ = render(name, **kwargs)
    return list(stream)


def zoomed(frame: np.ndarray, scale: float, focus: tuple[float, float]) -> np.ndarray:
    """``frame`` magnified ``scale`` times about ``focus`` (pixels)."""
    fx, fy = focus
    m = np.float32([[scale, 0, fx * (1 - scale)], [0, scale, fy * (1 - scale)]])
    return cv2.warpAffine(frame.astype(np.float32), m, frame.shape[::-1],
                          flags=cv2.INTER_LINEAR)


def likeness(a: np.ndarray, b: np.ndarray) -> float:
    """Correlation of the blurred middles of two frames (detail finer than the blur aside)."""
    a, b = (cv2.GaussianBlur(x.astype(np.float32), (0, 0), 2.0)[16:-16, 24:-24].ravel()
            for x in (a, b))
    return float(np.corrcoef(a, b)[0, 1])


@pytest.mark.parametrize("focus", [(0.5, 0.5), (0.3, 0.4)])
def test_the_view_is_the_first_scaled_by_contact_over_time_to_contact_about_the_focus(
        focus: tuple[float, float]) -> None:
    frames = frames_of("wall-approach", frames=30, contact_s=1.0, focus_x=focus[0],
                       focus_y=focus[1], **CLEAN)
    centre = (focus[0] * 95, focus[1] * 63)
    n, true_scale = 15, 1.0 / (1.0 - 15 / 30)  # tau 0.5 s of 1 s: twice the size
    right = likeness(frames[n], zoomed(frames[0], true_scale, centre))
    assert right > 0.95
    for wrong in (true_scale * 0.75, true_scale * 1.33):
        assert likeness(frames[n], zoomed(frames[0], wrong, centre)) < right - 0.1
    # about another point the same scale does not fit
    assert likeness(frames[n], zoomed(frames[0], true_scale, (centre[0] + 12, centre[1]))) \
        < right - 0.1


def test_the_label_is_the_last_seconds_before_contact_at_any_rate() -> None:
    for fps, region in ((30.0, (72, 80)), (60.0, (144, 161))):
        _, regions = render("wall-approach", size=(32, 32), frames=round(3 * fps), fps=fps)
        assert regions == [region]  # contact at 2.7 s, 0.3 s labelled
    _, regions = render("wall-approach", size=(32, 32), frames=30, fps=10.0, contact_s=2.0,
                        label_s=0.5)
    assert regions == [(15, 19)]


def test_from_contact_on_the_lens_sees_the_wall_mean_and_before_it_the_texture() -> None:
    frames = frames_of("wall-approach", frames=12, contact_s=0.3, wall_level=90.0, **CLEAN)
    assert all(f.std() > 20 for f in frames[:9])  # wall_contrast 40 at frame 0
    assert all((f == 90).all() for f in frames[9:])


def test_the_wall_receding_ends_on_the_view_an_approach_starts_from() -> None:
    receding = frames_of("wall-recede", frames=10, seed=5, **CLEAN)
    approach = frames_of("wall-approach", frames=10, seed=5, **CLEAN)
    np.testing.assert_array_equal(receding[-1], approach[0])
    # and it shrinks: each frame is the next one magnified (start_s 0.1 s: 1.33x, then less)
    right = likeness(receding[0], zoomed(receding[1], 4 / 3, (47.5, 31.5)))
    assert right > 0.95
    assert likeness(receding[0], receding[1]) < right - 0.1


def test_the_panned_wall_slides_by_its_speed() -> None:
    # 1.875 of the 64 px side a second at 30 fps: 4 px a frame, to the left
    frames = frames_of("wall-pan", frames=3, pan_speed=1.875, **CLEAN)
    for a, b in itertools.pairwise(frames):
        assert np.abs(b[:, :-4].astype(int) - a[:, 4:]).max() <= 1
        assert np.abs(b.astype(int) - a).mean() > 5


def test_the_suite_is_two_approaches_and_two_negatives_at_each_rate() -> None:
    stems = [e.stem for e in suite("wall")]
    assert stems == [f"{k}_{r}fps" for k in ("wall", "wall_oblique", "wall_recede",
                                             "wall_pan") for r in (30, 60)]
    assert [e.stem for e in suite("wall", fps=25.0)] == [
        "wall_25fps", "wall_oblique_25fps", "wall_recede_25fps", "wall_pan_25fps"]
    assert all(e.size == (320, 240) and e.frames == 3 * e.fps for e in suite("wall"))
    assert "wall" not in {e.scenario.split("-")[0] for e in suite("all")}


def test_cli_renders_the_wall_suite_at_a_rate_with_its_labels(tmp_path: Path) -> None:
    out = tmp_path / "walls"
    result = CliRunner().invoke(cli, ["synth", str(out), "--suite", "wall", "--fps", "10",
                                      "--quiet"])
    assert result.exit_code == 0, result.output
    labels = read_labels(out / "labels.csv")
    assert sorted(labels) == ["wall_10fps.mp4", "wall_oblique_10fps.mp4",
                              "wall_pan_10fps.mp4", "wall_recede_10fps.mp4"]
    assert labels["wall_10fps.mp4"] == [(24, 26)]
    assert labels["wall_pan_10fps.mp4"] == []


@pytest.mark.parametrize("stem,positive", [("wall", True), ("wall_pan", False),
                                           ("wall_recede", False)])
def test_forward_camera_warns_the_wall_and_not_its_negatives(tmp_path: Path, stem: str,
                                                            positive: bool) -> None:
    (entry,) = [e for e in suite("wall") if e.stem == f"{stem}_30fps"]
    frames, regions = render(entry.scenario, size=entry.size, frames=entry.frames,
                             fps=entry.fps, seed=1, **entry.params)
    path = tmp_path / f"{entry.stem}.mp4"
    write_video(path, frames, entry.fps, entry.size)
    alarmed = np.flatnonzero(pipeline.run(path, load_params("forward-camera")).table["alarm"])
    if positive:
        contact = regions[0][1]
        assert alarmed.size and alarmed[0] <= contact - 10  # a third of a second ahead
        # The wall fills every patch too, so the patch cue (round 27) reads it as well.
        off = pipeline.run(path, replace(load_params("forward-camera"),
                                         ttc_surface_threshold=0.0, ttc_patch_threshold=0.0))
        assert not off.table["alarm"].any()  # the whole view's and the blocks' cues miss it
    else:
        assert alarmed.size == 0


def test_a_shaking_camera_moves_the_whole_view_and_a_still_one_does_not() -> None:
    still = frames_of("wall-pan", frames=6, pan_speed=0.0, **CLEAN)
    assert all((f == still[0]).all() for f in still)
    # The same wall (its grids come first from the seed), each frame moved by the shake.
    shaken = frames_of("wall-pan", frames=6, pan_speed=0.0, shake=0.05, **CLEAN)
    ref = still[0].astype(np.float32)

    def alike(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.corrcoef(a[8:-8, 8:-8].ravel(), b[8:-8, 8:-8].ravel())[0, 1])

    moves = []
    for frame in shaken:
        f = frame.astype(np.float32)
        (dx, dy), _ = cv2.phaseCorrelate(ref, f)
        back = cv2.warpAffine(f, np.float32([[1, 0, -dx], [0, 1, -dy]]), f.shape[::-1])
        assert alike(back, ref) > 0.9 > alike(f, ref) + 0.1  # moved back, it is the wall
        moves.append(np.hypot(dx, dy))
    assert 0.5 < np.mean(moves) < 3 * 0.05 * 64  # shifts of the shake's size (3.2 px std)
