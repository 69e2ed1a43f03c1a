"""Gaze stabilisation (afvnn_cli.stabilise): shifts undone, stillness and looms left alone."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from helpers import BAG_FPS, write_bag, write_video

from afvnn_cli.cli.main import cli
from afvnn_cli.errors import ParamError
from afvnn_cli.frame_cache import load_frames
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.lgmd import LgmdModel
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import load_params
from afvnn_cli.pipeline import run_bag, run_clip, run_in_memory, run_live, view_of
from afvnn_cli.stabilise import GazeStabiliser, translation
from afvnn_cli.synth import render
from afvnn_cli.video import VideoSource, View, resize

REPO = Path(__file__).resolve().parents[1]
SIDE = 256  # the source; the model's frames are 128 x 128
INNER = (slice(16, -16), slice(16, -16))  # away from the warp's reflected border


def _scene(seed: int = 0, side: int = SIDE + 32) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.random((side, side), dtype=np.float32) * 255, (0, 0), 2)


def _view(scene: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """The camera's SIDE x SIDE view of ``scene``, its content moved by (dx, dy) pixels."""
    return np.clip(scene[16 - dy:16 - dy + SIDE, 16 - dx:16 - dx + SIDE], 0, 255).astype(
        np.uint8)


def _shaken(scene: np.ndarray, n: int, seed: int) -> list[np.ndarray]:
    """``n`` views of ``scene`` by a hand-held camera: whole-pixel AR(1) jumps (the suite's)."""
    rng = np.random.default_rng(seed)
    offset, frames = np.zeros(2), []
    for _ in range(n):
        offset = 0.5 * offset + rng.normal(0, 1.5, 2)
        dx, dy = np.clip(np.round(offset), -8, 8).astype(int)
        frames.append(_view(scene, int(dx), int(dy)))
    return frames


def _stabilised(frames: list[np.ndarray], fps: float = 30.0) -> list[np.ndarray]:
    stabiliser = GazeStabiliser((128, 128), fps)
    return [stabiliser.step(f) for f in frames]


def test_translation_reads_a_subpixel_shift() -> None:
    scene = _scene()
    m = np.float32([[1, 0, 1.3], [0, 1, -0.6]])  # content 1.3 px right, 0.6 px up
    moved = cv2.warpAffine(scene, m, scene.shape[::-1], flags=cv2.INTER_LINEAR)
    dx, dy = translation(scene[20:-20, 20:-20], moved[20:-20, 20:-20])
    assert abs(dx - 1.3) < 0.05 and abs(dy + 0.6) < 0.05
    assert translation(np.zeros((64, 64), np.float32), np.zeros((64, 64), np.float32)) is None


def test_a_still_view_is_passed_through_untouched() -> None:
    frames = [_view(_scene(), 0, 0)] * 10
    assert all(out is f or np.array_equal(out, f) for out, f in zip(_stabilised(frames),
                                                                    frames, strict=True))


def test_a_shake_is_undone_before_the_resize() -> None:
    # A hand-held camera: the view jumps back and forth by a pixel or two (AR(1), as the
    # suite's shake), for 2 s at 30 fps.
    scene = _scene()
    frames = _shaken(scene, 60, seed=1)
    still = resize(_view(scene, 0, 0), (128, 128)).astype(float)
    # Once the first 0.3 s of shifts are in (they must go back and forth to be undone).
    shaken = np.mean([np.abs(resize(f, (128, 128)) - still)[INNER].mean() for f in frames[10:]])
    undone = np.mean([np.abs(resize(f, (128, 128)) - still)[INNER].mean()
                      for f in _stabilised(frames)[10:]])
    assert shaken > 3 and undone < 0.4 * shaken


def test_a_large_source_is_shrunk_by_a_whole_factor_before_the_warp() -> None:
    # Frames of 4 times the model's size and more are shrunk to twice it first (here 4 x 4
    # pixels into 1): the model's frames come out as if warped at the source's own size.
    frames = [cv2.resize(f, (4 * SIDE, 4 * SIDE), interpolation=cv2.INTER_CUBIC)
              for f in _shaken(_scene(), 30, seed=2)]
    shrunk = GazeStabiliser((128, 128), 30.0).step
    at_source = GazeStabiliser((128, 128), 30.0, work_scale=np.inf).step
    pairs = [(shrunk(f), at_source(f)) for f in frames]
    assert {a.shape for a, _ in pairs} == {(256, 256)}
    assert {b.shape for _, b in pairs} == {(1024, 1024)}
    gaps = [np.abs(resize(a, (128, 128)).astype(float) - resize(b, (128, 128)))[INNER].mean()
            for a, b in pairs]

    def change(views: list[np.ndarray]) -> float:
        """The mean |difference| of successive model frames after the first 0.3 s."""
        small = [resize(v, (128, 128)).astype(float) for v in views[10:]]
        return float(np.mean([np.abs(b - a)[INNER].mean()
                              for a, b in itertools.pairwise(small)]))

    shaken = change(frames)
    assert change([a for a, _ in pairs]) < 0.4 * shaken and max(gaps) < 0.1 * shaken


def test_an_expansion_is_no_shift_and_is_left_alone() -> None:
    # A loom, or a forward camera's flow: no translation explains it, so nothing is warped.
    scene = _view(_scene(), 0, 0)
    frames = [cv2.warpAffine(scene, cv2.getRotationMatrix2D((100, 140), 0, 1.04 ** k),
                             (SIDE, SIDE), borderMode=cv2.BORDER_REFLECT) for k in range(8)]
    assert all(np.array_equal(out, f) for out, f in zip(_stabilised(frames), frames,
                                                        strict=True))


def test_a_pan_goes_through_as_filmed() -> None:
    scene = _scene(side=SIDE + 160)
    frames = [np.clip(scene[40:40 + SIDE, 150 - k:150 - k + SIDE], 0, 255).astype(np.uint8)
              for k in range(60)]  # 1 px a frame to the right for 2 s
    out = _stabilised(frames)
    # Its shifts all point one way: only the first is undone, and that offset decays. The
    # image's speed does not ramp up (a ramp's growing response would read as a loom).
    inner = (slice(40, -40), slice(40, -40))  # away from the warp's reflected border
    speeds = [translation(a[inner].astype(np.float32), b[inner].astype(np.float32))[0]
              for a, b in itertools.pairwise(out[2:])]
    assert all(abs(v - 1.0) < 0.1 for v in speeds), speeds


def test_a_shaken_approach_is_warned_with_it_and_missed_without(tmp_path: Path) -> None:
    # The approach suite's shaken disc at 60 fps (docs/stimuli.md), seed 1, through a file
    # as the suite writes it (seeds 1-12 are warned 3-6 frames early: docs/evaluation.md).
    frames, regions = render("ttc-looming", size=(320, 240), frames=180, fps=60.0, seed=1,
                             shake=0.008)
    video = write_video(tmp_path / "shaken.mp4", list(frames), 60.0, "mp4v")
    contact = regions[0][1]
    shipped = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    first = {}
    for mode in ("none", "translation"):
        params = replace(shipped, gaze_stabilisation=mode)
        clip = load_frames(video, cache_dir=tmp_path / "cache",
                           view=view_of([AFVNNModel(params)]))
        assert clip.view.stabilise is (mode != "none")
        alarms = np.flatnonzero(run_clip(clip, [AFVNNModel(params)])[0].table["alarm"])
        first[mode] = next((int(a) for a in alarms if a >= regions[0][0] - 10), None)
    assert first["none"] is None or first["none"] > contact - 3
    assert first["translation"] is not None and first["translation"] <= contact - 3
    # The cache keeps the two decodes apart, and each is what decoding gives.
    on = View(stabilise=True, crop_bars=True)  # forward-camera's view
    with VideoSource(video, view=on) as source:
        decoded = np.stack([f.gray for f in source])
    assert np.array_equal(load_frames(video, cache_dir=tmp_path / "cache",
                                      view=on).frames, decoded)
    off = View(crop_bars=True)
    assert not np.array_equal(load_frames(video, cache_dir=tmp_path / "cache", view=off).frames,
                              decoded)
    with pytest.raises(ParamError, match="not stabilised"):
        run_clip(load_frames(video, cache_dir=tmp_path / "cache", view=off),
                 [AFVNNModel(replace(shipped, gaze_stabilisation="translation"))])


def test_models_that_share_a_decode_must_agree(tmp_path: Path) -> None:
    on = replace(load_params(REPO / "afvnn_cli" / "configs" / "table1.yaml"),
                 gaze_stabilisation="translation")
    frames = np.zeros((4, 128, 128), np.uint8)
    with pytest.raises(ParamError, match="must share gaze_stabilisation; got afvnn "
                                         "translation, lgmd none"):
        run_in_memory(frames, [AFVNNModel(on), LgmdModel(LgmdParams())])
    both = run_in_memory(frames, [AFVNNModel(on), LgmdModel(LgmdParams(
        gaze_stabilisation="translation"))])
    assert [r.frames for r in both] == [4, 4]
    video = write_video(tmp_path / "v.avi", list(frames), 25.0)
    res = CliRunner().invoke(cli, ["detect", str(video), "--model", "afvnn,lgmd",
                                   "--set", "gaze_stabilisation=translation"],
                             prog_name="afvnn")
    assert res.exit_code == 2
    assert res.stderr.strip().splitlines() == [
        "afvnn: error: models read the video once and must share gaze_stabilisation; got "
        "afvnn translation, lgmd none (give lgmd afvnn's: --set "
        "lgmd.gaze_stabilisation=translation)"]
    fixed = CliRunner().invoke(cli, ["detect", str(video), "--model", "afvnn,lgmd", "-q",
                                     "--set", "gaze_stabilisation=translation",
                                     "--set", "lgmd.gaze_stabilisation=translation"])
    assert fixed.exit_code == 0, fixed.output


def test_every_source_stabilises_alike(tmp_path: Path) -> None:
    # A shaken view as an array, as a ROS 2 bag (mono8, lossless) and as a live feed (deep
    # enough to drop nothing): the same frames reach the model, and they are not the
    # frames as filmed.
    pytest.importorskip("mcap_ros2")
    frames = _shaken(_scene(), 30, seed=2)
    on = replace(load_params(REPO / "afvnn_cli" / "configs" / "table1.yaml"),
                 gaze_stabilisation="translation")
    bag = write_bag(tmp_path / "shaken.mcap", {"/camera/image_raw": "mono8"}, frames)
    from_array = run_in_memory(np.stack(frames), [AFVNNModel(on)], fps=BAG_FPS)[0].table
    from_bag = run_bag(bag, [AFVNNModel(on)], [()])[0].table
    live = run_live(iter(frames), [AFVNNModel(on)], fps=BAG_FPS, depth=len(frames))[0]
    as_filmed = run_in_memory(np.stack(frames), [AFVNNModel(replace(
        on, gaze_stabilisation="none"))], fps=BAG_FPS)[0].table
    columns = ["membrane_potential", "medulla_sum"]
    assert np.array_equal(from_array[columns].to_numpy(), from_bag[columns].to_numpy())
    assert live.dropped == 0
    assert np.array_equal(from_array[columns].to_numpy(), live.table[columns].to_numpy())
    assert not np.allclose(from_array["medulla_sum"], as_filmed["medulla_sum"])
