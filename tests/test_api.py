"""The notebook API: detect() on arrays, iterables and paths; params as table, dict or YAML;
RunResult's repr and plot(); a model's step refuses frames it cannot read."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import pytest
from helpers import ground_approach_frames, read_video, write_video

import afvnn_cli
from afvnn_cli.models import make_model
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import Params
from afvnn_cli.pipeline import run
from afvnn_cli.writers.plot import PlotWriter

FPS = 25.0


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[np.ndarray]]:
    """A video of an approaching ball at 160x120 and its frames as OpenCV decodes them (BGR)."""
    frames = [cv2.resize(f, (160, 120)) for f in ground_approach_frames(60)]
    path = write_video(tmp_path_factory.mktemp("api") / "ball.avi", frames, FPS)
    return path, read_video(path)[0]


def test_an_array_of_the_frames_gives_what_the_file_gives(clip) -> None:
    path, bgr = clip
    from_file = afvnn_cli.detect(path)
    assert len(from_file) == 60 and afvnn_cli.collision_regions(from_file)
    pd.testing.assert_frame_equal(afvnn_cli.detect(np.stack(bgr), fps=FPS), from_file)
    gray = np.stack([cv2.cvtColor(b, cv2.COLOR_BGR2GRAY) for b in bgr])
    pd.testing.assert_frame_equal(afvnn_cli.detect(gray, fps=FPS), from_file)
    # A list, a generator: the same; without fps, time_s is the frame index.
    pd.testing.assert_frame_equal(afvnn_cli.detect(list(bgr), fps=FPS), from_file)
    from_gen = afvnn_cli.detect(b for b in bgr)
    assert from_gen["time_s"].tolist() == [float(i) for i in range(60)]
    assert from_gen.drop(columns="time_s").equals(from_file.drop(columns="time_s"))


@pytest.mark.parametrize(("params", "want"), [
    ({"tau": 0.3}, Params().replace(tau=0.3)),
    ("literal", afvnn_cli.load_params("literal")),
    (Params().replace(S_p=6, N_p=4), Params().replace(S_p=6, N_p=4)),
])
def test_params_as_dict_name_or_table(clip, params, want) -> None:
    frames = np.stack(clip[1])
    pd.testing.assert_frame_equal(afvnn_cli.detect(frames, params=params),
                                  afvnn_cli.detect(frames, params=want))
    assert run(frames, params).info.params == want.to_dict()


def test_params_yaml_path_and_the_lgmd_model(clip, tmp_path: Path) -> None:
    frames = np.stack(clip[1])
    yaml_file = tmp_path / "p.yaml"
    yaml_file.write_text("tau: 0.3\n")
    assert run(frames, str(yaml_file)).info.params["tau"] == 0.3
    lgmd = afvnn_cli.detect(frames, params={"T_s": 0.8}, model="lgmd")
    assert list(lgmd.columns) == ["frame", "time_s", "membrane_potential", "threshold", "spike",
                                  "ffi", "alarm"]
    assert (lgmd["threshold"] == 0.8).all()


def test_params_of_the_wrong_kind_are_refused(clip) -> None:
    frames = np.stack(clip[1])
    with pytest.raises(TypeError, match="params must be a Params, a dict"):
        afvnn_cli.detect(frames, params=0.3)
    with pytest.raises(TypeError, match="params is a Params, but model 'lgmd' reads LgmdParams"):
        afvnn_cli.detect(frames, params=Params(), model="lgmd")
    with pytest.raises(afvnn_cli.errors.ParamError, match="unknown parameter 'taux'"):
        afvnn_cli.detect(frames, params={"taux": 0.3})


@pytest.mark.parametrize(("source", "message"), [
    (np.zeros((5, 8)), r"must be \(T, H, W\) or \(T, H, W, 3\), got shape \(5, 8\)"),
    (np.zeros((0, 8, 8)), "no frames: the array is empty"),
    ([], "no frames: the iterable is empty"),
    ([np.zeros((8, 8)), np.zeros((9, 8))], "frame 1: 8x9, but the first frame is 8x8"),
    ([np.zeros((8, 8)), np.zeros(8)], r"frame 1: expected an image of shape \(H, W\)"),
    ([np.array([["a"]])], "frame 0: expected gray levels"),
])
def test_bad_in_memory_frames_say_what_is_wrong(source, message) -> None:
    with pytest.raises(ValueError, match=message):
        afvnn_cli.detect(source)


def test_run_result_repr_is_short_and_plot_is_the_png(clip, tmp_path: Path) -> None:
    frames = np.stack(clip[1])
    png = tmp_path / "run.png"
    result = run(frames, sinks=[PlotWriter(png)], fps=FPS)
    text = repr(result)
    assert text == (f"RunResult(source='frames', model='afvnn', frames=60, "
                    f"regions={result.regions})")
    assert result.regions and len(text) < 120
    fig = result.plot()
    again = tmp_path / "again.png"
    fig.savefig(again, format="png", dpi=100)
    assert np.array_equal(cv2.imread(str(again)), cv2.imread(str(png)))


@pytest.mark.parametrize("name", ["afvnn", "lgmd"])
def test_step_refuses_frames_it_cannot_read(name: str) -> None:
    model = make_model(name)
    size = r"\(1, 128, 128\)" if name == "afvnn" else r"\(1, height, width\)"
    one = r"got \(128, 128\) \(one gray frame: pass frame\[None\]\)"
    with pytest.raises(ValueError, match=rf"{name}.step needs frames of shape {size}, {one}"):
        model.step(np.zeros((128, 128)))
    with pytest.raises(ValueError, match=r"got \(2, 128, 128\)"):
        model.step(np.zeros((2, 128, 128)))  # two streams to a one-stream model
    with pytest.raises(ValueError, match="needs a NumPy array"):
        model.step([[0] * 128] * 128)
    with pytest.raises(ValueError, match="dtype <U1"):
        model.step(np.full((1, 128, 128), "a"))
    assert model.step(np.zeros((1, 128, 128), np.uint8))["alarm"].shape == (1,)


def test_afvnn_step_refuses_another_size() -> None:
    """AFVNN's layers are built for its table's size (LGMD's arithmetic takes any size)."""
    with pytest.raises(ValueError, match=r"afvnn.step needs frames of shape \(1, 128, 128\), "
                                         r"got \(1, 96, 96\) \(frames must be gray"):
        make_model("afvnn").step(np.zeros((1, 96, 96)))


def test_lgmd_table_by_dict_equals_the_table() -> None:
    assert afvnn_cli.pipeline.as_table("lgmd", {"T_s": 0.8}) == LgmdParams().replace(T_s=0.8)
