"""Pipes and CI logs: nothing cropped off a table, '-' for stdout, a JSON summary, the bare
command's help, CI=false, plot formats and a readable plot legend."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from helpers import ground_approach_frames, write_labels_csv, write_video
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

import afvnn_cli
from afvnn_cli.cli.common import in_ci
from afvnn_cli.cli.main import cli
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.pipeline import frames_from_arrays, run, run_frames
from afvnn_cli.writers.plot import (
    ALARM_COLOR,
    SPIKE_COLOR,
    TRUTH_COLOR,
    TRUTH_HATCH,
    PlotWriter,
)

FPS = 25.0


@pytest.fixture(scope="module")
def clips(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("pipes")
    (d / "f").mkdir()
    name = "ball_with_a_long_name_for_the_table.avi"
    write_video(d / "f" / name, ground_approach_frames(60), FPS)
    (d / "labels.csv").write_text("video,start_frame,end_frame\n"
                                  "ball_with_a_long_name_for_the_table.avi,44,50\n")
    return d


def invoke(*args: str):
    return CliRunner().invoke(cli, list(args), prog_name="afvnn")


def test_a_batch_table_in_a_pipe_keeps_every_column(clips: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    proc = subprocess.run([sys.executable, "-m", "afvnn_cli", "batch", str(clips / "f"),
                           "--labels", str(clips / "labels.csv"), "--model", "afvnn,lgmd",
                           "--jobs", "1"], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    header = next(line for line in proc.stdout.splitlines() if "video" in line)
    for column in ("AFVNN latency", "AFVNN false alarms", "LGMD regions", "LGMD false alarms"):
        assert column in header
    assert "ball_with_a_long_name_for_the_table.avi" in proc.stdout  # not folded
    assert "…" not in proc.stdout
    assert len(header) > 80


def test_csv_dash_is_stdout_and_the_summary_goes_to_stderr(clips: Path, tmp_path: Path) -> None:
    video = str(clips / "f" / "ball_with_a_long_name_for_the_table.avi")
    res = invoke("detect", video, "--csv", "-")
    assert res.exit_code == 0, res.output
    to_file = tmp_path / "run.csv"
    assert invoke("detect", video, "--csv", str(to_file), "-q").exit_code == 0
    assert res.stdout == to_file.read_text()
    assert "frames (video 25 fps)" in res.stderr and "wrote" not in res.stderr
    both = invoke("detect", video, "--csv", "-", "--model", "afvnn,lgmd")
    assert both.exit_code == 2 and "--csv - writes one model's CSV" in both.stderr


def test_detect_json_summary(clips: Path, tmp_path: Path) -> None:
    video = clips / "f" / "ball_with_a_long_name_for_the_table.avi"
    res = invoke("detect", str(video), "--json", "-", "--labels", str(clips / "labels.csv"),
                 "--model", "afvnn,lgmd")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    results = {m: run(video, model=m) for m in ("afvnn", "lgmd")}
    assert summary["format"] == "afvnn-detect" and summary["frames"] == 60
    assert summary["fps"] == FPS and summary["truth"] == [[44, 50]]
    assert summary["seconds"] > 0 and summary["frames_per_s"] > 0
    for m, r in results.items():
        got = summary["models"][m]
        assert [(g["start"], g["end"]) for g in got["regions"]] == r.regions
        assert [g["start_s"] for g in got["regions"]] == [a / FPS for a, _ in r.regions]
        assert got["metrics"]["tp"] + got["metrics"]["fn"] == 7  # frames 44-50
    assert "collision regions" in res.stderr  # the human summary, out of the way
    path = tmp_path / "s.json"
    assert invoke("detect", str(video), "--json", str(path), "-q").exit_code == 0
    saved = json.loads(path.read_text())
    assert "metrics" not in saved["models"]["afvnn"] and saved["outputs"] == [str(path)]


def _paced(folder: Path) -> dict[Path, dict[str, int]]:
    """Three videos of one approach and the retina forward-camera ends on for each.

    forward-camera pools 2x2 pixels below 28 fps of the network's steps; table1 never.
    """
    folder.mkdir(exist_ok=True)
    rng = np.random.default_rng(0)
    frames = [np.clip(f + rng.normal(0, 3, f.shape), 0, 255).astype(np.uint8)
              for f in ground_approach_frames(40)]
    slow = write_video(folder / "slow.avi", frames, 12.5)
    fast = write_video(folder / "fast.avi", frames, 30.0)
    # 15 fps content in a 30 fps file: the network steps at 15 fps once 8 gaps are seen.
    doubled = write_video(folder / "doubled.avi", [frames[i // 2] for i in range(80)], 30.0)
    return {slow: {"pixels": 2, "from_frame": 0}, fast: {"pixels": 1, "from_frame": 0},
            doubled: {"pixels": 2, "from_frame": 16}}


def test_detect_says_which_retina_ran(tmp_path: Path) -> None:
    paced = _paced(tmp_path)
    for video, pool in paced.items():
        res = invoke("detect", str(video), "--params", "forward-camera", "--json", "-")
        assert res.exit_code == 0, res.output
        assert json.loads(res.stdout)["models"]["afvnn"]["retina_pool"] == pool, video.name
        line = f"retina pooled 2x2 pixels per photoreceptor from frame {pool['from_frame']}"
        assert (line in res.stderr) is (pool["pixels"] == 2), res.stderr
    slow = next(iter(paced))
    res = invoke("detect", str(slow), "--json", "-", "--model", "afvnn,lgmd")
    models = json.loads(res.stdout)["models"]
    assert "retina_pool" not in models["afvnn"] and "retina_pool" not in models["lgmd"]
    assert "retina pooled" not in res.stderr


def test_batch_says_which_retina_ran(tmp_path: Path) -> None:
    paced = _paced(tmp_path / "videos")
    labels = write_labels_csv(tmp_path / "labels.csv", [(v.name, 30, 39) for v in paced])
    doc = tmp_path / "results.json"
    both = ("--params", "forward-camera", "--model", "afvnn,lgmd",
            "--set", "lgmd.gaze_stabilisation=translation", "--set", "lgmd.black_bars=crop",
            "--labels", str(labels))
    res = invoke("batch", str(tmp_path / "videos"), *both, "--jobs", "2", "--json", str(doc))
    assert res.exit_code == 0, res.output
    videos = {v["name"]: v["models"] for v in json.loads(doc.read_text())["videos"]}
    assert {name: m["afvnn"]["retina_pool"] for name, m in videos.items()} == {
        video.name: pool for video, pool in paced.items()}
    assert not any("retina_pool" in m["lgmd"] for m in videos.values())
    # A resumed batch keeps what the finished videos said.
    res = invoke("batch", str(tmp_path / "videos"), *both, "--json", str(doc), "--resume")
    assert res.exit_code == 0, res.output
    assert {v["name"]: v["models"] for v in json.loads(doc.read_text())["videos"]} == videos
    table1 = tmp_path / "table1.json"
    assert invoke("batch", str(tmp_path / "videos"), "--labels", str(labels),
                  "--json", str(table1)).exit_code == 0
    assert not any("retina_pool" in v["models"]["afvnn"]
                   for v in json.loads(table1.read_text())["videos"])


def test_batch_json_dash_prints_the_document(clips: Path) -> None:
    res = invoke("batch", str(clips / "f"), "--labels", str(clips / "labels.csv"),
                 "--json", "-", "--jobs", "1")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["format"] == "afvnn-batch-results" and len(doc["videos"]) == 1
    assert "afvnn batch results" in res.stderr
    resumed = invoke("batch", str(clips / "f"), "--labels", str(clips / "labels.csv"),
                     "--json", "-", "--resume")
    assert resumed.exit_code == 2 and "not '-'" in resumed.stderr


def test_bare_afvnn_prints_the_help_plainly() -> None:
    res = invoke()
    assert res.exit_code == 0
    assert res.stdout.startswith("Usage: afvnn [OPTIONS] COMMAND") and "detect" in res.stdout
    assert "error:" not in res.output and res.stderr == ""


@pytest.mark.parametrize(("value", "ci"), [("true", True), ("1", True), ("yes", True),
                                           ("false", False), ("0", False), ("", False),
                                           ("False", False), (None, False)])
def test_ci_false_is_not_ci(value: str | None, ci: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    if value is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", value)
    assert in_ci() is ci


@pytest.mark.parametrize(("suffix", "magic"), [(".pdf", b"%PDF"), (".svg", b"<?xml"),
                                               (".png", b"\x89PNG")])
def test_plot_is_written_in_the_format_of_its_suffix(clips: Path, tmp_path: Path,
                                                     suffix: str, magic: bytes) -> None:
    path = tmp_path / f"plot{suffix}"
    video = str(clips / "f" / "ball_with_a_long_name_for_the_table.avi")
    assert invoke("detect", video, "--plot", str(path), "-q").exit_code == 0
    assert path.read_bytes().startswith(magic)


def test_an_unknown_plot_format_is_refused_before_the_run(clips: Path, tmp_path: Path) -> None:
    video = str(clips / "f" / "ball_with_a_long_name_for_the_table.avi")
    res = invoke("detect", video, "--plot", str(tmp_path / "p.gif"))
    assert res.exit_code == 2 and "cannot write a plot as '.gif'" in res.stderr
    assert not list(tmp_path.iterdir())


def _figure(truth: list[tuple[int, int]] | None):
    writer = PlotWriter(None, truth)
    frames = ground_approach_frames(60)
    run_frames(frames_from_arrays(frames, FPS), afvnn_cli.run(np.stack(frames[:2])).info,
               AFVNNModel(), [writer])
    return writer.figure()


def test_legend_spikes_shading_and_a_threshold_above_the_axis() -> None:
    fig = _figure([(44, 50)])
    top = fig.axes[0]
    legend = {t.get_text(): h for t, h in zip(top.get_legend().get_texts(),
                                               top.get_legend().legend_handles, strict=True)}
    spike, potential = legend["spike"], legend["membrane potential Y_lob"]
    # A tick, not a line like the potential's.
    assert isinstance(spike, Line2D) and spike.get_linestyle() == "None"
    assert spike.get_marker() == "|" and spike.get_color() == SPIKE_COLOR
    assert potential.get_linestyle() == "-"
    # Eq. (9)'s threshold jumps above the axis on this approach: marked, and named in the legend.
    ymax = top.get_ylim()[1]
    threshold = next(line for line in top.get_lines() if line.get_label() == "threshold")
    assert np.nanmax(threshold.get_ydata()) > ymax
    assert "threshold above the axis" in legend
    # Orange alarm, hatched blue truth: apart for colour-blind readers, and where they overlap.
    assert isinstance(legend["true region"], Patch) and legend["true region"].get_hatch()
    spans = [p for p in top.patches if isinstance(p, Rectangle)]
    hatched = [p for p in spans if p.get_hatch() == TRUTH_HATCH]
    assert hatched and all(np.allclose(p.get_facecolor()[:3], _rgb(TRUTH_COLOR)) for p in hatched)
    assert any(np.allclose(p.get_facecolor()[:3], _rgb(ALARM_COLOR)) for p in spans)


def _rgb(color: str) -> tuple[float, ...]:
    from matplotlib.colors import to_rgb

    return to_rgb(color)
