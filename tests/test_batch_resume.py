"""``afvnn batch --resume``: an interrupted or crashed batch is continued, not redone."""

from __future__ import annotations

import json
import os
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from helpers import invoke_batch, without_timing

import afvnn_cli.executors
from afvnn_cli.batch import VideoResult, VideoTask, evaluate_video


class Crash(BaseException):
    """A kill the batch cannot handle: no final report is written."""


@pytest.fixture
def runs(monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """Counts evaluate_video per video (in process, --jobs 1); ``fail`` stops one video."""
    state: dict[str, Any] = {"count": Counter(), "fail": None}

    def counting(task: VideoTask, progress: Any = None, **kwargs: Any) -> list[VideoResult]:
        state["count"][task.name] += 1
        name, exc = state["fail"] or (None, None)
        if task.name == name:
            raise exc
        return evaluate_video(task, progress, **kwargs)

    monkeypatch.setattr(afvnn_cli.executors, "evaluate_video", counting)
    return state


def _run(videos: Path, tmp_path: Path, json_name: str, *args: str) -> Any:
    return invoke_batch(str(videos), "--labels", str(tmp_path / "labels.csv"), "--jobs", "1",
                   "--json", str(tmp_path / json_name), "--out", str(tmp_path / "out"),
                   "--csv", "--quiet", *args)


def _doc(tmp_path: Path, name: str) -> dict[str, Any]:
    return json.loads((tmp_path / name).read_text())


@pytest.mark.parametrize("stop", ["ctrl-c", "crash"])
def test_resume_completes_an_interrupted_run(folder: Path, tmp_path: Path,
                                             runs: dict[str, Any], stop: str) -> None:
    assert _run(folder, tmp_path, "full.json").exit_code == 0
    runs["count"].clear()
    # The second video is stopped: by Ctrl-C (final report written, exit 130) or by a
    # crash (the batch dies; only the file written after the first video remains).
    runs["fail"] = ("nested/loom.AVI", KeyboardInterrupt() if stop == "ctrl-c" else Crash())
    if stop == "ctrl-c":
        assert _run(folder, tmp_path, "r.json").exit_code == 130
    else:
        with pytest.raises(Crash):
            _run(folder, tmp_path, "r.json")
    partial = _doc(tmp_path, "r.json")
    assert partial["complete"] is False
    done = [v["name"] for v in partial["videos"] if v.get("source")]
    assert done == ["approach.avi"]
    if stop == "crash":  # the incremental file lists only what completed
        assert [v["name"] for v in partial["videos"]] == ["approach.avi"]
    first_csv = tmp_path / "out" / "approach.csv"
    mtime = first_csv.stat().st_mtime_ns

    runs["fail"] = None
    runs["count"].clear()
    res = _run(folder, tmp_path, "r.json", "--resume")
    assert res.exit_code == 0, res.output
    assert runs["count"] == Counter({"nested/loom.AVI": 1, "still.avi": 1})
    assert first_csv.stat().st_mtime_ns == mtime  # its outputs were not rewritten
    final = _doc(tmp_path, "r.json")
    assert final["complete"] is True and final["interrupted"] is False
    assert without_timing(final) == without_timing(_doc(tmp_path, "full.json"))


def test_resume_recomputes_what_changed(folder: Path, tmp_path: Path,
                                        runs: dict[str, Any]) -> None:
    assert _run(folder, tmp_path, "r.json").exit_code == 0
    runs["count"].clear()
    assert _run(folder, tmp_path, "r.json", "--resume").exit_code == 0
    assert runs["count"] == Counter()  # all done: nothing to run
    # A touched file is run again; the others are kept.
    st = (folder / "still.avi").stat()
    os.utime(folder / "still.avi", ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    assert _run(folder, tmp_path, "r.json", "--resume").exit_code == 0
    assert runs["count"] == Counter({"still.avi": 1})
    # A deleted output is written again.
    runs["count"].clear()
    (tmp_path / "out" / "approach.csv").unlink()
    assert _run(folder, tmp_path, "r.json", "--resume").exit_code == 0
    assert runs["count"] == Counter({"approach.avi": 1})
    # Other parameters or models: everything is run again.
    for args in (("--set", "tau=0.3"), ("--model", "afvnn,lgmd")):
        runs["count"].clear()
        assert _run(folder, tmp_path, "r.json", "--resume", *args).exit_code == 0
        assert sum(runs["count"].values()) == 3


def test_resume_needs_json(folder: Path, tmp_path: Path) -> None:
    res = invoke_batch(str(folder), "--labels", str(tmp_path / "labels.csv"), "--resume")
    assert res.exit_code == 2 and "--resume needs --json" in res.stderr
