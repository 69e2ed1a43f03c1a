"""The same input and parameters give the same bytes: across runs, processes and --jobs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner
from helpers import ground_approach_frames, looming_frames, write_video
from mcap.reader import make_reader

from afvnn_cli.cli.main import cli
from afvnn_cli.mcap_reader import read_mcap_metadata

FPS = 25.0


def mcap_messages(path: Path) -> list[tuple[str, int, int, bytes]]:
    """(topic, log time, sequence, payload) of every message, in file order."""
    with path.open("rb") as f:
        reader = make_reader(f)
        return [(channel.topic, m.log_time, m.sequence, m.data)
                for _, channel, m in reader.iter_messages(log_time_order=False)]


def assert_same_mcap(a: Path, b: Path) -> None:
    got_a, got_b = mcap_messages(a), mcap_messages(b)
    assert len(got_a) > 0
    assert got_a == got_b
    assert read_mcap_metadata(a) == read_mcap_metadata(b)


@pytest.fixture(scope="module")
def approach(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("det") / "approach.avi"
    return write_video(path, ground_approach_frames(n=60, size=128), FPS)


def _detect_args(video: Path, out: Path) -> list[str]:
    return ["detect", str(video), "--model", "afvnn,lgmd", "--csv", str(out / "run.csv"),
            "--mcap", str(out / "run.mcap"), "--mcap-frames", "--set", "tau=0.3", "-q"]


@pytest.mark.slow
def test_two_runs_in_different_processes_give_identical_outputs(approach: Path,
                                                                tmp_path: Path) -> None:
    first, second = tmp_path / "a", tmp_path / "b"
    first.mkdir()
    second.mkdir()
    res = CliRunner().invoke(cli, _detect_args(approach, first))
    assert res.exit_code == 0, res.output
    # Another interpreter with another hash seed: no dict or set order may leak into output.
    env: dict[str, Any] = {**os.environ, "PYTHONHASHSEED": "12345", "CI": "1"}
    proc = subprocess.run([sys.executable, "-m", "afvnn_cli", *_detect_args(approach, second)],
                          env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    for model in ("afvnn", "lgmd"):
        csv_a = (first / f"run.{model}.csv").read_bytes()
        assert csv_a == (second / f"run.{model}.csv").read_bytes(), model
        assert csv_a.count(b"\n") == 61
        assert_same_mcap(first / f"run.{model}.mcap", second / f"run.{model}.mcap")


@pytest.mark.slow
def test_batch_outputs_do_not_depend_on_jobs(tmp_path: Path) -> None:
    videos = tmp_path / "videos"
    (videos / "sub").mkdir(parents=True)
    write_video(videos / "approach.avi", ground_approach_frames(n=50, size=96, contact=42), FPS)
    write_video(videos / "sub" / "loom.avi", looming_frames(40, size=96), FPS)
    write_video(videos / "still.avi", [np.full((96, 96), 120, np.uint8)] * 15, FPS)
    labels = tmp_path / "labels.csv"
    labels.write_text("video,start_frame,end_frame\napproach.avi,35,42\nloom.avi,30,39\n"
                      "still.avi,,\n")
    outs = {}
    for jobs in ("1", "2"):
        out = outs[jobs] = tmp_path / f"out{jobs}"
        res = CliRunner().invoke(cli, ["batch", str(videos), "--labels", str(labels),
                                       "--out", str(out), "--csv", "--mcap", "--jobs", jobs,
                                       "-q"])
        assert res.exit_code == 0, res.output
    names = ["approach", "sub/loom", "still"]
    for name in names:
        serial, parallel = outs["1"] / f"{name}.csv", outs["2"] / f"{name}.csv"
        assert serial.read_bytes() == parallel.read_bytes(), name
        assert serial.read_bytes().count(b"\n") > 15  # header and every frame
        assert_same_mcap(outs["1"] / f"{name}.mcap", outs["2"] / f"{name}.mcap")
    assert sorted(p.relative_to(outs["1"]).as_posix() for p in outs["1"].rglob("*.csv")) == \
        sorted(f"{n}.csv" for n in names)
