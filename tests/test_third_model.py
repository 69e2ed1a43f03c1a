"""A third model, defined and registered here alone, runs through every output and report.

``tiny`` is a frame-difference detector: ``change`` is the mean absolute change
of the gray frame times ``gain`` (0 on the first frame), a spike and an alarm
whenever ``change > level``. On a clip of noise, where every frame differs from the
last, its one alarm region is therefore frames 1 to the end.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner, Result
from helpers import write_video

from afvnn_cli.cli.main import cli
from afvnn_cli.mcap_reader import read_mcap, read_mcap_metadata
from afvnn_cli.models import MODELS, PlotStyle
from afvnn_cli.params import ParamTable, _p

N = 12
TINY_COLOR = "#11aa11"


@dataclass(frozen=True)
class TinyParams(ParamTable):
    gain: float = _p(1.0, "scale of the change", lo=0, lo_open=True)
    level: float = _p(0.0, "alarm when the change exceeds this", lo=0)
    width: int = _p(128, "input width", lo=8, hi=4096)
    height: int = _p(128, "input height", lo=8, hi=4096)


class TinyModel:
    name = "tiny"
    table = TinyParams
    style = PlotStyle(alarm_color=TINY_COLOR, potential_label="tiny change",
                      threshold_label="tiny level", potential="change", threshold="level")
    columns = ("change", "level", "spike", "alarm")
    debug_columns = ("mean",)

    def __init__(self, params: TinyParams | None = None, batch: int = 1):
        self.params = params or TinyParams()
        self.batch = batch
        self.reset()

    @property
    def frame_size(self) -> tuple[int, int]:
        return self.params.width, self.params.height

    def reset(self) -> None:
        self._last: np.ndarray | None = None

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        f = frames.astype(np.float64) / 255
        last = f if self._last is None else self._last
        self._last = f
        change = np.abs(f - last).mean(axis=(1, 2)) * self.params.gain
        alarm = (change > self.params.level).astype(np.int64)
        return {"change": change, "level": np.full(change.shape, self.params.level),
                "spike": alarm, "alarm": alarm, "mean": f.mean(axis=(1, 2))}


@pytest.fixture(autouse=True)
def tiny(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(MODELS, "tiny", TinyModel)


@pytest.fixture
def clip(tmp_path: Path) -> Path:
    videos = tmp_path / "videos"
    videos.mkdir()
    (tmp_path / "labels.csv").write_text(f"video,start_frame,end_frame\nloom.avi,4,{N - 1}\n")
    rng = np.random.default_rng(0)
    noise = [rng.integers(0, 256, (128, 128), dtype=np.uint8) for _ in range(N)]
    return write_video(videos / "loom.avi", noise)


def invoke(*args: str) -> Result:
    return CliRunner().invoke(cli, list(args))


def shaded(png: Path, color: str) -> int:
    """Pixels of ``png`` shaded in ``color`` at the plot's alpha (0.25 over white)."""
    rgb = np.array([int(color[i:i + 2], 16) for i in (1, 3, 5)]) * 0.25 + 255 * 0.75
    img = cv2.imread(str(png)).astype(float)
    return int((np.abs(img - rgb[::-1]).max(axis=2) <= 6).sum())


def test_detect_writes_csv_mcap_and_png_of_the_third_model(clip: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = invoke("detect", str(clip), "--model", "afvnn,tiny", "--set", "tiny.gain=2",
                 "--set", "tau=0.3", "--out", str(out), "-q")
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == [
        "loom.afvnn.csv", "loom.afvnn.mcap", "loom.png", "loom.tiny.csv", "loom.tiny.mcap"]
    table = pd.read_csv(out / "loom.tiny.csv")
    assert list(table.columns) == ["frame", "time_s", "change", "level", "spike", "alarm"]
    assert table["alarm"].tolist() == [0] + [1] * (N - 1)
    pd.testing.assert_frame_equal(read_mcap(out / "loom.tiny.mcap"), table)
    meta = read_mcap_metadata(out / "loom.tiny.mcap")
    assert meta["model"] == "tiny" and meta["params"]["gain"] == 2.0
    assert read_mcap_metadata(out / "loom.afvnn.mcap")["params"]["tau"] == 0.3
    png = out / "loom.png"
    assert cv2.imread(str(png)).shape == (900, 1200, 3)
    assert shaded(png, TINY_COLOR) > 1000


def test_set_reaches_the_third_model_and_is_checked(clip: Path, tmp_path: Path) -> None:
    csv = tmp_path / "t.csv"
    res = invoke("detect", str(clip), "--model", "tiny", "--set", "tiny.level=2", "--csv",
                 str(csv), "-q")
    assert res.exit_code == 0, res.output
    assert pd.read_csv(csv)["alarm"].sum() == 0  # the change never exceeds 2
    res = invoke("detect", str(clip), "--model", "tiny", "--set", "tiny.gain=0", "-q")
    assert res.exit_code == 2
    assert res.stderr.strip().endswith(
        "error: --set: tiny parameter 'gain': must be > 0, got 0.0")
    res = invoke("detect", str(clip), "--set", "tiny.gain=2", "-q")
    assert res.exit_code == 2 and "model tiny is not run" in res.stderr


def test_batch_results_reports_and_resume_of_the_third_model(clip: Path,
                                                            tmp_path: Path) -> None:
    results, md, xml = tmp_path / "r.json", tmp_path / "r.md", tmp_path / "r.xml"
    args = ["batch", str(clip.parent), "--labels", str(tmp_path / "labels.csv"), "--model",
            "afvnn,tiny", "--set", "tiny.gain=2", "--out", str(tmp_path / "b"), "--csv",
            "--mcap", "--plot", "--json", str(results), "--jobs", "1", "-q"]
    res = invoke(*args, "--markdown", str(md), "--junit", str(xml))
    assert res.exit_code == 0, res.output
    doc = json.loads(results.read_text())
    assert doc["models"] == ["afvnn", "tiny"] and doc["params"]["tiny"]["gain"] == 2.0
    video = doc["videos"][0]
    tiny: dict[str, Any] = video["models"]["tiny"]
    assert tiny["detected"] == [[1, N - 1]]
    assert tiny["metrics"]["regions"][0]["outcome"] == "found"
    assert set(tiny["outputs"]) == {"csv", "mcap", "plot"}
    assert all(Path(p).exists() for p in tiny["outputs"].values())
    assert pd.read_csv(tiny["outputs"]["csv"])["alarm"].tolist() == [0] + [1] * (N - 1)
    assert "TINY regions" in md.read_text() and f"1-{N - 1}" in md.read_text()
    names = [c.get("name") for c in ET.parse(xml).iter("testcase")]
    assert f"tiny: loom.avi region 1 (4-{N - 1})" in names
    # --resume reuses the video only while every model's table is the same: a video run
    # again replaces its outputs (a new file), a reused one keeps them.
    csv = Path(tiny["outputs"]["csv"])
    first = csv.stat().st_ino, csv.stat().st_mtime_ns
    assert invoke(*args, "--resume").exit_code == 0
    assert (csv.stat().st_ino, csv.stat().st_mtime_ns) == first
    changed = invoke(*[a if a != "tiny.gain=2" else "tiny.gain=3" for a in args], "--resume")
    assert changed.exit_code == 0
    assert (csv.stat().st_ino, csv.stat().st_mtime_ns) != first
    assert json.loads(results.read_text())["params"]["tiny"]["gain"] == 3.0
    report = invoke("report", str(results), "--markdown", str(tmp_path / "again.md"), "-q")
    assert report.exit_code == 0
    assert "TINY regions" in (tmp_path / "again.md").read_text()
