"""``afvnn batch --executor dask``: a real LocalCluster gives the local executor's results."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from helpers import invoke_batch, without_timing

from afvnn_cli.batch import VideoTask
from afvnn_cli.executors import _dask_result, run_dask
from afvnn_cli.params import Params

# An optional extra (afvnn[dask]): without it the module is skipped, not an error.
distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.slow


def _json(videos: Path, tmp_path: Path, name: str, *args: str) -> dict[str, Any]:
    out = tmp_path / name
    res = invoke_batch(str(videos), "--labels", str(tmp_path / "labels.csv"), "--json", str(out),
                  "--quiet", *args)
    assert res.exit_code == 1, res.output  # the corrupt video is an error row
    return json.loads(out.read_text())


def test_local_and_dask_give_identical_results(folder: Path, tmp_path: Path) -> None:
    (folder / "corrupt.avi").write_bytes(b"not a video at all" * 40)
    local = _json(folder, tmp_path, "local.json", "--jobs", "1", "--model", "afvnn,lgmd")
    dask = _json(folder, tmp_path, "dask.json", "--jobs", "2", "--model", "afvnn,lgmd",
                 "--executor", "dask")
    assert dask["executor"] == "dask" and local["executor"] == "local"
    assert ({k: v for k, v in without_timing(dask).items() if k != "executor"}
            == {k: v for k, v in without_timing(local).items() if k != "executor"})
    status = {v["name"]: v["status"] for v in dask["videos"]}
    assert status == {"approach.avi": "ok", "corrupt.avi": "error",
                      "nested/loom.AVI": "ok", "still.avi": "ok"}


def test_a_path_a_worker_cannot_open_is_an_error_row(folder: Path) -> None:
    tasks = [VideoTask("still.avi", str(folder / "still.avi"), {"afvnn": Params()}),
             VideoTask("elsewhere.avi", "/nowhere/on/this/worker/elsewhere.avi",
                       {"afvnn": Params()})]
    got = {r[0].name: r[0] for r in run_dask(tasks, jobs=1)}
    assert got["still.avi"].error is None and got["still.avi"].frames == 20
    assert got["elsewhere.avi"].error == \
        "video not found: /nowhere/on/this/worker/elsewhere.avi"


class _Killed:
    """A future whose task killed its worker on every try."""

    def result(self) -> Any:
        raise distributed.KilledWorker("afvnn-video-0", SimpleNamespace(address="tcp://w:1"), 1)


def test_a_killed_worker_becomes_error_rows_to_run_again() -> None:
    task = VideoTask("a.avi", "a.avi", {"afvnn": Params()}, models=("afvnn", "lgmd"))
    rows = _dask_result(distributed, _Killed(), task)
    assert [r.model for r in rows] == ["afvnn", "lgmd"]
    assert all(not r.done for r in rows)
    assert rows[0].error == ("worker process failed (KilledWorker): Attempted to run task "
                             "'afvnn-video-0' on 2 different workers, but all those workers "
                             "died while running it")


def test_without_distributed_dask_exits_2_naming_the_extra(
        folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "distributed", None)  # makes `import distributed` fail
    res = invoke_batch(str(folder), "--labels", str(tmp_path / "labels.csv"), "--executor", "dask")
    assert res.exit_code == 2
    assert "pip install 'afvnn[dask]'" in res.stderr and "Traceback" not in res.stderr


def test_scheduler_needs_the_dask_executor(folder: Path, tmp_path: Path) -> None:
    res = invoke_batch(str(folder), "--labels", str(tmp_path / "labels.csv"),
                  "--scheduler", "tcp://127.0.0.1:8786")
    assert res.exit_code == 2 and "need --executor dask" in res.stderr
