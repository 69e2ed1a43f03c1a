"""``afvnn detect`` end to end, and every bad input it must refuse in one line."""

from __future__ import annotations

import os
import subprocess
import sys

import pandas as pd
import pytest
from click.testing import CliRunner
from helpers import ground_approach_frames, write_video

import afvnn_cli
from afvnn_cli.cli.main import cli

COLUMNS = ["frame", "time_s", "membrane_potential", "threshold", "spike", "direction_h",
           "direction_v", "direction_ok", "spike_ok", "alarm"]


@pytest.fixture(scope="module")
def approach(tmp_path_factory):
    path = tmp_path_factory.mktemp("v") / "approach.avi"
    return write_video(path, ground_approach_frames(n=60, size=256), fps=20.0)


def _one_line_error(result) -> str:
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert "Traceback" not in result.output
    assert len(lines) == 1, result.output
    return lines[0]


def test_detect_writes_csv_with_alarms_on_an_approaching_ball(approach, tmp_path):
    csv = tmp_path / "out.csv"
    res = CliRunner().invoke(cli, ["detect", str(approach), "--csv", str(csv)])
    assert res.exit_code == 0, res.output
    df = afvnn_cli.read_csv(csv)
    assert list(df.columns) == COLUMNS
    assert len(df) == 60 and df.frame.tolist() == list(range(60))
    assert df.time_s.iloc[20] == pytest.approx(1.0)
    assert df.alarm.sum() > 0
    regions = afvnn_cli.collision_regions(df)
    assert regions and all(35 <= a <= b <= 55 for a, b in regions)
    a, b = regions[0]
    assert f"{a}-{b}" in res.output
    assert set(df[["spike", "direction_ok", "spike_ok", "alarm"]].stack().unique()) <= {0, 1}
    # the CSV equals the Python API's table exactly
    api = afvnn_cli.detect(approach)
    pd.testing.assert_frame_equal(api, df, check_exact=True)


def test_quiet_prints_nothing(approach):
    res = CliRunner().invoke(cli, ["detect", str(approach), "--quiet"])
    assert res.exit_code == 0 and res.output == ""


def test_missing_file(tmp_path):
    res = CliRunner().invoke(cli, ["detect", str(tmp_path / "nope.mp4")])
    assert res.exit_code == 2
    assert "video not found" in _one_line_error(res)


@pytest.mark.parametrize("content", [b"hello, not a video\n" * 10, bytes(range(256)) * 40])
def test_not_a_video(tmp_path, content):
    f = tmp_path / "fake.mp4"
    f.write_bytes(content)
    res = CliRunner().invoke(cli, ["detect", str(f)])
    assert res.exit_code == 2
    assert "fake.mp4" in _one_line_error(res)


def test_directory_as_video(tmp_path):
    res = CliRunner().invoke(cli, ["detect", str(tmp_path)])
    assert res.exit_code == 2 and "directory" in _one_line_error(res)


def test_zero_frame_video(tmp_path):
    import cv2

    path = tmp_path / "empty.avi"
    cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25, (64, 64)).release()
    csv = tmp_path / "out.csv"
    res = CliRunner().invoke(cli, ["detect", str(path), "--csv", str(csv)])
    assert res.exit_code == 2
    assert "no frames" in _one_line_error(res) or "cannot open" in res.output
    assert not csv.exists()


def test_truncated_avi_keeps_the_frames_before_the_damage(approach, tmp_path):
    data = approach.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    csv = tmp_path / "cut.csv"
    res = CliRunner().invoke(cli, ["detect", str(cut), "--csv", str(csv), "--quiet"])
    assert res.exit_code == 1
    assert "truncated or corrupt" in _one_line_error(res)
    df = afvnn_cli.read_csv(csv)
    assert 10 < len(df) < 60 and list(df.columns) == COLUMNS


def test_truncated_mp4_is_refused_in_one_line(tmp_path):
    path = write_video(tmp_path / "v.mp4", ground_approach_frames(n=20), fourcc="mp4v")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # mp4v keeps its index at the end
    res = CliRunner().invoke(cli, ["detect", str(path)])
    assert res.exit_code == 2 and "cannot open" in _one_line_error(res)


def test_unwritable_csv_path_fails_before_decoding(approach, tmp_path):
    res = CliRunner().invoke(cli, ["detect", str(approach), "--csv",
                                   str(tmp_path / "no" / "such" / "dir.csv")])
    assert res.exit_code == 2 and "does not exist" in _one_line_error(res)


def test_read_only_directory(approach, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    # root ignores permission bits; /sys refuses new files even to root
    target = "/sys/afvnn-test.csv" if os.geteuid() == 0 else str(ro / "x.csv")
    res = CliRunner().invoke(cli, ["detect", str(approach), "--csv", target])
    assert res.exit_code == 2
    line = _one_line_error(res)
    assert "not writable" in line or "Permission denied" in line


def test_bad_parameter_is_one_line(approach, tmp_path):
    res = CliRunner().invoke(cli, ["detect", str(approach), "--set", "tau=0.9"])
    assert res.exit_code == 2 and "'tau'" in _one_line_error(res)


def test_python_m_entry_point_and_stderr_only_errors(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "afvnn_cli", "detect", str(tmp_path / "x.mp4")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.strip().count("\n") == 0 and "video not found" in proc.stderr


def test_progress_bar_only_for_a_person_at_a_terminal(monkeypatch):
    from afvnn_cli.cli import common

    class Tty:
        @staticmethod
        def isatty() -> bool:
            return True

    monkeypatch.delenv("CI", raising=False)
    monkeypatch.setattr(common.sys, "stderr", Tty())
    assert common.progress_enabled(quiet=False)
    assert not common.progress_enabled(quiet=True)
    monkeypatch.setenv("CI", "true")
    assert not common.progress_enabled(quiet=False)
    monkeypatch.delenv("CI")
    monkeypatch.setattr(common.sys, "stderr", type("Pipe", (), {"isatty": staticmethod(
        lambda: False)})())
    assert not common.progress_enabled(quiet=False)


def test_retina_size_is_configurable(approach, tmp_path):
    csv = tmp_path / "small.csv"
    res = CliRunner().invoke(cli, ["detect", str(approach), "--set", "width=64",
                                   "--set", "height=96", "--csv", str(csv), "-q"])
    assert res.exit_code == 0, res.output
    df = afvnn_cli.read_csv(csv)
    assert len(df) == 60 and df.membrane_potential.abs().max() > 0
    bad = CliRunner().invoke(cli, ["detect", str(approach), "--set", "width=100"])
    assert bad.exit_code == 2 and "multiple of 32" in bad.output


_DETECT_WITHOUT_PANDAS = """
import sys
from afvnn_cli.cli.main import cli
try:
    cli(["detect", sys.argv[1], "--csv", sys.argv[2], "-q"])
except SystemExit as exc:
    assert not exc.code, exc.code
print("pandas" in sys.modules)
"""


def test_detect_never_imports_pandas(approach, tmp_path):
    # pandas is ~0.25 s of start-up; only the DataFrame API (RunResult.table) needs it
    out = tmp_path / "o.csv"
    proc = subprocess.run([sys.executable, "-c", _DETECT_WITHOUT_PANDAS, str(approach), str(out)],
                          capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "False"
    table = afvnn_cli.read_csv(out)
    assert len(table) == 60 and table["alarm"].any()
