"""--video: the annotated video, read back: frames, size, fps, the red border exactly
on the alarmed frames, and the input's own colour (or gray) away from the overlay, from a
video file, in-memory frames and a live feed."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from helpers import colour_strip, ground_approach_frames, read_video, strip_colour, write_video

import afvnn_cli
from afvnn_cli.cli.main import cli
from afvnn_cli.pipeline import run
from afvnn_cli.writers.video_writer import AnnotatedVideo, border_width

FPS = 25.0
W, H = 160, 120
GREEN, BLUE = (0, 255, 0), (255, 0, 0)  # BGR
#: How far a flat colour may drift through the codecs (chroma subsampling, JPEG, VP8).
CODEC_TOLERANCE = 40


def near(bgr: np.ndarray, colour: tuple[int, int, int]) -> bool:
    return bool(np.abs(bgr - np.array(colour)).max() <= CODEC_TOLERANCE)


def gray_frames(n: int) -> list[np.ndarray]:
    return [cv2.resize(f, (W, H)) for f in ground_approach_frames(n)]


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("video")
    write_video(d / "ball.avi", gray_frames(60), FPS)
    write_video(d / "green.avi", colour_strip(gray_frames(60), GREEN), FPS)
    (d / "labels.csv").write_text("video,start_frame,end_frame\nball.avi,44,50\n")
    return d


def invoke(*args: str):
    return CliRunner().invoke(cli, list(args), prog_name="afvnn")


def red(image: np.ndarray, inset: int) -> bool:
    """The border ring ``inset`` pixels in is red (the inputs have no red of their own)."""
    ring = np.concatenate([image[inset, inset:-inset - 1], image[-inset - 1, inset:-inset - 1],
                           image[inset:-inset - 1, inset], image[inset:-inset - 1, -inset - 1]])
    b, g, r = ring[:, 0].astype(int), ring[:, 1].astype(int), ring[:, 2].astype(int)
    return bool(np.mean((r > 150) & (g < 90) & (b < 90)) > 0.9)


@pytest.mark.parametrize("suffix", [".webm", ".avi", ".mp4"])
@pytest.mark.parametrize("name", ["ball.avi", "green.avi"])
def test_video_frames_size_fps_colour_and_the_border_on_alarmed_frames(
        clip: Path, tmp_path: Path, name: str, suffix: str) -> None:
    out = tmp_path / f"annotated{suffix}"
    res = invoke("detect", str(clip / name), "--video", str(out), "-q")
    assert res.exit_code == 0, res.output
    alarms = afvnn_cli.detect(clip / name)["alarm"].tolist()
    assert 0 < sum(alarms) < len(alarms)
    frames, fps = read_video(out)
    assert len(frames) == 60 and fps == FPS
    assert all(f.shape == (H, W, 3) for f in frames)
    inset = border_width(W, H) // 2  # mid-band: away from the codec's blurred edges
    assert [int(red(f, inset)) for f in frames] == alarms
    if name == "green.avi":  # the input's own colour, away from the overlay
        assert all(near(strip_colour(f), GREEN) for f in frames)
    else:  # a gray input stays gray: no colour creeps in
        assert all(np.ptp(strip_colour(f)) <= 12 for f in frames)
    assert not list(tmp_path.glob(".afvnn-*"))  # the temporary file was renamed


def test_the_signals_are_the_same_with_and_without_the_video(clip: Path,
                                                              tmp_path: Path) -> None:
    # Keeping the colour for the video must not change what the model reads.
    for name in ("green.avi", "ball.avi"):
        plain, annotated = tmp_path / f"plain-{name}.csv", tmp_path / f"video-{name}.csv"
        assert invoke("detect", str(clip / name), "--csv", str(plain), "-q").exit_code == 0
        res = invoke("detect", str(clip / name), "--csv", str(annotated), "--video",
                     str(tmp_path / f"{name}.webm"), "-q")
        assert res.exit_code == 0, res.output
        assert annotated.read_bytes() == plain.read_bytes()


def test_in_memory_frames_in_colour_and_in_gray(tmp_path: Path) -> None:
    gray = np.stack(gray_frames(20))
    blue = np.stack(colour_strip(gray, BLUE))
    kept = blue.copy()
    # A generator of colour frames, and an array of gray ones.
    for name, source in (("blue.avi", (f for f in blue)), ("gray.avi", gray)):
        video = AnnotatedVideo(tmp_path / name, ["afvnn"])
        run(source, sinks=[video.sink("afvnn")], fps=FPS)
        frames, fps = read_video(tmp_path / name)
        assert len(frames) == 20 and fps == FPS and frames[0].shape == (H, W, 3)
        if name == "blue.avi":
            assert all(near(strip_colour(f), BLUE) for f in frames)
        else:  # gray as gray BGR, at the input's own gray levels
            level = float(np.median(strip_colour(np.dstack([gray[0]] * 3))))
            assert all(np.ptp(strip_colour(f)) <= 12 and abs(np.median(strip_colour(f))
                                                             - level) <= 12 for f in frames)
    np.testing.assert_array_equal(blue, kept)  # drawn on a copy, never on the caller's frames


def test_a_stream_in_colour(clip: Path, tmp_path: Path) -> None:
    # A URL is read as a live source (a camera, a stream): frames the models cannot keep up
    # with are dropped, so only the frames the CSV has are in the video, each in colour.
    out, signals = tmp_path / "live.avi", tmp_path / "live.csv"
    res = invoke("detect", (clip / "green.avi").as_uri(), "--video", str(out), "--csv",
                 str(signals), "-q")
    assert res.exit_code == 0, res.output
    frames, _ = read_video(out)
    assert len(frames) == len(afvnn_cli.read_csv(signals)) >= 1
    assert all(near(strip_colour(f), GREEN) for f in frames)


def test_a_video_suffix_without_a_codec_is_refused_before_the_run(clip: Path,
                                                                   tmp_path: Path) -> None:
    res = invoke("detect", str(clip / "ball.avi"), "--video", str(tmp_path / "v.gif"))
    assert res.exit_code == 2 and "cannot write a video as '.gif'" in res.stderr
    assert not list(tmp_path.iterdir())


def test_batch_video_into_out(clip: Path, tmp_path: Path) -> None:
    folder = tmp_path / "f"
    folder.mkdir()
    for name in ("ball.avi", "green.avi"):
        (folder / name).write_bytes((clip / name).read_bytes())
    # The frame cache holds the retina's gray only: the video reads the inputs themselves.
    res = invoke("batch", str(folder), "--labels", str(clip / "labels.csv"), "--out",
                 str(tmp_path / "out"), "--video", "--jobs", "1", "-q", "--cache",
                 str(tmp_path / "cache"))
    assert res.exit_code == 0, res.output
    frames, fps = read_video(tmp_path / "out" / "ball.webm")
    assert len(frames) == 60 and fps == FPS and frames[0].shape == (H, W, 3)
    green, _ = read_video(tmp_path / "out" / "green.webm")
    assert len(green) == 60 and all(near(strip_colour(f), GREEN) for f in green)
    assert not (tmp_path / "out" / "ball.csv").exists()
