"""``afvnn batch`` and ``afvnn report`` over small generated folders."""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from helpers import invoke_batch, looming_frames, without_timing, write_labels_csv, write_video

from afvnn_cli.batch import find_videos, match_labels
from afvnn_cli.cli.main import cli
from afvnn_cli.errors import LabelsError
from afvnn_cli.labels import read_labels
from afvnn_cli.outputs import output_stems


def test_find_videos_recursive_case_insensitive_sorted(folder: Path) -> None:
    names = [p.relative_to(folder).as_posix() for p in find_videos(folder)]
    assert names == ["approach.avi", "nested/loom.AVI", "still.avi"]


def test_matching_by_name_and_by_path(folder: Path) -> None:
    videos = find_videos(folder)
    entries = match_labels(folder, videos, {"nested/loom.AVI": [(1, 2)], "gone.mp4": []})
    by_name = {e.name: e for e in entries}
    assert by_name["nested/loom.AVI"].truth == [(1, 2)]
    assert by_name["gone.mp4"].path is None
    assert by_name["approach.avi"].truth is None  # unlabelled
    # A path under the folder wins over a file of that name deeper down ...
    write_video(folder / "nested" / "still.avi", [np.zeros((16, 16), np.uint8)] * 3)
    entries = match_labels(folder, find_videos(folder), {"still.avi": []})
    assert [e.name for e in entries if e.truth is not None] == ["still.avi"]
    # ... but a bare name found only deeper down, twice, is ambiguous.
    (folder / "other").mkdir()
    write_video(folder / "other" / "loom.AVI", [np.zeros((16, 16), np.uint8)] * 3)
    with pytest.raises(LabelsError, match="several videos"):
        match_labels(folder, find_videos(folder), {"loom.AVI": []})


def test_output_stems_never_collide(tmp_path: Path) -> None:
    stems = output_stems(["a/clip.mp4", "a/clip.avi", "b/clip.mp4", "x.avi"], tmp_path)
    assert stems == {"a/clip.mp4": str(tmp_path / "a/clip.mp4"),
                     "a/clip.avi": str(tmp_path / "a/clip.avi"),
                     "b/clip.mp4": str(tmp_path / "b/clip"),
                     "x.avi": str(tmp_path / "x")}


def test_serial_and_parallel_give_the_same_results(folder: Path, tmp_path: Path) -> None:
    docs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"r{jobs}.json"
        res = invoke_batch(str(folder), "--labels", str(tmp_path / "labels.csv"), "--jobs", jobs,
                      "--json", str(out), "--quiet")
        assert res.exit_code == 0, res.output
        docs.append(json.loads(out.read_text()))
    assert without_timing(docs[0]) == without_timing(docs[1])
    doc = docs[0]
    assert [v["name"] for v in doc["videos"]] == ["approach.avi", "nested/loom.AVI", "still.avi"]
    assert [v["frames"] for v in doc["videos"]] == [60, 40, 20]
    assert doc["videos"][2]["truth"] == [] and doc["videos"][0]["truth"] == [[40, 50]]
    t = doc["totals"]["models"]["afvnn"]
    assert t["videos"] == 3 and t["regions"] == 2
    # Totals are the sums of the per-video frame counts.
    assert t["fp"] == sum(v["models"]["afvnn"]["metrics"]["fp"] for v in doc["videos"])
    assert doc["command"].startswith("afvnn batch ")


def test_corrupt_video_is_an_error_row_and_the_rest_go_on(folder: Path, tmp_path: Path) -> None:
    (folder / "corrupt.mp4").write_bytes(b"\x00\x01 definitely not an mp4" * 50)
    with (tmp_path / "labels.csv").open("a") as f:
        f.write("corrupt.mp4,5,9,\nmissing.avi,,,\n")
    paths = {k: tmp_path / f"r.{k}" for k in ("json", "xml", "md")}
    res = invoke_batch(str(folder), "--labels", str(tmp_path / "labels.csv"), "--jobs", "2",
                  "--json", str(paths["json"]), "--junit", str(paths["xml"]),
                  "--markdown", str(paths["md"]), "--quiet")
    assert res.exit_code == 1
    assert "2 video(s) missing or not decodable" in res.stderr
    doc = json.loads(paths["json"].read_text())
    status = {v["name"]: v["status"] for v in doc["videos"]}
    assert status == {"approach.avi": "ok", "corrupt.mp4": "error", "missing.avi": "missing",
                      "nested/loom.AVI": "ok", "still.avi": "ok"}
    corrupt = next(v for v in doc["videos"] if v["name"] == "corrupt.mp4")
    assert "corrupt.mp4" in corrupt["error"] and corrupt["models"]["afvnn"]["metrics"] is None
    suite = ET.parse(paths["xml"]).getroot().find("testsuite")
    assert suite is not None and suite.get("errors") == "2"
    assert "| corrupt.mp4 | 0 | 5-9 | none | error: " in paths["md"].read_text()


def test_unlabelled_video_is_run_not_scored(folder: Path, tmp_path: Path) -> None:
    labels = write_labels_csv(tmp_path / "some.csv", [("still.avi", "", "")])
    out = tmp_path / "r.json"
    res = invoke_batch(str(folder), "--labels", str(labels), "--json", str(out), "--jobs", "1",
                  "--quiet")
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert {v["name"]: v["status"] for v in doc["videos"]} == {
        "approach.avi": "unlabelled", "nested/loom.AVI": "unlabelled", "still.avi": "ok"}
    assert doc["totals"]["models"]["afvnn"]["videos"] == 1 and doc["totals"]["unlabelled"] == 2


def test_without_labels_every_video_runs_and_the_reports_list_the_regions(
        folder: Path, tmp_path: Path) -> None:
    (folder / "corrupt.mp4").write_bytes(b"\x00\x01 not an mp4" * 50)
    paths = {k: tmp_path / f"r.{k}" for k in ("json", "xml", "md")}
    res = invoke_batch(str(folder), "--json", str(paths["json"]), "--junit", str(paths["xml"]),
                       "--markdown", str(paths["md"]), "--jobs", "1", "--quiet")
    assert res.exit_code == 1 and "1 video(s) missing or not decodable" in res.stderr
    doc = json.loads(paths["json"].read_text())
    assert doc["labels"] == ""
    assert {v["name"]: v["status"] for v in doc["videos"]} == {
        "approach.avi": "unlabelled", "corrupt.mp4": "error", "nested/loom.AVI": "unlabelled",
        "still.avi": "unlabelled"}
    # The same regions as a labelled run finds, since labels only score them.
    labelled = tmp_path / "labelled.json"
    assert invoke_batch(str(folder), "--labels", str(tmp_path / "labels.csv"), "--json",
                        str(labelled), "--jobs", "1", "--quiet").exit_code == 1
    found = {v["name"]: v["models"]["afvnn"]["detected"] for v in doc["videos"]}
    assert found == {v["name"]: v["models"]["afvnn"]["detected"]
                     for v in json.loads(labelled.read_text())["videos"]}
    approach = found["approach.avi"]
    assert approach, "the looming approach alarms"
    md = paths["md"].read_text()
    assert "| video | frames | detected regions | seconds |" in md
    assert "success" not in md and "true regions" not in md
    a, b = approach[0]
    fps = next(v["fps"] for v in doc["videos"] if v["name"] == "approach.avi")
    frames, seconds = ((f"{a}", f"{a / fps:.2f}") if a == b else
                       (f"{a}-{b}", f"{a / fps:.2f}-{b / fps:.2f}"))  # the CSV's time_s
    assert f"| approach.avi | 60 | {frames}" in md and seconds in md
    assert "| still.avi | 20 | none | none |" in md
    assert "| corrupt.mp4 | 0 | error: " in md
    alarmed = sum(bool(r) for r in found.values())
    regions = sum(len(r) for r in found.values())
    assert (f"- videos: 3 run, {alarmed} with an alarm ({regions} region"
            f"{'' if regions == 1 else 's'}), 1 error; no labels") in md
    suite = ET.parse(paths["xml"]).getroot().find("testsuite")
    assert suite is not None and (suite.get("skipped"), suite.get("errors")) == ("3", "1")
    names = [c.get("name") for c in suite.iter("testcase")]
    assert "corrupt.mp4 unlabelled" in names and not any("negative" in n for n in names)
    # 'afvnn report' renders the saved document as the batch did.
    again = tmp_path / "again.md"
    assert CliRunner().invoke(cli, ["report", str(paths["json"]), "--markdown", str(again),
                                    "--quiet"]).exit_code == 0
    assert again.read_text() == md
    gate = invoke_batch(str(folder), "--baseline", str(labelled), "--quiet")
    assert gate.exit_code == 2 and "--baseline needs --labels" in gate.stderr


def test_per_video_outputs(folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    res = invoke_batch(str(folder), "--labels", str(tmp_path / "labels.csv"), "--out", str(out),
                  "--csv", "--mcap", "--plot", "--jobs", "1", "--json", str(tmp_path / "r.json"),
                  "--quiet")
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader((out / "nested" / "loom.csv").open()))
    assert len(rows) == 40 and rows[-1]["frame"] == "39"
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["videos"][0]["models"]["afvnn"]["outputs"] == {
        kind: str(out / f"approach.{ext}") for kind, ext in
        (("csv", "csv"), ("mcap", "mcap"), ("plot", "png"))}
    assert len(list((out / "approach.csv").open())) == 61  # header + 60 frames
    assert (out / "still.mcap").read_bytes()[:5] == b"\x89MCAP"
    assert (out / "still.png").read_bytes()[:4] == b"\x89PNG"


def test_baseline_gate(folder: Path, tmp_path: Path) -> None:
    labels = str(tmp_path / "labels.csv")
    base = tmp_path / "base.json"
    assert invoke_batch(str(folder), "--labels", labels, "--json", str(base), "--jobs", "1",
                   "--quiet").exit_code == 0
    held = invoke_batch(str(folder), "--labels", labels, "--baseline", str(base), "--jobs", "1",
                   "--quiet")
    assert held.exit_code == 0 and "no regression" in held.stderr
    # A baseline in which loom scored higher than it does now: a drop, exit 1.
    doc = json.loads(base.read_text())
    loom = next(v for v in doc["videos"] if v["name"] == "nested/loom.AVI")
    now_success = loom["models"]["afvnn"]["metrics"]["success"]
    loom["models"]["afvnn"]["metrics"]["success"] = now_success + 0.5
    better = tmp_path / "better.json"
    better.write_text(json.dumps(doc))
    worse = invoke_batch(str(folder), "--labels", labels, "--baseline", str(better), "--jobs", "1",
                    "--quiet")
    assert worse.exit_code == 1
    assert f"regression: nested/loom.AVI: success {100 * (now_success + 0.5):.0f} %" in worse.stderr


@pytest.mark.parametrize(("setup", "message"), [
    ("no_folder", "folder not found"),
    ("bad_labels", "missing column(s) end_frame"),
    ("no_match", "none of the 1 videos"),
    ("outputs_without_out", "need --out DIR"),
    ("bad_baseline", "not valid JSON"),
])
def test_usage_and_input_errors_exit_2(folder: Path, tmp_path: Path, setup: str,
                                       message: str) -> None:
    labels = tmp_path / "labels.csv"
    args = [str(folder), "--labels", str(labels), "--quiet"]
    if setup == "no_folder":
        args[0] = str(tmp_path / "nowhere")
    elif setup == "bad_labels":
        labels.write_text("video,start_frame\na.avi,1\n")
    elif setup == "no_match":
        write_labels_csv(labels, [("other.avi", 1, 2)])
    elif setup == "outputs_without_out":
        args.append("--csv")
    else:
        (tmp_path / "b.json").write_text("{")
        args += ["--baseline", str(tmp_path / "b.json")]
    res = invoke_batch(*args)
    assert res.exit_code == 2
    assert message in res.stderr and "Traceback" not in res.stderr


def test_report_renders_saved_results(folder: Path, tmp_path: Path) -> None:
    saved = tmp_path / "r.json"
    md1, md2, xml2 = tmp_path / "a.md", tmp_path / "b.md", tmp_path / "b.xml"
    assert invoke_batch(str(folder), "--labels", str(tmp_path / "labels.csv"), "--json", str(saved),
                   "--markdown", str(md1), "--jobs", "1", "--quiet").exit_code == 0
    res = CliRunner().invoke(cli, ["report", str(saved), "--markdown", str(md2),
                                   "--junit", str(xml2), "--quiet"])
    assert res.exit_code == 0, res.output
    assert md2.read_text() == md1.read_text()
    assert ET.parse(xml2).getroot().get("tests") == "3"
    bad = CliRunner().invoke(cli, ["report", str(tmp_path / "absent.json")])
    assert bad.exit_code == 2 and "results file not found" in bad.stderr


def test_real_clips(real_clips: Path, tmp_path: Path) -> None:
    """Two real clips (one positive, one negative) linked into a folder, with their label rows."""
    labels = read_labels(real_clips / "labels.csv")
    pos = next(v for v, r in sorted(labels.items()) if r)
    neg = next(v for v, r in sorted(labels.items()) if not r)
    d = tmp_path / "clips"
    d.mkdir()
    for name in (pos, neg):
        (d / name).symlink_to(real_clips / name)
    # Keep the real file's extra columns (kind, source, license, notes): they must be ignored.
    with (real_clips / "labels.csv").open(newline="", encoding="utf-8-sig") as f:
        rows = list(csv.reader(f))
    with (tmp_path / "two.csv").open("w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows([rows[0], *(r for r in rows[1:] if r[0] in (pos, neg))])
    out = tmp_path / "r.json"
    res = invoke_batch(str(d), "--labels", str(tmp_path / "two.csv"), "--json", str(out),
                  "--jobs", "1", "--quiet")
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert [v["name"] for v in doc["videos"]] == sorted((pos, neg))
    for video in doc["videos"]:
        cap = cv2.VideoCapture(str(real_clips / video["name"]))
        assert abs(video["frames"] - cap.get(cv2.CAP_PROP_FRAME_COUNT)) <= 2
        cap.release()
        assert video["truth"] == [list(r) for r in labels[video["name"]]]
    by_name = {v["name"]: v["models"]["afvnn"] for v in doc["videos"]}
    assert by_name[pos]["metrics"]["success"] in (0.0, 0.5, 1.0)
    assert by_name[neg]["metrics"]["success"] is None
    # On a negative every alarm is a false alarm.
    assert by_name[neg]["metrics"]["false_alarms"] == by_name[neg]["detected"]
    t = doc["totals"]["models"]["afvnn"]
    assert t["videos"] == 2 and t["negatives"] == 1


_AFTER_OPENCV_POOL = """
import sys
import cv2
import numpy as np
import afvnn_cli.executors as executors
from afvnn_cli.cli.main import cli
cv2.setNumThreads(2)
big = np.zeros((2000, 2000, 3), np.uint8)
for _ in range(3):  # starts OpenCV's thread pool in this (parent) process
    cv2.resize(cv2.cvtColor(big, cv2.COLOR_BGR2GRAY), (128, 128), interpolation=cv2.INTER_AREA)
chosen = []
method = executors.start_method
executors.start_method = lambda: chosen.append(method()) or chosen[-1]
try:
    cli(["batch", sys.argv[1], "--labels", sys.argv[2], "--jobs", "2", "--json", sys.argv[3],
         "-q"])
except SystemExit as exc:
    print(chosen, file=sys.stderr)
    sys.exit(exc.code if chosen == ["fork"] else 3)
"""


def test_forked_workers_start_after_the_parent_used_opencvs_thread_pool(folder, tmp_path):
    # A forked child that resizes an inherited OpenCV pool hangs; the pool is brought to one
    # thread while the workers start. A hang fails here by the timeout, not by stalling CI.
    import os
    import signal
    import subprocess
    import sys

    out = tmp_path / "r.json"
    proc = subprocess.Popen([sys.executable, "-c", _AFTER_OPENCV_POOL, str(folder),
                             str(tmp_path / "labels.csv"), str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the hung workers too
        proc.communicate()
        pytest.fail("afvnn batch --jobs 2 hung")
    assert proc.returncode == 0, err
    doc = json.loads(out.read_text())
    assert [v["name"] for v in doc["videos"]] == ["approach.avi", "nested/loom.AVI", "still.avi"]
    assert [v["frames"] for v in doc["videos"]] == [60, 40, 20]


def test_closing_a_started_pool_before_reading_cancels_the_queued_videos(tmp_path):
    # the local pool starts eagerly (forked workers must start before the caller's threads),
    # so closing its results before the first next must stop it, not leave it to run all
    import multiprocessing
    import time

    from afvnn_cli.batch import VideoTask
    from afvnn_cli.executors import run_local
    from afvnn_cli.params import Params

    tasks = []
    for i in range(8):
        video = write_video(tmp_path / f"v{i}.avi", looming_frames(120))
        tasks.append(VideoTask(f"v{i}.avi", str(video), {"afvnn": Params()},
                               str(tmp_path / f"v{i}"), ("csv",)))
    results = run_local(tasks, jobs=2)
    results.close()
    deadline = time.monotonic() + 60
    while multiprocessing.active_children() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not multiprocessing.active_children()
    written = sorted(tmp_path.glob("v*.csv"))
    assert len(written) < len(tasks)  # those already handed to a worker may finish


def test_workers_are_spawned_while_another_thread_runs():
    # a thread of the caller's may hold a lock at the fork; fork only a one-thread process
    import sys
    import threading

    from afvnn_cli.executors import start_method

    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert start_method() == "spawn"
    finally:
        stop.set()
        other.join()
    if sys.platform.startswith("linux") and threading.active_count() == 1:
        assert start_method() == "fork"


@pytest.mark.parametrize(("jobs", "videos", "ahead"), [(1, 2, False), (1, 1, False),
                                                       (2, 1, True)])
def test_jobs_counts_the_cores_a_batch_keeps_busy(monkeypatch, tmp_path, jobs, videos, ahead):
    # --jobs 1 is how a user leaves the other cores free: no decode-ahead thread then;
    # a lone video with two cores to itself runs in this process and decodes ahead
    import afvnn_cli.executors as executors_module
    from afvnn_cli.batch import VideoTask
    from afvnn_cli.params import Params

    seen: list[bool] = []

    def spy(task, progress=None, decode_ahead=False):
        seen.append(decode_ahead)
        return []

    monkeypatch.setattr(executors_module, "evaluate_video", spy)
    tasks = [VideoTask(f"v{i}.avi", str(tmp_path / f"v{i}.avi"), {"afvnn": Params()})
             for i in range(videos)]
    list(executors_module.run_local(tasks, jobs=jobs))
    assert seen == [ahead] * videos
