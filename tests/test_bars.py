"""Black bars (afvnn_cli.bars, ``black_bars``): found in pairs on the first lit frame, cropped."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from helpers import looming_frames, write_video

from afvnn_cli.bars import DARK, WAIT, BarCrop, find_bars
from afvnn_cli.cli.main import cli
from afvnn_cli.errors import ParamError
from afvnn_cli.frame_cache import load_frames
from afvnn_cli.frames_in import frames as in_memory_frames
from afvnn_cli.models import make_model
from afvnn_cli.params import Params, load_params
from afvnn_cli.pipeline import run_clip, run_in_memory, view_of
from afvnn_cli.regions import regions_from_flags
from afvnn_cli.video import View, resize

REPO = Path(__file__).resolve().parents[1]


def _scene(h: int = 96, w: int = 128, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(60, 230, (h, w)).astype(np.uint8)


def _boxed(scene: np.ndarray, top: int = 0, left: int = 0) -> np.ndarray:
    return np.pad(scene, ((top, top), (left, left)))


def test_pairs_of_dark_edges_are_bars() -> None:
    scene = _scene()
    assert find_bars(scene) == (0, 0, 0, 0)
    assert find_bars(_boxed(scene, left=21)) == (0, 0, 21, 21)
    assert find_bars(_boxed(scene, top=12)) == (12, 12, 0, 0)
    assert find_bars(_boxed(scene, top=12, left=21)) == (12, 12, 21, 21)
    # Bars one pixel apart in size (an odd count split by the encoder) are still a pair.
    odd = np.pad(scene, ((0, 0), (20, 21)))
    assert find_bars(odd) == (0, 0, 20, 21)
    # Gray levels up to DARK are dark; one brighter pixel ends the bar there.
    dim = _boxed(scene, left=21)
    dim[:, :21] = DARK
    assert find_bars(dim) == (0, 0, 21, 21)
    dim[40, 10] = DARK + 1
    assert find_bars(dim) == (0, 0, 0, 0)  # 10 columns left against 21: no pair


def test_a_dark_scene_is_not_cropped() -> None:
    scene = _scene()
    night = scene.copy()
    night[:30] = 5  # a night sky: dark at the top only
    assert find_bars(night) == (0, 0, 0, 0)
    thin = _boxed(scene, left=1)  # a one-pixel border is no bar
    assert find_bars(thin) == (0, 0, 0, 0)
    # Dark edges that would leave less than half of the frame are the scene, not bars.
    assert find_bars(_boxed(scene[:, :40], left=44)) == (0, 0, 0, 0)
    # A black frame, or one too dim to show its edges (a fade in), decides nothing.
    assert find_bars(np.zeros((96, 128), np.uint8)) is None
    assert find_bars((_boxed(scene, left=21) // 10).astype(np.uint8)) is None


def test_the_crop_is_decided_on_the_first_lit_frame_and_kept() -> None:
    scene = _boxed(_scene(), left=21)
    crop = BarCrop(fps=10.0)
    black = np.zeros_like(scene)
    assert crop.step(black) is black and not crop.decided  # a fade in passes whole
    assert crop.step(scene).shape == (96, 128)
    assert crop.decided and crop.bars == (0, 0, 21, 21)
    later = scene.copy()
    later[:, :21] = 200  # whatever comes into the bars' place later is cropped the same
    assert np.array_equal(crop.step(later), later[:, 21:-21])


def test_a_stream_unlit_for_the_wait_is_kept_whole() -> None:
    fps = 10.0
    crop = BarCrop(fps)
    for _ in range(round(WAIT * fps)):
        crop.step(np.zeros((96, 170), np.uint8))
    assert crop.decided and crop.bars == (0, 0, 0, 0)
    scene = _boxed(_scene(), left=21)
    assert crop.step(scene).shape == scene.shape


def test_cropped_frames_are_the_scene_alone() -> None:
    # The frames made of a boxed stream are those of the scene itself, through every
    # step of the preparation (a fade in first, the stabiliser after the crop).
    scenes = [_scene(seed=i) for i in range(6)]
    boxed = [np.zeros((96, 170), np.uint8)] + [_boxed(s, left=21) for s in scenes]
    for stabilise in (False, True):
        got = list(in_memory_frames(boxed[0], iter(boxed[1:]), (64, 64), 25.0,
                                    view=View(stabilise=stabilise, crop_bars=True)))
        want = list(in_memory_frames(scenes[0], iter(scenes[1:]), (64, 64), 25.0,
                                     view=View(stabilise=stabilise)))
        assert np.array_equal(got[0].gray, resize(boxed[0], (64, 64)))
        assert all(np.array_equal(a.gray, b.gray) for a, b in zip(got[1:], want, strict=True))
    # Off, the frame is read whole, as before the option.
    whole = list(in_memory_frames(boxed[1], iter(boxed[2:]), (64, 64), 25.0))
    assert all(np.array_equal(f.gray, resize(b, (64, 64)))
               for f, b in zip(whole, boxed[1:], strict=True))


def test_models_of_one_run_share_it() -> None:
    crop = make_model("afvnn", replace(Params(), black_bars="crop"))
    assert view_of([crop]) == View(crop_bars=True)
    assert view_of([make_model("afvnn")]) == View()
    with pytest.raises(ParamError, match="must share black_bars; got afvnn crop, lgmd keep "
                                         r"\(give lgmd afvnn's: --set lgmd.black_bars=crop\)"):
        view_of([crop, make_model("lgmd")])


def test_a_boxed_approach_detects_as_the_scene_does(tmp_path: Path) -> None:
    scene = looming_frames(n=40)
    # Bars of 32 px keep the content on the codec's own 8 x 8 (16 x 16) blocks.
    boxed = [np.pad(f, ((0, 0), (32, 32))) for f in scene]
    shipped = load_params(REPO / "afvnn_cli" / "configs" / "forward-camera.yaml")
    keep, crop = (replace(shipped, black_bars=v) for v in ("keep", "crop"))
    plain = run_in_memory(np.stack(scene), [make_model("afvnn", keep)], fps=25.0)[0]
    cropped = run_in_memory(np.stack(boxed), [make_model("afvnn", crop)], fps=25.0)[0]
    assert plain.regions and cropped.regions == plain.regions
    assert np.array_equal(cropped.table["membrane_potential"], plain.table["membrane_potential"])
    # The frame cache keeps the cropped decode apart, and knows which it holds.
    video = write_video(tmp_path / "boxed.avi", boxed, 25.0)
    view = View(stabilise=True, crop_bars=True)  # forward-camera's, with black_bars crop
    clip = load_frames(video, cache_dir=tmp_path / "cache", view=view)
    assert clip.view == view and clip.frames.shape == (40, 128, 128)
    whole = load_frames(video, cache_dir=tmp_path / "cache", view=View(stabilise=True))
    assert not np.array_equal(whole.frames, clip.frames)
    with pytest.raises(ParamError, match="cropped of black bars; the models' black_bars"):
        run_clip(clip, [make_model("afvnn", keep)])
    # End to end, as a user runs it.
    for bars in ("keep", "crop"):
        out = CliRunner().invoke(cli, ["detect", str(video), "--params", "forward-camera",
                                        "--set", f"black_bars={bars}", "--csv",
                                        str(tmp_path / f"{bars}.csv")])
        assert out.exit_code == 0, out.output
    whole_csv, crop_csv = (pd.read_csv(tmp_path / f"{b}.csv") for b in ("keep", "crop"))
    assert not np.allclose(whole_csv["membrane_potential"], crop_csv["membrane_potential"])
    # Through the codec, cropped, it alarms where the scene itself does.
    out = CliRunner().invoke(cli, ["detect", str(write_video(tmp_path / "scene.avi", scene)),
                                   "--params", "forward-camera", "--csv", str(tmp_path / "s.csv")])
    assert out.exit_code == 0, out.output
    scene_csv = pd.read_csv(tmp_path / "s.csv")
    assert regions_from_flags(crop_csv["alarm"].to_numpy()) == regions_from_flags(
        scene_csv["alarm"].to_numpy()) != []
    assert np.allclose(crop_csv["membrane_potential"], scene_csv["membrane_potential"])
    assert "black_bars" in CliRunner().invoke(cli, ["params", "show"]).output
