"""--video: the annotated video, read back: frames, size, fps, and the red border exactly
on the alarmed frames."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from helpers import ground_approach_frames, read_video, write_video

import afvnn_cli
from afvnn_cli.cli.main import cli
from afvnn_cli.writers.video_writer import border_width

FPS = 25.0
W, H = 160, 120


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("video")
    frames = [cv2.resize(f, (W, H)) for f in ground_approach_frames(60)]
    write_video(d / "ball.avi", frames, FPS)
    (d / "labels.csv").write_text("video,start_frame,end_frame\nball.avi,44,50\n")
    return d


def invoke(*args: str):
    return CliRunner().invoke(cli, list(args), prog_name="afvnn")


def red(image: np.ndarray, inset: int) -> bool:
    """The border ring ``inset`` pixels in is red (the input is gray: no red of its own)."""
    ring = np.concatenate([image[inset, inset:-inset - 1], image[-inset - 1, inset:-inset - 1],
                           image[inset:-inset - 1, inset], image[inset:-inset - 1, -inset - 1]])
    b, g, r = ring[:, 0].astype(int), ring[:, 1].astype(int), ring[:, 2].astype(int)
    return bool(np.mean((r > 150) & (g < 90) & (b < 90)) > 0.9)


@pytest.mark.parametrize("suffix", [".webm", ".avi", ".mp4"])
def test_video_frames_size_fps_and_the_border_on_alarmed_frames(clip: Path, tmp_path: Path,
                                                                suffix: str) -> None:
    out = tmp_path / f"annotated{suffix}"
    res = invoke("detect", str(clip / "ball.avi"), "--video", str(out), "-q")
    assert res.exit_code == 0, res.output
    alarms = afvnn_cli.detect(clip / "ball.avi")["alarm"].tolist()
    assert 0 < sum(alarms) < len(alarms)
    frames, fps = read_video(out)
    assert len(frames) == 60 and fps == FPS
    assert all(f.shape == (H, W, 3) for f in frames)
    inset = border_width(W, H) // 2  # mid-band: away from the codec's blurred edges
    assert [int(red(f, inset)) for f in frames] == alarms
    assert not list(tmp_path.glob(".afvnn-*"))  # the temporary file was renamed


def test_both_models_one_video_with_the_truth(clip: Path, tmp_path: Path) -> None:
    out = tmp_path / "both.avi"
    res = invoke("detect", str(clip / "ball.avi"), "--model", "afvnn,lgmd", "--video", str(out),
                 "--labels", str(clip / "labels.csv"), "-q")
    assert res.exit_code == 0, res.output
    frames, _ = read_video(out)
    lgmd = afvnn_cli.detect(clip / "ball.avi", model="lgmd")["alarm"].tolist()
    band = border_width(W, H)
    second = [int(np.mean(np.abs(f[band + band // 2, band:-band].astype(int)
                                 - (255, 0, 255)).max(axis=1) < 90) > 0.9) for f in frames]
    assert second == lgmd and sum(lgmd) > 0
    # The true region's blue bar, inside the bands, on frames 44-50 only.
    y = 2 * band + 2
    blue = [int(f[y, W // 2, 0] > 120 and f[y, W // 2, 2] < 60) for f in frames]
    assert blue == [int(44 <= k <= 50) for k in range(60)]


def test_a_video_suffix_without_a_codec_is_refused_before_the_run(clip: Path,
                                                                   tmp_path: Path) -> None:
    res = invoke("detect", str(clip / "ball.avi"), "--video", str(tmp_path / "v.gif"))
    assert res.exit_code == 2 and "cannot write a video as '.gif'" in res.stderr
    assert not list(tmp_path.iterdir())


def test_batch_video_into_out(clip: Path, tmp_path: Path) -> None:
    folder = tmp_path / "f"
    folder.mkdir()
    (folder / "ball.avi").write_bytes((clip / "ball.avi").read_bytes())
    res = invoke("batch", str(folder), "--labels", str(clip / "labels.csv"), "--out",
                 str(tmp_path / "out"), "--video", "--jobs", "1", "-q")
    assert res.exit_code == 0, res.output
    frames, fps = read_video(tmp_path / "out" / "ball.webm")
    assert len(frames) == 60 and fps == FPS and frames[0].shape == (H, W, 3)
    assert not (tmp_path / "out" / "ball.csv").exists()
