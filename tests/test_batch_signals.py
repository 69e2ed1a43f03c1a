"""Signals and ``batch``: a killed parent leaves no worker; Ctrl-C leaves JSON and disk agreeing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from helpers import looming_frames, write_video


def _session(sid: int) -> list[int]:
    """Processes of session ``sid`` still alive (``ps``: no reading of system paths here)."""
    out = subprocess.run(["ps", "-o", "pid=,stat=", "--sid", str(sid)], capture_output=True,
                         text=True).stdout
    return [int(line.split()[0]) for line in out.splitlines()
            if line.split() and not line.split()[1].startswith("Z")]


# Enough that the batch outlasts a loaded machine's scheduling gaps: under load the whole
# batch of 8 once finished between the test seeing a worker's file and its Ctrl-C.
VIDEOS = 16


@pytest.fixture
def long_videos(tmp_path: Path) -> Path:
    d = tmp_path / "videos"
    d.mkdir()
    frames = looming_frames(300, size=64, contact=290)
    # More videos than a 2-worker pool has running or queued at once, so that a Ctrl-C
    # always leaves some never started.
    for i in range(VIDEOS):
        write_video(d / f"v{i}.avi", frames)
    (tmp_path / "labels.csv").write_text(
        "video,start_frame,end_frame\n" + "".join(f"v{i}.avi,280,290\n" for i in range(VIDEOS)))
    return d


@pytest.mark.slow
@pytest.mark.parametrize("executor", ["local", "dask"])
def test_sigkill_of_batch_leaves_no_worker(long_videos: Path, tmp_path: Path,
                                           executor: str) -> None:
    # A large retina: the workers are surely mid-video when the parent dies.
    proc = subprocess.Popen(
        [sys.executable, "-m", "afvnn_cli", "batch", str(long_videos), "--labels",
         str(tmp_path / "labels.csv"), "--jobs", "2", "--executor", executor, "-q",
         "--set", "width=256", "--set", "height=256", "--json", str(tmp_path / "r.json")],
        env={**os.environ, "CI": "1"}, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(_session(proc.pid)) < 3 and time.monotonic() < deadline:  # parent + 2 workers
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            time.sleep(0.1)
        workers = [p for p in _session(proc.pid) if p != proc.pid]
        assert len(workers) >= 2
        time.sleep(0.5)
        proc.kill()
        assert proc.wait() == -signal.SIGKILL  # killed mid-run, not already finished
        time.sleep(3)
        assert _session(proc.pid) == []
    finally:
        with_pids = _session(proc.pid)
        for pid in with_pids:  # never leave a process behind, even when the test fails
            os.kill(pid, signal.SIGKILL)


def _batch(videos: Path, tmp_path: Path, jobs: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "afvnn_cli", "batch", str(videos), "--labels",
         str(tmp_path / "labels.csv"), "--jobs", jobs, "-q", "--out", str(tmp_path / "out"),
         "--csv", "--set", "width=512", "--set", "height=512", "--json",
         str(tmp_path / "r.json")],
        env={**os.environ, "CI": "1"}, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        text=True, start_new_session=True)


@pytest.mark.slow
@pytest.mark.parametrize(("jobs", "sigints"), [("2", 1), ("2", 2), ("1", 1)])
def test_ctrl_c_leaves_the_json_and_the_files_agreeing(long_videos: Path, tmp_path: Path,
                                                       jobs: str, sigints: int) -> None:
    proc = _batch(long_videos, tmp_path, jobs)
    out = tmp_path / "out"
    try:
        deadline = time.monotonic() + 60
        # Mid-video: a worker's temporary CSV exists.
        while not list(out.glob(".afvnn-*.tmp")) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.02)
        # At once: a 64x64 clip takes well under 0.3 s, and the two queued videos must still
        # be queued when the Ctrl-C comes (a later one raced them on a loaded machine).
        for _ in range(sigints):
            os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole group
            time.sleep(0.05)
        _, stderr = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    time.sleep(0.5)  # a worker left running would write after the parent's exit
    doc = json.loads((tmp_path / "r.json").read_text())
    reported = {v["name"] for v in doc["videos"] if v["status"] == "ok"}
    on_disk = {p.stem + ".avi" for p in out.glob("*.csv")}
    assert reported == on_disk
    assert len(reported) < VIDEOS  # it was interrupted
    if sigints == 1 and jobs == "2":
        assert len(reported) >= 2  # the two running videos finished and are reported
    assert not list(out.glob(".afvnn-*")) or sigints == 2  # killed workers: cleaned next run
