"""No output may replace an input or another output: a usage error naming both options."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from click.testing import CliRunner, Result
from helpers import ground_approach_frames, write_video

from afvnn_cli.cli.main import cli


def invoke(*args: str) -> Result:
    return CliRunner().invoke(cli, list(args), prog_name="afvnn")


def refused(res: Result, message: str) -> None:
    assert res.exit_code == 2, res.output
    assert res.stderr == f"afvnn: error: {message}\n"


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """videos/labels.avi (12 frames) and labels.csv beside it, labelling it."""
    d = tmp_path / "videos"
    d.mkdir()
    write_video(d / "labels.avi", ground_approach_frames(n=12, size=64, contact=10))
    (d / "labels.csv").write_text("video,start_frame,end_frame,notes\nlabels.avi,5,9,kept\n")
    return d


def _snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def test_detect_csv_onto_the_video(folder: Path) -> None:
    video = folder / "labels.avi"
    before = _snapshot(folder)
    refused(invoke("detect", str(video), "--csv", str(video)),
            f"--csv would overwrite the input SOURCE: {video}")
    assert _snapshot(folder) == before


def test_detect_out_naming_the_labels_file(folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    before = _snapshot(folder)
    monkeypatch.chdir(folder)
    refused(invoke("detect", "labels.avi", "--out", ".", "--labels", "labels.csv"),
            "--out would overwrite the input --labels: labels.csv")
    assert _snapshot(folder) == before


@pytest.mark.parametrize("how", ["symlink", "dotdot", "hardlink"])
def test_detect_output_reaching_an_input_by_another_name(folder: Path, tmp_path: Path,
                                                         how: str) -> None:
    params = tmp_path / "p.yaml"
    params.write_text("tau: 0.3\n")
    other = {"symlink": tmp_path / "link.csv", "dotdot": tmp_path / "videos" / ".." / "p.yaml",
             "hardlink": tmp_path / "hard.csv"}[how]
    if how == "symlink":
        other.symlink_to(params)
    elif how == "hardlink":
        os.link(params, other)
    refused(invoke("detect", str(folder / "labels.avi"), "--params", str(params),
                   "--mcap", str(other)),
            f"--mcap would overwrite the input --params: {other}")
    assert params.read_text() == "tau: 0.3\n"


def test_batch_outputs_onto_the_labels(folder: Path, tmp_path: Path) -> None:
    labels = folder / "labels.csv"
    before = _snapshot(folder)
    for option in ("--json", "--markdown", "--junit"):
        refused(invoke("batch", str(folder), "--labels", str(labels), option, str(labels),
                       "-q"), f"{option} would overwrite the input --labels: {labels}")
    # a video named labels.avi, --out into its folder: labels.csv is its CSV
    refused(invoke("batch", str(folder), "--labels", str(labels), "--out", str(folder),
                   "--csv", "-q"), f"--out would overwrite the input --labels: {labels}")
    assert _snapshot(folder) == before


def test_batch_outputs_onto_each_other_and_the_baseline(folder: Path, tmp_path: Path) -> None:
    labels, r = str(folder / "labels.csv"), tmp_path / "r.json"
    refused(invoke("batch", str(folder), "--labels", labels, "--json", str(r), "--markdown",
                   str(r), "-q"), f"--json and --markdown name the same output file: {r}")
    assert invoke("batch", str(folder), "--labels", labels, "--json", str(r), "-q",
                  "--jobs", "1").exit_code == 0
    saved = r.read_bytes()
    refused(invoke("batch", str(folder), "--labels", labels, "--json", str(r), "--baseline",
                   str(r), "-q"), f"--json would overwrite the input --baseline: {r}")
    assert r.read_bytes() == saved
    # --resume reads its --json and rewrites it: allowed
    res = invoke("batch", str(folder), "--labels", labels, "--json", str(r), "--resume", "-q")
    assert res.exit_code == 0, res.output


def test_report_onto_its_results(folder: Path, tmp_path: Path) -> None:
    r = tmp_path / "r.json"
    assert invoke("batch", str(folder), "--labels", str(folder / "labels.csv"), "--json",
                  str(r), "-q", "--jobs", "1").exit_code == 0
    saved = r.read_bytes()
    refused(invoke("report", str(r), "--markdown", str(r)),
            f"--markdown would overwrite the input RESULTS: {r}")
    assert r.read_bytes() == saved
    assert invoke("report", str(r), "--markdown", str(tmp_path / "r.md"), "-q").exit_code == 0
