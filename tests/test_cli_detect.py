"""``afvnn detect`` end to end; the bad inputs it refuses in one line are in test_errors.py."""

from __future__ import annotations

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
