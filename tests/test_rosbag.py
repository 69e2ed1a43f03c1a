"""ROS 2 bags in: Image (mono8, rgb8, bgr8) and CompressedImage (JPEG, PNG), header times,
the --topic rule. The bags are built with mcap-ros2-support's writer (no ROS install)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from helpers import (
    BAG_FPS,
    BAG_T0,
    colour_strip,
    ground_approach_frames,
    read_video,
    strip_colour,
    write_bag,
    write_video,
)

import afvnn_cli
from afvnn_cli.cli.main import cli

pytest.importorskip("mcap_ros2")  # in the test extras: CI installs it

FPS = BAG_FPS


def frames() -> list[np.ndarray]:
    return ground_approach_frames(50)


@pytest.mark.parametrize("enc", ["mono8", "rgb8", "bgr8", "png"])
def test_a_bag_gives_what_its_frames_give(tmp_path: Path, enc: str) -> None:
    bag = write_bag(tmp_path / "run.mcap", {"/camera/image_raw": enc})
    df = afvnn_cli.detect(bag)
    direct = afvnn_cli.detect(np.stack(frames()), fps=FPS)
    # Lossless encodings: the same signals; time_s is the header stamp.
    pd.testing.assert_frame_equal(df.drop(columns="time_s"), direct.drop(columns="time_s"))
    assert df["time_s"].tolist() == pytest.approx([BAG_T0 + k / FPS for k in range(50)], abs=1e-6)
    assert afvnn_cli.collision_regions(df)


def test_jpeg_images_are_read(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "run.mcap", {"/camera/compressed": "jpeg"})
    df = afvnn_cli.detect(bag)
    assert len(df) == 50 and df["time_s"].iloc[1] - df["time_s"].iloc[0] == pytest.approx(0.05)


def test_the_topic_rule(tmp_path: Path) -> None:
    bag = write_bag(tmp_path / "two.mcap", {"/a/image": "mono8", "/b/image": "png"})
    runner = CliRunner()
    res = runner.invoke(cli, ["detect", str(bag)], prog_name="afvnn")
    assert res.exit_code == 2
    assert res.stderr == ("afvnn: error: two.mcap: several image topics (image topics: /a/image, "
                          "/b/image); choose one with --topic\n")
    res = runner.invoke(cli, ["detect", str(bag), "--topic", "/c"], prog_name="afvnn")
    assert res.exit_code == 2 and "/c is not an image topic of the bag" in res.stderr
    res = runner.invoke(cli, ["detect", str(bag), "--topic", "/b/image", "--json", "-"],
                        prog_name="afvnn")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["frames"] == 50 and summary["fps"] == pytest.approx(FPS)
    assert summary["models"]["afvnn"]["regions"]


def test_an_mcap_that_is_not_a_bag_is_one_clear_line(tmp_path: Path) -> None:
    video = write_video(tmp_path / "v.avi", frames()[:5])
    out = tmp_path / "signals.mcap"  # afvnn's own MCAP: no image topic
    assert CliRunner().invoke(cli, ["detect", str(video), "--mcap", str(out), "-q"]).exit_code == 0
    res = CliRunner().invoke(cli, ["detect", str(out)], prog_name="afvnn")
    assert res.exit_code == 2
    assert res.stderr == ("afvnn: error: signals.mcap: no image topic (image topics: none); "
                          "choose one with --topic\n")


def test_batch_reads_the_bags_of_a_folder_and_not_afvnn_outputs(tmp_path: Path) -> None:
    folder = tmp_path / "runs"
    folder.mkdir()
    bag = write_bag(folder / "drive.mcap", {"/camera/image_raw": "mono8"})
    video = write_video(folder / "v.avi", frames())
    runner = CliRunner()
    # afvnn's own MCAP output in the same folder has no image topic: not a bag to read.
    assert runner.invoke(cli, ["detect", str(video), "--mcap", str(folder / "v.mcap"),
                               "-q"]).exit_code == 0
    labels = tmp_path / "labels.csv"
    labels.write_text("video,start_frame,end_frame\ndrive.mcap,30,45\nv.avi,30,45\n")
    res = runner.invoke(cli, ["batch", str(folder), "--labels", str(labels), "--jobs", "1",
                              "-q", "--json", str(tmp_path / "r.json")], prog_name="afvnn")
    assert res.exit_code in (0, 1), res.output
    doc = json.loads((tmp_path / "r.json").read_text())
    assert sorted(v["name"] for v in doc["videos"]) == ["drive.mcap", "v.avi"]
    row = next(v for v in doc["videos"] if v["name"] == "drive.mcap")
    assert row["status"] == "ok" and row["frames"] == 50
    expected = afvnn_cli.collision_regions(afvnn_cli.detect(bag))
    assert [tuple(r) for r in row["models"]["afvnn"]["detected"]] == expected


@pytest.mark.parametrize("enc", ["rgb8", "bgr8", "png", "mono8"])
def test_a_bag_is_annotated_in_its_colour_and_channel_order(tmp_path: Path, enc: str) -> None:
    blue = (255, 0, 0)  # BGR: an rgb8 image read in the wrong order would come out red
    images = frames()[:20] if enc == "mono8" else colour_strip(frames()[:20], blue)
    bag = write_bag(tmp_path / "run.mcap", {"/camera/image_raw": enc}, images)
    runner = CliRunner()
    plain, annotated = tmp_path / "plain.csv", tmp_path / "annotated.csv"
    assert runner.invoke(cli, ["detect", str(bag), "--csv", str(plain), "-q"]).exit_code == 0
    res = runner.invoke(cli, ["detect", str(bag), "--csv", str(annotated), "--video",
                              str(tmp_path / "v.avi"), "-q"])
    assert res.exit_code == 0, res.output
    assert annotated.read_bytes() == plain.read_bytes()  # the model reads the same gray
    out, fps = read_video(tmp_path / "v.avi")
    assert len(out) == 20 and out[0].shape == (128, 128, 3) and fps == pytest.approx(FPS)
    for f in out:
        colour = strip_colour(f)
        if enc == "mono8":
            assert np.ptp(colour) <= 12
        else:
            assert np.abs(colour - blue).max() <= 40, colour
