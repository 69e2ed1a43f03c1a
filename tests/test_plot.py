"""The PNG plot sink and the CLI's output options (-o, --plot, --labels)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
from click.testing import CliRunner, Result
from helpers import FPS, ScriptedModel, images, looming_frames, scripted_info, write_video
from matplotlib.colors import to_rgb

from afvnn_cli.cli.detect import score_note
from afvnn_cli.cli.main import cli
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.lgmd import LgmdModel
from afvnn_cli.pipeline import frames_from_arrays, run_frames, run_frames_multi
from afvnn_cli.video import Frame
from afvnn_cli.writers.plot import (
    ALARM_COLOR,
    SHADE_ALPHA,
    TRUTH_COLOR,
    MultiPlotWriter,
    PlotWriter,
)


def shade_pixels(png: np.ndarray, color: str, tol: int = 6) -> int:
    """Pixels within ``tol`` of ``color`` shaded at SHADE_ALPHA over the white background."""
    rgb = np.array(to_rgb(color)) * SHADE_ALPHA + (1 - SHADE_ALPHA)
    bgr = np.round(rgb[::-1] * 255)
    return int((np.abs(png.astype(float) - bgr).max(axis=2) <= tol).sum())


def plot_scripted(path: Path, alarms: list[int],
                  true_regions: list[tuple[int, int]] | None) -> np.ndarray:
    model = ScriptedModel(alarms)
    sink = PlotWriter(path, true_regions, "note")
    run_frames(frames_from_arrays(images(len(alarms)), FPS), scripted_info(model, len(alarms)),
               model, [sink])
    png = cv2.imread(str(path))
    assert png is not None
    return png


ALARMS = [0] * 5 + [1] * 6 + [0] * 29  # alarm region 5-10 of 40 frames


def test_png_has_the_stated_size_and_is_not_blank(tmp_path: Path) -> None:
    video = write_video(tmp_path / "clip.avi", looming_frames(40), FPS)
    png_path = tmp_path / "clip.png"
    res = CliRunner().invoke(cli, ["detect", str(video), "--plot", str(png_path), "-q"])
    assert res.exit_code == 0, res.output
    png = cv2.imread(str(png_path))
    assert png.shape == (700, 1200, 3)
    assert png.std() > 20  # a white page has 0; curves, text and axes lift it well above


def test_custom_size(tmp_path: Path) -> None:
    model = ScriptedModel([0] * 10)
    sink = PlotWriter(tmp_path / "s.png", size=(640, 480))
    run_frames(frames_from_arrays(images(10), FPS), scripted_info(model, 10), model, [sink])
    assert cv2.imread(str(tmp_path / "s.png")).shape == (480, 640, 3)


def test_alarm_and_true_regions_have_their_own_colours(tmp_path: Path) -> None:
    with_truth = plot_scripted(tmp_path / "t.png", ALARMS, [(25, 32)])
    # Each region is ~150 px wide in both panels; far more than legend swatches.
    assert shade_pixels(with_truth, ALARM_COLOR) > 5000
    assert shade_pixels(with_truth, TRUTH_COLOR) > 5000
    without = plot_scripted(tmp_path / "n.png", ALARMS, None)
    assert shade_pixels(without, ALARM_COLOR) > 5000
    assert shade_pixels(without, TRUTH_COLOR) < 50
    no_alarm = plot_scripted(tmp_path / "z.png", [0] * 40, [(25, 32)])
    assert shade_pixels(no_alarm, ALARM_COLOR) < 500  # the legend swatch only


def test_score_note_figures() -> None:
    # True 30-38 (9 frames), detected 31-33: 3 of 9 alarmed, all inside -> found.
    note = score_note([(30, 38)])([(31, 33)], 100, FPS)
    assert note.startswith("success 100%, precision 1.00, recall 0.33, F1 0.50")
    assert "latency 7 frames" in note and note.endswith("false alarms 0")
    assert score_note([])([(5, 6)], 50, FPS) == "negative video: false alarms 1"


def detect_with_labels(tmp_path: Path, name: str, label_row: str, *args: str) -> Result:
    """``afvnn detect`` on a 30-frame clip called ``name`` with a one-row labels file."""
    video = write_video(tmp_path / name, looming_frames(30), FPS)
    labels = tmp_path / "labels.csv"
    labels.write_text(f"video,start_frame,end_frame\n{label_row}\n")
    return CliRunner().invoke(cli, ["detect", str(video), "--labels", str(labels), "-q", *args])


def test_out_dir_writes_all_three_from_one_pass(tmp_path: Path) -> None:
    out = tmp_path / "results"
    res = detect_with_labels(tmp_path, "my clip.avi", "my clip.avi,20,28", "-o", str(out))
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        "my_clip.csv", "my_clip.mcap", "my_clip.png"]
    png = cv2.imread(str(out / "my_clip.png"))
    assert shade_pixels(png, TRUTH_COLOR) > 5000


def test_unknown_video_in_labels_warns_and_plots_without_truth(tmp_path: Path) -> None:
    png_path = tmp_path / "p.png"
    res = detect_with_labels(tmp_path, "clip.avi", "other.avi,5,9", "--plot", str(png_path))
    assert res.exit_code == 0
    assert "warning: clip.avi is not in" in res.stderr
    assert shade_pixels(cv2.imread(str(png_path)), TRUTH_COLOR) < 50


def test_created_out_dir_is_removed_when_the_video_fails(tmp_path: Path) -> None:
    res = CliRunner().invoke(cli, ["detect", str(tmp_path / "none.avi"), "-o",
                                   str(tmp_path / "out")])
    assert res.exit_code == 2 and "video not found" in res.stderr
    assert not (tmp_path / "out").exists()


def test_interrupted_run_still_plots_and_failed_run_does_not(tmp_path: Path) -> None:
    model = ScriptedModel(ALARMS)

    def cut() -> Iterator[Frame]:
        for f in frames_from_arrays(images(40), FPS):
            if f.index == 20:
                raise KeyboardInterrupt
            yield f

    sink = PlotWriter(tmp_path / "cut.png")
    result = run_frames(cut(), scripted_info(model, 40), model, [sink])
    assert result.partial and cv2.imread(str(tmp_path / "cut.png")).shape == (700, 1200, 3)
    assert sink.figure().axes[0].get_xlim() == (-0.5, 19.5)  # frames 0-19 only
    sink = PlotWriter(tmp_path / "fail.png")
    sink.open(scripted_info(model, 40))
    sink.abort()
    assert not (tmp_path / "fail.png").exists()


class ScriptedLgmd(ScriptedModel):
    """LGMD's columns, scripted like ScriptedModel."""

    name = "lgmd"
    columns = LgmdModel.columns
    debug_columns = LgmdModel.debug_columns
    style = LgmdModel.style


def test_two_models_share_one_png_with_both_alarm_colours(tmp_path: Path) -> None:
    afvnn, lgmd = ScriptedModel(ALARMS), ScriptedLgmd([0] * 20 + [1] * 8 + [0] * 12)
    plot = MultiPlotWriter(tmp_path / "both.png", ["afvnn", "lgmd"], [(25, 32)])
    run_frames_multi(frames_from_arrays(images(40), FPS),
                     [scripted_info(m, 40) for m in (afvnn, lgmd)], [afvnn, lgmd],
                     [[plot.sink("afvnn")], [plot.sink("lgmd")]])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["both.png"]
    png = cv2.imread(str(tmp_path / "both.png"))
    assert png.shape == (900, 1200, 3)
    # AFVNN's alarm (5-10) in its panel and the direction panel, LGMD's (20-27) in its own.
    assert shade_pixels(png, AFVNNModel.style.alarm_color) > 5000
    assert shade_pixels(png, LgmdModel.style.alarm_color) > 5000
    fig = plot.figure()
    top, middle, bottom = fig.axes[:3]
    assert [line.get_label() for line in top.get_lines()][:2] == [
        "membrane potential Y_lob", "threshold"]
    assert [line.get_label() for line in middle.get_lines()][:2] == [
        "LGMD potential κ", "spike threshold T_s"]
    assert bottom.get_ylabel() == "direction"
    title = fig.texts[0].get_text()
    assert "AFVNN alarms 5-10" in title and "LGMD alarms 20-27" in title


def test_two_model_plot_is_not_written_when_the_run_fails(tmp_path: Path) -> None:
    afvnn, lgmd = ScriptedModel(ALARMS), ScriptedLgmd(ALARMS)
    plot = MultiPlotWriter(tmp_path / "both.png", ["afvnn", "lgmd"])
    for model in (afvnn, lgmd):
        plot.sink(model.name).open(scripted_info(model, 40))
    plot.sink("afvnn").close()
    plot.sink("lgmd").abort()
    assert not (tmp_path / "both.png").exists()


def test_detect_with_two_models_writes_one_plot(tmp_path: Path) -> None:
    video = write_video(tmp_path / "clip.avi", looming_frames(30), FPS)
    res = CliRunner().invoke(cli, ["detect", str(video), "--model", "afvnn,lgmd", "--plot",
                                   str(tmp_path / "both.png"), "--csv", str(tmp_path / "r.csv")])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "both.png", "clip.avi", "r.afvnn.csv", "r.lgmd.csv"]
    assert cv2.imread(str(tmp_path / "both.png")).shape == (900, 1200, 3)
