"""The second and further models of a file pass step in a forked child (afvnn_cli.lane_process)."""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner
from helpers import child_pids, drifting_square, exited, write_video

from afvnn_cli import lane_process
from afvnn_cli.cli.main import cli
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.models.lgmd import LgmdModel
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import Params
from afvnn_cli.pipeline import CHUNK_FRAMES, run_in_memory, run_live, run_models
from afvnn_cli.writers.base import RunInfo
from afvnn_cli.writers.csv_writer import CSVWriter
from benchmarks.camera import paced

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the models' process is forked on Linux only")
SIDE = 32
FRAMES = 2 * CHUNK_FRAMES + 5  # two whole chunks and a short one


@pytest.fixture(autouse=True)
def forkable(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Fork allowed and a core free, whatever other tests and processes do; the pids forked."""
    monkeypatch.setattr(lane_process, "start_method", lambda: "fork")
    monkeypatch.setattr(lane_process, "core_free", lambda: True)
    pids: list[int] = []
    init = lane_process.LaneChild.__init__

    def spy(self: lane_process.LaneChild, *args: Any, **kwargs: Any) -> None:
        init(self, *args, **kwargs)
        pids.append(self.pid)

    monkeypatch.setattr(lane_process.LaneChild, "__init__", spy)
    others = child_pids()
    yield pids
    assert child_pids() - others == set()  # no child left, not even a zombie


@pytest.fixture
def clip(tmp_path: Path) -> Path:
    return write_video(tmp_path / "clip.avi", drifting_square(FRAMES))


def _models() -> list[Any]:
    return [AFVNNModel(Params(width=SIDE, height=SIDE)),
            LgmdModel(LgmdParams(width=SIDE, height=SIDE))]


class _Log:
    """A sink keeping its records; ``at`` (frame, action) runs an action at that frame."""

    def __init__(self, reads_model: bool = False, at: tuple[int, Any] | None = None) -> None:
        self.reads_model, self.at = reads_model, at
        self.records: list[dict[str, Any]] = []
        self.partial: bool | None = None

    def open(self, info: RunInfo) -> None: ...

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        if self.at is not None and record["frame"] == self.at[0]:
            self.at[1]()
        self.records.append(dict(record))

    def close(self, partial: bool = False) -> None:
        self.partial = partial

    def abort(self) -> None: ...


def test_the_childs_rows_are_those_stepped_here(clip: Path, tmp_path: Path,
                                                forkable: list[int]) -> None:
    def run(model_process: bool, tag: str) -> tuple[list[Any], list[_Log], list[bytes]]:
        csvs = [tmp_path / f"{tag}.{n}.csv" for n in ("afvnn", "lgmd")]
        logs = [_Log(), _Log()]
        results = run_models(clip, _models(), [[CSVWriter(c), log] for c, log in
                                               zip(csvs, logs, strict=True)],
                             model_process=model_process)
        return results, logs, [c.read_bytes() for c in csvs]

    here, here_logs, here_csv = run(False, "here")
    assert forkable == []
    there, there_logs, there_csv = run(True, "there")
    assert len(forkable) == 1 and exited(forkable[0])
    assert there_csv == here_csv
    for a, b in zip(there, here, strict=True):
        assert a.rows == b.rows and len(a.rows) == FRAMES and not a.partial
        # The same Python types too: an int column stays int (the CSV writes 1, not 1.0).
        assert [type(v) for v in a.rows[-1]] == [type(v) for v in b.rows[-1]]
    for a, b in zip(there_logs, here_logs, strict=True):
        assert a.records == b.records
    lgmd = there[1]
    assert "K" in lgmd.columns  # the debug columns came over
    assert np.ptp([row[lgmd.columns.index("membrane_potential")] for row in lgmd.rows]) > 0


def test_the_cli_gives_the_same_files_with_and_without_the_child(
        clip: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        forkable: list[int]) -> None:
    def detect(tag: str) -> list[bytes]:
        out = tmp_path / f"{tag}.csv"
        res = CliRunner().invoke(cli, ["detect", str(clip), "--model", "afvnn,lgmd",
                                       "--csv", str(out), "-q"], prog_name="afvnn")
        assert res.exit_code == 0, res.output
        return [(tmp_path / f"{tag}.{n}.csv").read_bytes() for n in ("afvnn", "lgmd")]

    there = detect("there")
    assert len(forkable) == 1
    monkeypatch.setattr(lane_process, "core_free", lambda: False)
    here = detect("here")
    assert len(forkable) == 1 and here == there


def test_no_child_where_it_cannot_pay_or_is_not_safe(clip: Path, forkable: list[int],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    run_models(clip, _models()[:1])  # one model
    run_models(clip, _models(), [[_Log(reads_model=True)], [_Log()]])  # --mcap-layers
    run_models(clip, _models(), decode_ahead=False)  # a batch worker: one core
    run_in_memory(np.stack(drifting_square(FRAMES)), _models())
    run_live(paced(drifting_square(CHUNK_FRAMES + 3), 200.0), _models(), fps=30.0)
    assert forkable == []
    monkeypatch.setattr(lane_process, "core_free", lambda: False)
    run_models(clip, _models())
    assert forkable == []
    monkeypatch.setattr(lane_process, "core_free", lambda: True)
    run_models(clip, _models())
    assert len(forkable) == 1


def _slow_from_the_second_chunk(monkeypatch: pytest.MonkeyPatch) -> None:
    """The child's models take 0.3 s a chunk from the second on: it is not ahead."""
    parent, calls = os.getpid(), [0]
    step_columns = lane_process.step_columns

    def slow(*args: Any, **kwargs: Any) -> list[list[Any]]:
        if os.getpid() != parent:
            calls[0] += 1
            if calls[0] >= 2:
                time.sleep(0.3)
        return step_columns(*args, **kwargs)

    monkeypatch.setattr(lane_process, "step_columns", slow)


def test_a_killed_child_ends_the_run_in_one_line(clip: Path, monkeypatch: pytest.MonkeyPatch,
                                                 forkable: list[int]) -> None:
    _slow_from_the_second_chunk(monkeypatch)

    def kill_child() -> None:
        os.kill(forkable[0], signal.SIGKILL)

    logs = [_Log(at=(2, kill_child)), _Log()]
    results = run_models(clip, _models(), [[logs[0]], [logs[1]]])
    assert exited(forkable[0])
    # Killed while the first chunk was written here: the second never came.
    for result, log in zip(results, logs, strict=True):
        assert result.partial and not result.interrupted and log.partial is True
        assert [row[0] for row in result.rows] == list(range(CHUNK_FRAMES))
        assert len(log.records) == CHUNK_FRAMES
    assert results[0].error == (
        "the process stepping lgmd stopped (killed by signal 9); outputs hold the frames "
        "every model stepped before it")


def test_a_damaged_videos_error_is_the_one_decoding_here_gives(
        tmp_path: Path, forkable: list[int]) -> None:
    whole = write_video(tmp_path / "whole.avi", drifting_square(150))
    cut = tmp_path / "cut.avi"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    here = run_models(cut, _models(), model_process=False)
    assert forkable == []
    there = run_models(cut, _models())
    assert len(forkable) == 1
    assert "decoding stopped at frame" in (here[0].error or "")
    for a, b in zip(there, here, strict=True):
        assert a.error == b.error and a.rows == b.rows and 0 < len(a.rows) < 150


def test_detect_says_a_dead_childs_error_in_one_line(clip: Path, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch,
                                                     forkable: list[int]) -> None:
    parent, calls = os.getpid(), [0]
    step_columns = lane_process.step_columns

    def dies_on_the_second_chunk(*args: Any, **kwargs: Any) -> list[list[Any]]:
        if os.getpid() != parent:
            calls[0] += 1
            if calls[0] == 2:
                os._exit(3)
        return step_columns(*args, **kwargs)

    monkeypatch.setattr(lane_process, "step_columns", dies_on_the_second_chunk)
    out = tmp_path / "run.csv"
    res = CliRunner().invoke(cli, ["detect", str(clip), "--model", "afvnn,lgmd",
                                   "--csv", str(out), "-q"], prog_name="afvnn")
    assert res.exit_code == 1 and isinstance(res.exception, SystemExit)
    assert res.stderr == ("afvnn: error: the process stepping lgmd stopped (exit status 3); "
                          "outputs hold the frames every model stepped before it\n")
    for name in ("afvnn", "lgmd"):  # the first chunk, in both
        lines = (tmp_path / f"run.{name}.csv").read_text().splitlines()
        assert len(lines) == 1 + CHUNK_FRAMES
    assert len(forkable) == 1 and exited(forkable[0])


def test_ctrl_c_ends_every_table_at_the_same_frame(clip: Path, monkeypatch: pytest.MonkeyPatch,
                                                   forkable: list[int]) -> None:
    _slow_from_the_second_chunk(monkeypatch)  # the child is busy when the Ctrl-C comes
    steps, alive = [0], []

    class CtrlC(AFVNNModel):
        def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
            steps[0] += 1
            if steps[0] == 4:
                # A terminal's Ctrl-C reaches the whole process group: the child must
                # ignore it, and the parent stop at the chunk's end.
                os.kill(forkable[0], signal.SIGINT)
                os.kill(os.getpid(), signal.SIGINT)
                alive.append(not exited(forkable[0], within=0.2))
            return super().step(frames)

    logs = [_Log(), _Log()]
    models = [CtrlC(Params(width=SIDE, height=SIDE)), _models()[1]]
    results = run_models(clip, models, [[logs[0]], [logs[1]]])
    for result, log in zip(results, logs, strict=True):
        assert result.interrupted and result.error is None and log.partial is True
        assert [row[0] for row in result.rows] == list(range(CHUNK_FRAMES))
        assert [r["frame"] for r in log.records] == list(range(CHUNK_FRAMES))
    assert alive == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert exited(forkable[0])


def test_batch_gives_the_same_files_with_and_without_the_child(
        clip: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        forkable: list[int]) -> None:
    labels = tmp_path / "labels.csv"
    labels.write_text(f"video,start_frame,end_frame\n{clip.name},20,30\n")

    def batch(tag: str) -> dict[str, bytes]:
        out = tmp_path / tag
        # One video with two cores: it runs in this process, decoding ahead.
        res = CliRunner().invoke(cli, ["batch", str(clip.parent), "--labels", str(labels),
                                       "--model", "afvnn,lgmd", "--jobs", "2",
                                       "--out", str(out), "--csv", "-q"],
                                 prog_name="afvnn")
        assert res.exit_code == 0, res.output
        return {p.name: p.read_bytes() for p in sorted(out.glob("*.csv"))}

    there = batch("there")
    assert len(forkable) == 1 and len(there) == 2
    monkeypatch.setattr(lane_process, "core_free", lambda: False)
    assert batch("here") == there and len(forkable) == 1
