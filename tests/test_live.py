"""Live sources: a model that cannot keep up drops the oldest frames, counts them and says so."""

from __future__ import annotations

import csv
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from helpers import looming_frames, write_video

from afvnn_cli import video as video_module
from afvnn_cli.cli.main import cli
from afvnn_cli.errors import VideoError
from afvnn_cli.mcap_reader import read_mcap_metadata
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.pipeline import run_live
from afvnn_cli.video import LiveFeed
from afvnn_cli.writers.csv_writer import CSVWriter
from afvnn_cli.writers.mcap_writer import MCAPWriter
from benchmarks.camera import paced

FPS = 100.0


class SlowModel(AFVNNModel):
    """AFVNN that takes 30 ms a frame: three frame intervals of a 100 fps camera."""

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        time.sleep(0.03)
        return super().step(frames)


def _live_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "afvnn-live"]


def test_a_consumer_that_keeps_up_gets_every_frame() -> None:
    images = [np.full((4, 4), i, np.uint8) for i in range(20)]
    feed = LiveFeed(paced(images, 25.0), depth=2)
    got = list(feed)
    assert [i for i, _ in got] == list(range(20))
    assert all(int(image[0, 0]) == i for i, image in got)
    assert (feed.delivered, feed.dropped) == (20, 0)
    assert not _live_threads()


def test_a_slow_consumer_gets_the_newest_frames_and_the_oldest_are_counted() -> None:
    images = [np.full((4, 4), i, np.uint8) for i in range(40)]
    feed = LiveFeed(paced(images, FPS), depth=2)
    got = []
    for index, _ in feed:
        got.append(index)
        time.sleep(0.03)
    assert got == sorted(set(got)) and got[-1] == 39  # in order; the last frame survives
    assert feed.delivered == 40 and feed.dropped == 40 - len(got) > 10
    assert feed.queued >= len(got) - 1  # all but the first arrived while the caller was busy
    assert not _live_threads()


def test_an_error_of_the_source_comes_after_its_frames() -> None:
    def source():
        for i in range(5):
            yield np.zeros((4, 4), np.uint8) + i
        raise VideoError("stream lost")

    got = []
    with pytest.raises(VideoError, match="stream lost"):
        for index, _ in LiveFeed(source(), depth=8):
            got.append(index)
    assert got == [0, 1, 2, 3, 4] and not _live_threads()


def test_slow_model_drops_and_counts_frames_in_every_output(tmp_path: Path) -> None:
    frames = looming_frames(40, size=160)
    csv_path, mcap_path = tmp_path / "live.csv", tmp_path / "live.mcap"
    result, = run_live(paced(frames, FPS), [SlowModel()],
                       [[CSVWriter(csv_path), MCAPWriter(mcap_path)]], fps=FPS, name="camera 7")
    assert result.dropped > 10 and result.frames + result.dropped == 40
    with csv_path.open() as f:
        rows = list(csv.DictReader(f))
    numbers = [int(r["frame"]) for r in rows]
    assert len(numbers) == result.frames and numbers[-1] == 39
    assert numbers == sorted(numbers) and len(set(np.diff(numbers))) > 1  # gaps where dropped
    assert [float(r["time_s"]) for r in rows] == [n / FPS for n in numbers]
    meta = read_mcap_metadata(mcap_path)
    assert meta["dropped_frames"] == result.dropped and meta["frames"] == result.frames
    assert (meta["source"], meta["width"], meta["height"]) == ("camera 7", 160, 160)


def test_a_live_source_with_no_frame_is_refused() -> None:
    with pytest.raises(VideoError, match="no frames could be read from camera 3"):
        run_live(iter([]), [AFVNNModel()], name="camera 3")


def test_detect_says_at_the_end_how_many_frames_it_dropped(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    clip = write_video(tmp_path / "cam.avi", looming_frames(40))
    # The file played as a camera would: at 100 fps, whether or not it is read.
    monkeypatch.setattr(video_module.VideoSource, "is_live", property(lambda self: True))
    decode = video_module.VideoSource.images
    monkeypatch.setattr(video_module.VideoSource, "images",
                        lambda self: paced(decode(self), FPS))
    step = AFVNNModel.step

    def slow_step(self: AFVNNModel, frames: np.ndarray) -> dict[str, np.ndarray]:
        time.sleep(0.03)
        return step(self, frames)

    monkeypatch.setattr(AFVNNModel, "step", slow_step)
    mcap_path = tmp_path / "cam.mcap"
    res = CliRunner().invoke(cli, ["detect", str(clip), "--mcap", str(mcap_path), "-q"])
    assert res.exit_code == 0, res.output
    meta = read_mcap_metadata(mcap_path)
    dropped = meta["dropped_frames"]
    assert dropped > 10 and meta["frames"] + dropped == 40
    assert res.stderr.strip().splitlines() == [
        f"afvnn: warning: dropped {dropped} of 40 frames of cam.avi: the models could not keep "
        "up, so the oldest waiting frames were skipped (their frame numbers are missing from "
        "the outputs)"]


def test_a_file_drops_nothing(tmp_path: Path) -> None:
    clip = write_video(tmp_path / "clip.avi", looming_frames(12))
    mcap_path = tmp_path / "clip.mcap"
    res = CliRunner().invoke(cli, ["detect", str(clip), "--mcap", str(mcap_path), "-q"])
    assert res.exit_code == 0 and not res.stderr
    assert read_mcap_metadata(mcap_path)["dropped_frames"] == 0
