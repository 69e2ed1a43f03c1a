"""Every bad input of docs/errors.md: its exit code and its one stderr line, never a traceback."""

from __future__ import annotations

import contextlib
import csv
import errno
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from click.testing import CliRunner, Result
from helpers import ground_approach_frames, looming_frames, write_video

from afvnn_cli import video_files
from afvnn_cli.cli.main import cli
from afvnn_cli.mcap_reader import read_mcap_metadata
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import Params
from afvnn_cli.pipeline import CHUNK_FRAMES, frames_from_arrays, run_frames
from afvnn_cli.video import VideoSource, gray, resize
from afvnn_cli.writers.base import RunInfo
from afvnn_cli.writers.csv_writer import CSVWriter

FPS = 25.0
# A directory no one may create files in, not even root (permission bits do not stop root).
READ_ONLY = Path("/sys") if os.geteuid() == 0 else None


def invoke(*args: str) -> Result:
    return CliRunner().invoke(cli, list(args), prog_name="afvnn")


def error_line(res: Result, code: int) -> str:
    """The one stderr line of a failed run, checked for exit code and the absence of a traceback."""
    assert res.exit_code == code, res.output
    assert isinstance(res.exception, SystemExit), res.exception  # never an escaped exception
    assert "Traceback" not in res.output
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("afvnn: error: ")
    return lines[0].removeprefix("afvnn: error: ")


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 30-frame MJPG approach at 64x64."""
    path = tmp_path_factory.mktemp("clip") / "clip.avi"
    return write_video(path, ground_approach_frames(n=30, size=64, contact=25), FPS)


def read_only_dir(tmp_path: Path) -> Path:
    if READ_ONLY is not None:
        return READ_ONLY
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    return ro


# --- sources that are not videos ------------------------------------------------------------


def test_missing_path(tmp_path: Path) -> None:
    missing = tmp_path / "nope.mp4"
    assert error_line(invoke("detect", str(missing)), 2) == f"video not found: {missing}"


def test_directory_given_as_video(tmp_path: Path) -> None:
    assert error_line(invoke("detect", str(tmp_path)), 2) == (
        f"is a directory, not a video: {tmp_path} (for every video in it: afvnn batch "
        f"{tmp_path})")


def test_unreadable_video(clip: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Root reads anything, so the denial is simulated where the check asks for it.
    monkeypatch.setattr(video_files.os, "access", lambda path, mode: False)
    assert error_line(invoke("detect", str(clip)), 2) == (
        f"cannot read video (permission denied): {clip}")


@pytest.mark.parametrize("content", [b"hello, not a video\n" * 10,
                                     np.random.default_rng(0).bytes(20000)],
                         ids=["text", "random-bytes"])
def test_undecodable_file(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "fake.mp4"
    path.write_bytes(content)
    assert error_line(invoke("detect", str(path)), 2) == f"cannot open video: {path}"


@pytest.mark.parametrize("name", ["still.png", "still.mp4", "still.jpg"])
def test_still_image_is_refused(tmp_path: Path, name: str) -> None:
    ext = ".jpg" if name.endswith(".jpg") else ".png"
    ok, data = cv2.imencode(ext, np.full((48, 64, 3), 90, np.uint8))
    assert ok
    path = tmp_path / name
    path.write_bytes(data.tobytes())  # OpenCV alone would call this a one-frame video
    line = error_line(invoke("detect", str(path), "--csv", str(tmp_path / "x.csv")), 2)
    kind = "JPEG" if ext == ".jpg" else "PNG"
    assert line.startswith(f"is a {kind} image, not a video: {path}")
    assert not (tmp_path / "x.csv").exists()


def test_zero_frame_video(tmp_path: Path) -> None:
    path = tmp_path / "empty.avi"
    cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), FPS, (64, 64)).release()
    assert path.stat().st_size > 0  # a real container, with no frame in it
    csv_path = tmp_path / "out.csv"
    line = error_line(invoke("detect", str(path), "--csv", str(csv_path)), 2)
    assert line == "no frames could be decoded from empty.avi"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty.avi"]  # no output, no temp


def test_truncated_avi_keeps_the_frames_before_the_damage(clip: Path, tmp_path: Path) -> None:
    data = clip.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    csv_path, mcap_path = tmp_path / "cut.csv", tmp_path / "cut.mcap"
    res = invoke("detect", str(cut), "--csv", str(csv_path), "--mcap", str(mcap_path))
    line = error_line(res, 1)
    rows = csv_rows(csv_path)
    assert 5 < len(rows) < 30 and list(rows[0]) == ["frame", "time_s", *AFVNNModel.columns]
    assert line == (f"cut.avi: decoding stopped at frame {len(rows)} of 30 (file truncated or "
                    "corrupt); the frames before it were processed")
    meta = read_mcap_metadata(mcap_path)
    assert meta["partial"] is True and meta["frames"] == len(rows)
    assert "partial result (video damaged)" in res.stdout


def test_corrupted_frames_mid_avi_are_decoded_as_far_as_possible(clip: Path,
                                                                 tmp_path: Path) -> None:
    data = bytearray(clip.read_bytes())
    at = len(data) // 3
    data[at : at + 2000] = bytes(2000)
    bad = tmp_path / "bad.avi"
    bad.write_bytes(bytes(data))
    csv_path = tmp_path / "bad.csv"
    res = invoke("detect", str(bad), "--csv", str(csv_path), "-q")
    # FFmpeg conceals the damage (a garbled or dropped frame); OpenCV cannot tell, nor can we.
    assert res.exit_code == 0 and res.stderr == ""
    assert 27 <= len(csv_rows(csv_path)) <= 30


def test_mp4_without_moov_is_refused(tmp_path: Path) -> None:
    path = write_video(tmp_path / "v.mp4", ground_approach_frames(n=20, size=64), fourcc="mp4v")
    data = path.read_bytes()
    assert data.rfind(b"moov") > len(data) // 2  # mp4v writes its index at the end
    path.write_bytes(data[: len(data) // 2])
    assert error_line(invoke("detect", str(path)), 2) == f"cannot open video: {path}"


@pytest.mark.slow
def test_whole_process_stderr_is_one_line(tmp_path: Path) -> None:
    """Through a real process: OpenCV and FFmpeg add nothing of their own to stderr."""
    path = tmp_path / "noise.mp4"
    path.write_bytes(np.random.default_rng(1).bytes(50000))
    proc = subprocess.run([sys.executable, "-m", "afvnn_cli", "detect", str(path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == f"afvnn: error: cannot open video: {path}\n"


# --- unusual but valid videos ---------------------------------------------------------------


def _cv_images(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make VideoSource open paths with OpenCV's image-sequence reader.

    Only that reader hands out frames as stored (16-bit, 4 channels, changing sizes);
    FFmpeg converts every frame to 8-bit BGR of the first frame's size.
    """
    real = cv2.VideoCapture
    monkeypatch.setattr(cv2, "VideoCapture", lambda source: real(source, cv2.CAP_IMAGES))


def test_frame_size_changing_midway_is_processed(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    for i in range(6):
        shape = (40, 48) if i < 3 else (90, 120)
        assert cv2.imwrite(str(tmp_path / f"f{i:03d}.png"), np.full(shape, 40 * i, np.uint8))
    _cv_images(monkeypatch)
    source = VideoSource(tmp_path / "f%03d.png", size=(32, 32))
    frames = list(source)
    assert [f.gray.shape for f in frames] == [(32, 32)] * 6  # every frame resized
    assert [int(f.gray[0, 0]) for f in frames] == [40 * i for i in range(6)]
    # Without a container fps the image reader reports -1: time is the frame index.
    assert source.fps is None and [f.time_s for f in frames] == [float(i) for i in range(6)]


def test_sixteen_bit_and_rgba_frames_from_files(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    deep = np.zeros((64, 64, 3), np.uint16)
    deep[..., 1] = 0x8000  # gray = 0.587 * 128
    alpha = np.zeros((64, 64, 4), np.uint8)
    alpha[..., 2], alpha[..., 3] = 200, 10  # gray = 0.299 * 200, whatever the alpha
    for i in range(3):
        assert cv2.imwrite(str(tmp_path / f"d{i:03d}.png"), deep)
        assert cv2.imwrite(str(tmp_path / f"a{i:03d}.png"), alpha)
    assert cv2.imread(str(tmp_path / "d000.png"), cv2.IMREAD_UNCHANGED).dtype == np.uint16
    _cv_images(monkeypatch)
    for pattern, level in (("d%03d.png", round(0.587 * 128)), ("a%03d.png", round(0.299 * 200))):
        frames = list(VideoSource(tmp_path / pattern, size=(32, 32)))
        assert len(frames) == 3
        assert all(f.gray.dtype == np.uint8 and np.all(f.gray == level) for f in frames)


@pytest.mark.parametrize(
    ("image", "level"),
    [
        (np.full((8, 8, 4), (0, 0, 200, 0), np.uint8), round(0.299 * 200)),  # BGRA
        (np.full((8, 8), 0xFF00, np.uint16), 0xFF),  # 16-bit: the high byte
        (np.full((8, 8, 3), (0, 0x4000, 0), np.uint16), round(0.587 * 0x40)),
        (np.full((8, 8), 300.0), 255),  # float: clipped
        (np.full((8, 8, 2), 77, np.uint8), 77),  # 2 channels: the first
    ],
    ids=["bgra", "gray16", "bgr16", "float", "two-channel"],
)
def test_gray_handles_depth_and_channels(image: np.ndarray, level: int) -> None:
    out = resize(gray(image), (4, 4))
    assert out.shape == (4, 4) and out.dtype == np.uint8 and out.flags.c_contiguous
    assert np.all(out == level)


@pytest.mark.parametrize("size", [(1, 1), (4000, 3000)], ids=["1x1", "4000x3000"])
def test_extreme_frame_sizes_are_resized(tmp_path: Path, size: tuple[int, int]) -> None:
    w, h = size
    n = 2 if w > 1000 else 12
    frames = [np.full((h, w), 20 * i, np.uint8) for i in range(n)]
    video = write_video(tmp_path / "v.avi", frames, FPS)
    csv_path, mcap_path = tmp_path / "v.csv", tmp_path / "v.mcap"
    res = invoke("detect", str(video), "--csv", str(csv_path), "--mcap", str(mcap_path), "-q")
    assert res.exit_code == 0, res.output
    rows = csv_rows(csv_path)
    assert len(rows) == n and all(math.isfinite(float(r["membrane_potential"])) for r in rows)
    meta = read_mcap_metadata(mcap_path)
    assert (meta["width"], meta["height"]) == (w, h)  # the input size; the model saw 128x128


def test_image_sequence_has_no_fps(tmp_path: Path) -> None:
    frames = tmp_path / "frames"
    frames.mkdir()
    for i, f in enumerate(looming_frames(6, size=32, contact=5)):
        cv2.imwrite(str(frames / f"f{i:03d}.png"), f)
    csv_path = tmp_path / "s.csv"
    res = invoke("detect", str(frames / "f%03d.png"), "--csv", str(csv_path))
    assert res.exit_code == 0, res.output
    assert [float(r["time_s"]) for r in csv_rows(csv_path)] == [float(i) for i in range(6)]
    assert "(video unknown fps)" in res.stdout


@pytest.mark.parametrize("fps", [0.0, math.nan, -1.0, math.inf])
def test_container_without_fps_gives_time_as_frame_index(clip: Path, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch,
                                                        fps: float) -> None:
    real = cv2.VideoCapture

    class NoFps:
        """A capture whose container claims ``fps`` (cv2.VideoCapture cannot be subclassed)."""

        def __init__(self, source: Any, *args: Any) -> None:
            self._cap = real(source, *args)

        def get(self, prop: int) -> float:
            return fps if prop == cv2.CAP_PROP_FPS else self._cap.get(prop)

        def __getattr__(self, name: str) -> Any:
            return getattr(self._cap, name)

    monkeypatch.setattr(cv2, "VideoCapture", NoFps)
    csv_path = tmp_path / "v.csv"
    res = invoke("detect", str(clip), "--csv", str(csv_path))
    assert res.exit_code == 0, res.output
    rows = csv_rows(csv_path)
    assert [float(r["time_s"]) for r in rows] == [float(i) for i in range(30)]
    assert "(video unknown fps)" in res.stdout


# --- parameter files ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "the file is empty; give at least one parameter"),
        ("# nothing but a comment\n", "the file is empty; give at least one parameter"),
        ("- 1\n- 2\n", "expected a mapping of parameter names to values"),
        ("0.3\n", "expected a mapping of parameter names to values"),
        ("tau: [\n", "not valid YAML at line 2"),
        ("tau: 0.3\nl: 5\ntau: 0.2\n", "'tau' given twice (again at line 3)"),
        ("gamma: 1\n", "unknown parameter 'gamma' (see 'afvnn params show')"),
        ("tau: big\n", "parameter 'tau': expected a number, got 'big'"),
        ("l: 2.5\n", "parameter 'l': expected an integer, got 2.5"),
        ("spike_at_zero: 1\n", "parameter 'spike_at_zero': expected true or false, got 1"),
        ("gaze_stabilisation: off\n", "parameter 'gaze_stabilisation': expected a string, got "
         "False (YAML reads yes, no, on and off as true or false: quote the word)"),
        ("tau: 0.6\n", "parameter 'tau': must be <= 0.5, got 0.6"),
        ("A_l: 0\n", "parameter 'A_l': must be > 0, got 0.0"),
        ("border: wrap\n", "parameter 'border': 'wrap' is not one of 'replicate', 'zero', "
                           "'mean-existing'"),
        ("width: 100\n", "parameter 'width': must be a multiple of 32, got 100"),
        ("S_p: 3\n", "parameter 'N_p': must be <= S_p (3), got 5"),
        ("lambda: 0.2\n", "parameter 'lambda': lambda*l must be < 1 (got 0.2*5 = 1)"),
        ("retina_pool_below_fps: 20\nwidth: 96\n",
         "parameter 'retina_pool_below_fps': the pooled retina must be a multiple of 32, so "
         "width and height must be multiples of 64 (got 96x128; retina_pool_below_fps: 0 "
         "keeps the full retina at every frame rate)"),
        ("ttc_onset_gate: 0.5\n", "parameter 'ttc_onset_gate': must be 0 (off) or more than 1, "
         "a factor, got 0.5"),
        ("ttc_local_onset_gate: 1\n", "parameter 'ttc_local_onset_gate': must be 0 (off) or "
         "more than 1, a factor, got 1"),
        ("ttc_collapse_gate: 0.3\n", "parameter 'ttc_collapse_gate': must be 0 (off) or more "
         "than 1, a factor, got 0.3"),
        ("alarm_rule: time-to-contact\nwidth: 32\nheight: 32\n",
         "parameter 'alarm_rule': a 32x32 retina has one direction block, whose expansion "
         "index is 0 by construction, so 'time-to-contact' could never alarm; use a retina "
         "of 64x32 or more, ttc_expansion_gate: -1 or ttc_local_threshold > 0"),
    ],
)
def test_bad_parameter_file(clip: Path, tmp_path: Path, text: str, message: str) -> None:
    params = tmp_path / "p.yaml"
    params.write_text(text)
    csv_path = tmp_path / "x.csv"
    line = error_line(invoke("detect", str(clip), "--params", str(params), "--csv",
                             str(csv_path)), 2)
    assert line == f"{params}: {message}"
    assert not csv_path.exists()


def test_missing_parameter_file(clip: Path, tmp_path: Path) -> None:
    missing = tmp_path / "none.yaml"
    line = error_line(invoke("detect", str(clip), "--params", str(missing)), 2)
    assert line == (f"parameter file not found: {missing} (shipped tables, usable by name: "
                    "forward-camera, lgmd, literal, table1)")


@pytest.mark.parametrize(
    ("assignment", "message"),
    [("tau=0.9", "--set: parameter 'tau': must be <= 0.5, got 0.9"),
     ("tau", "--set expects KEY=VALUE, got 'tau'"),
     ("nope=1", "--set: unknown parameter 'nope' (see 'afvnn params show')")],
)
def test_bad_set(clip: Path, assignment: str, message: str) -> None:
    assert error_line(invoke("detect", str(clip), "--set", assignment), 2) == message


def test_set_and_params_when_only_lgmd_runs_are_refused(clip: Path) -> None:
    assert error_line(invoke("detect", str(clip), "--model", "lgmd", "--set", "tau=0.3"), 2) \
        == "--set tau: a bare key is afvnn's, and afvnn is not run (--model lgmd); lgmd's " \
           "keys are lgmd.KEY"
    assert error_line(invoke("batch", str(clip.parent), "--labels", str(clip), "--model", "lgmd",
                             "--params", str(clip)), 2) \
        == "--params needs --model afvnn (or afvnn,lgmd) (see 'afvnn batch --help')"


# --- labels ---------------------------------------------------------------------------------


HEADER = "video,start_frame,end_frame\n"


@pytest.fixture
def folder(tmp_path: Path, clip: Path) -> Path:
    d = tmp_path / "videos"
    d.mkdir()
    (d / "clip.avi").symlink_to(clip)
    return d


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ("video,start_frame\nclip.avi,1\n", "{}: missing column(s) end_frame"),
        ("video,end_frame\nclip.avi,1\n", "{}: missing column(s) start_frame"),
        (f"{HEADER}clip.avi,9,3\n", "{}:2: end_frame 3 is before start_frame 9"),
        (f"{HEADER}clip.avi,-1,3\n", "{}:2: start_frame must be >= 0, got -1"),
        (f"{HEADER}clip.avi,1,2.5\n", "{}:2: end_frame must be a whole frame number, got '2.5'"),
        (f"{HEADER}clip.avi,1,\n", "{}:2: give both start_frame and end_frame, or neither"),
        (f"{HEADER}clip.avi,20,25\nclip.avi,020,25\n",
         "{}:3: the row clip.avi,20,25 is given twice (also line 2)"),
        (f"{HEADER}clip.avi,,\nclip.avi,,\n",
         "{}:3: the row clip.avi,, is given twice (also line 2)"),
    ],
)
def test_bad_labels(folder: Path, tmp_path: Path, rows: str, message: str) -> None:
    labels = tmp_path / "labels.csv"
    labels.write_text(rows)
    line = error_line(invoke("batch", str(folder), "--labels", str(labels), "--jobs", "1",
                             "-q"), 2)
    assert line == message.format(labels)


def test_labelled_video_missing_from_the_folder(folder: Path, tmp_path: Path) -> None:
    labels = tmp_path / "labels.csv"
    labels.write_text(f"{HEADER}clip.avi,20,25\ngone.avi,1,2\n")
    res = invoke("batch", str(folder), "--labels", str(labels), "--jobs", "1", "-q")
    assert error_line(res, 1) == "1 video(s) missing or not decodable"


def test_a_region_past_the_end_is_clipped_with_one_warning(folder: Path, clip: Path,
                                                          tmp_path: Path) -> None:
    labels = tmp_path / "labels.csv"
    end = "1" + "0" * 23  # scoring frame by frame never finished
    labels.write_text(f"{HEADER}clip.avi,20,{end}\n")
    warning = (f"afvnn: warning: {labels}: row clip.avi,20,{end} runs past the last frame "
               "of the video (29); scored as 20-29\n")
    out = tmp_path / "r.json"
    res = invoke("batch", str(folder), "--labels", str(labels), "--jobs", "1", "-q",
                 "--json", str(out))
    assert res.exit_code == 0 and res.stderr == warning
    metrics = json.loads(out.read_text())["videos"][0]["models"]["afvnn"]["metrics"]
    assert metrics["fn"] + metrics["tp"] == 10  # frames 20-29
    res = invoke("detect", str(clip), "--labels", str(labels), "--plot",
                 str(tmp_path / "p.png"), "-q")
    assert res.exit_code == 0 and res.stderr == warning


def test_detect_labels_without_the_video_warns_and_plots(clip: Path, tmp_path: Path) -> None:
    labels = tmp_path / "labels.csv"
    labels.write_text(f"{HEADER}other.avi,1,2\n")
    res = invoke("detect", str(clip), "--labels", str(labels), "--plot",
                 str(tmp_path / "p.png"), "-q")
    assert res.exit_code == 0
    assert res.stderr == (f"afvnn: warning: clip.avi is not in {labels}; plotting without "
                          "true regions\n")
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


# --- outputs --------------------------------------------------------------------------------


def test_output_directory_that_does_not_exist(clip: Path, tmp_path: Path) -> None:
    nowhere = tmp_path / "no" / "such"
    line = error_line(invoke("detect", str(clip), "--csv", str(nowhere / "x.csv")), 2)
    assert line == f"output directory does not exist: {nowhere}"
    line = error_line(invoke("detect", str(clip), "--out", str(nowhere / "d")), 2)
    assert line == f"--out: parent directory does not exist: {nowhere}"


@pytest.mark.parametrize("option", ["--csv", "--mcap", "--plot"])
def test_read_only_output_directory(clip: Path, tmp_path: Path, option: str) -> None:
    ro = read_only_dir(tmp_path)
    suffix = {"--csv": ".csv", "--mcap": ".mcap", "--plot": ".png"}[option]
    target = ro / f"afvnn-test{suffix}"
    other = tmp_path / "other.csv"
    extra = ["--csv", str(other)] if option != "--csv" else []
    line = error_line(invoke("detect", str(clip), option, str(target), *extra), 2)
    assert line in (f"cannot write {target}: Permission denied",
                    f"output directory is not writable: {ro}")
    # Refused before the first frame: no other output of the run is written.
    assert not target.exists() and not other.exists()
    assert not list(tmp_path.glob(".*.tmp"))


def test_unwritable_out_directory(clip: Path) -> None:
    assert error_line(invoke("detect", str(clip), "--out", "/proc/afvnn-x"), 2) == (
        "cannot create output directory /proc/afvnn-x: No such file or directory")


@pytest.mark.parametrize(("args", "message"), [
    (["-o", "{tmp}/missing/out"], "parent directory does not exist"),
    (["--csv", "{tmp}/a", "--mcap", "{tmp}/a"], "the csv and mcap outputs are the same file"),
    (["--mcap-frames"], "--mcap-frames needs --mcap or --out"),
    (["--labels", "{tmp}/l.csv"], "--labels is used by the plot"),
    (["--plot", "{tmp}/nodir/p.png"], "output directory does not exist"),
])
def test_bad_output_options_fail_before_decoding(tmp_path: Path, args: list[str],
                                                 message: str) -> None:
    video = write_video(tmp_path / "clip.avi", looming_frames(5), FPS)
    res = CliRunner().invoke(cli, ["detect", str(video), *[a.format(tmp=tmp_path) for a in args]])
    assert res.exit_code == 2
    assert message in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.avi"]


def test_full_disk_mid_run_aborts_every_output(clip: Path, tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    real_write = CSVWriter.write

    def write(self: CSVWriter, record: dict[str, Any], frame: Any = None) -> None:
        if record["frame"] == 10:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_write(self, record, frame)

    monkeypatch.setattr(CSVWriter, "write", write)
    out = tmp_path / "out"
    line = error_line(invoke("detect", str(clip), "--out", str(out)), 2)
    assert line == "cannot write output: No space left on device"
    assert not out.exists()  # csv, mcap, png and their temporaries gone; the new dir too
    assert sorted(p.name for p in tmp_path.iterdir()) == []


# --- interruption ---------------------------------------------------------------------------


@pytest.mark.slow
def test_ctrl_c_mid_video_keeps_the_frames_processed(tmp_path: Path) -> None:
    n = 6000
    video = write_video(tmp_path / "long.avi", looming_frames(n, size=64, contact=n - 10), FPS)
    csv_path, mcap_path = tmp_path / "long.csv", tmp_path / "long.mcap"
    # A large retina slows every frame, and the signal goes as soon as rows reach the disk
    # (a buffer's worth), so it lands mid-video however fast the machine: a fixed wait
    # let an idle machine finish first.
    proc = subprocess.Popen(
        [sys.executable, "-m", "afvnn_cli", "detect", str(video), "--csv", str(csv_path),
         "--mcap", str(mcap_path), "--set", "width=256", "--set", "height=256"],
        env={**os.environ, "CI": "1"}, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def writing() -> bool:
        for p in tmp_path.glob(".afvnn-*.tmp"):
            with contextlib.suppress(FileNotFoundError):  # renamed or removed meanwhile
                if p.stat().st_size >= 4096:
                    return True
        return False

    deadline = time.monotonic() + 60
    while not writing() and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stderr == "afvnn: error: interrupted; outputs hold the frames processed\n"
    rows = csv_rows(csv_path)
    assert 0 < len(rows) < n
    assert [int(r["frame"]) for r in rows] == list(range(len(rows)))
    meta = read_mcap_metadata(mcap_path)
    assert meta["partial"] is True and meta["frames"] == len(rows)
    assert "partial result (interrupted)" in stdout
    assert f": {len(rows)} frames" in stdout
    assert not list(tmp_path.glob(".*.tmp"))


class _Recorder:
    """A sink that counts its records; the first one sends the process a real SIGINT."""

    def __init__(self, interrupt_at: int | None = None):
        self.interrupt_at, self.frames, self.closed = interrupt_at, [], None

    def open(self, info: RunInfo) -> None: ...

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        if record["frame"] == self.interrupt_at:
            os.kill(os.getpid(), signal.SIGINT)
        self.frames.append(record["frame"])

    def close(self, partial: bool = False) -> None:
        self.closed = partial

    def abort(self) -> None:
        self.closed = "aborted"


def test_ctrl_c_during_a_write_stops_at_a_frame_boundary() -> None:
    """Ctrl-C landing inside one writer must not leave the writers a frame apart.

    Files step in chunks of CHUNK_FRAMES frames, so the run stops at the end of the
    chunk that was being written.
    """
    model = AFVNNModel(Params(width=32, height=32))
    n = 3 * CHUNK_FRAMES
    images = [np.full((32, 32), i % 250, np.uint8) for i in range(n)]
    info = RunInfo("mem", FPS, 32, 32, n, "afvnn", {}, ("frame", "time_s", *model.columns),
                   model.debug_columns)
    first, second = _Recorder(interrupt_at=4), _Recorder()
    result = run_frames(frames_from_arrays(images, FPS), info, model, [first, second])
    assert result.interrupted and result.partial
    assert first.frames == second.frames == result.table["frame"].tolist()
    assert first.frames == list(range(CHUNK_FRAMES))
    assert first.closed is True and second.closed is True
    # The handler is back: a Ctrl-C after the run is an ordinary KeyboardInterrupt.
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


class _InterruptedWhileOpening(CSVWriter):
    """A CSV writer that gets a real SIGINT once its temporary file exists, mid-open."""

    def open(self, info: RunInfo) -> None:
        super().open(info)
        os.kill(os.getpid(), signal.SIGINT)
        self.opened = True


def test_ctrl_c_while_a_sink_opens_leaves_no_temporary_file(tmp_path: Path) -> None:
    # The Ctrl-C is held until the sink has opened and is held by the run, which then
    # aborts it: before, the KeyboardInterrupt came out of open() and the temporary file
    # stayed (a CI run's Ctrl-C test of batch --jobs 1 once found one).
    model = AFVNNModel(Params(width=32, height=32))
    images = [np.full((32, 32), i, np.uint8) for i in range(8)]
    info = RunInfo("mem", FPS, 32, 32, len(images), "afvnn", {},
                   ("frame", "time_s", *model.columns), model.debug_columns)
    sink = _InterruptedWhileOpening(tmp_path / "out.csv")
    with pytest.raises(KeyboardInterrupt):
        run_frames(frames_from_arrays(images, FPS), info, model, [sink])
    assert sink.opened
    assert not list(tmp_path.iterdir())
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


class _BlockedWhileOpening:
    """A sink whose open blocks, as on an output FIFO that no reader has opened, and gets
    two real SIGINTs meanwhile (a user pressing Ctrl-C twice)."""

    def __init__(self) -> None:
        self.opened = False

    def open(self, info: RunInfo) -> None:
        os.kill(os.getpid(), signal.SIGINT)  # held: the opening goes on
        os.kill(os.getpid(), signal.SIGINT)  # the second stops it at once
        self.opened = True

    def write(self, record: dict[str, Any], frame: Any = None) -> None: ...

    def close(self, partial: bool = False) -> None: ...

    def abort(self) -> None: ...


def test_a_second_ctrl_c_stops_a_sink_that_blocks_in_its_open() -> None:
    model = AFVNNModel(Params(width=32, height=32))
    images = [np.full((32, 32), i, np.uint8) for i in range(4)]
    info = RunInfo("mem", FPS, 32, 32, len(images), "afvnn", {},
                   ("frame", "time_s", *model.columns), model.debug_columns)
    sink = _BlockedWhileOpening()
    with pytest.raises(KeyboardInterrupt):
        run_frames(frames_from_arrays(images, FPS), info, model, [sink])
    assert not sink.opened
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_camera_that_does_not_open() -> None:
    assert error_line(invoke("detect", "7"), 2) == "cannot open camera: 7"


def test_debug_shows_the_traceback(tmp_path: Path) -> None:
    res = invoke("--debug", "detect", str(tmp_path / "nope.mp4"))
    assert res.exit_code == 2
    assert "Traceback (most recent call last)" in res.stderr
    assert "VideoError: video not found" in res.stderr
    assert res.stderr.splitlines()[-1] == f"afvnn: error: video not found: {tmp_path}/nope.mp4"

