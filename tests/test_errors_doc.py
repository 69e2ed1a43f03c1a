"""docs/errors.md drives this test: every row of its tables is run, or says which test runs it.

Each table row with an exit code and a message is a case: the input it describes is
built (:data:`CASES`, keyed by the start of the row's first cell), the command runs, and its exit
code and stderr line must be what the row says; ``PATH``, ``NAME``, ``DIR``, ``K``,
``N``, ``L``, ``LINE`` and ``END`` in a message stand for any text. A row too slow or
too system-bound to build here (signals, a camera, a read-only mount) is in
:data:`RUN_ELSEWHERE`, and every test a row names must exist. So a message changed in
the code, or a row added to the doc, fails here until both agree.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner
from helpers import ground_approach_frames, write_video

from afvnn_cli.cli.main import cli

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "errors.md"
PLACEHOLDERS = ("PATH", "NAME", "DIR", "K", "N", "L", "LINE", "END")


@dataclass(frozen=True)
class Row:
    section: str
    input: str
    exit: str
    message: str
    tests: str


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def doc_rows() -> list[Row]:
    """The rows of every table of docs/errors.md with ``exit`` and ``message`` columns."""
    rows, section, header = [], "", None
    for line in DOC.read_text(encoding="utf-8").splitlines():
        if line.startswith("## "):
            section, header = line[3:].strip(), None
        elif not line.startswith("|"):
            header = None
        elif header is None:
            header = _cells(line)
        elif not set(line) <= set("|-: "):
            cells = dict(zip(header, _cells(line), strict=False))
            if "exit" in cells and "message" in cells:
                rows.append(Row(section, cells["input"], cells["exit"], cells["message"],
                                cells.get("test", "")))
    return rows


def _message(cell: str) -> str:
    """The row's first backticked message, without the ``afvnn: error/warning:`` prefix."""
    m = re.search(r"`([^`]+)`", cell)
    assert m, f"no message in {cell!r}"
    return re.sub(r"^afvnn: (error|warning): ", "", m.group(1))


def _pattern(message: str) -> re.Pattern[str]:
    text = re.escape(message)
    for word in PLACEHOLDERS:
        text = re.sub(rf"(?<![\w']){word}(?![\w'])", ".+?", text)
    return re.compile(text)


# --- the inputs of the rows ------------------------------------------------------------------

Case = Callable[[Path, Path], list[str]]  # (tmp folder, a short clip) -> afvnn's arguments


def _file(tmp: Path, name: str, text: str | bytes) -> str:
    p = tmp / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return str(p)


def _params(text: str) -> Case:
    return lambda tmp, clip: ["detect", str(clip), "--params", _file(tmp, "p.yaml", text)]


def _labels(rows: str) -> Case:
    return lambda tmp, clip: ["batch", str(clip.parent), "--jobs", "1", "-q", "--labels",
                              _file(tmp, "labels.csv", "video,start_frame,end_frame\n" + rows)]


def _still(tmp: Path, clip: Path) -> list[str]:
    path = tmp / "still.mp4"
    cv2.imwrite(str(tmp / "still.png"), np.zeros((8, 8), np.uint8))
    (tmp / "still.png").rename(path)
    return ["detect", str(path)]


CASES: dict[str, Case] = {
    "missing path": lambda tmp, clip: ["detect", str(tmp / "nope.mp4")],
    "a directory": lambda tmp, clip: ["detect", str(tmp)],
    "text file, random bytes named `.mp4`": lambda tmp, clip: [
        "detect", _file(tmp, "t.mp4", "not a video\n" * 20)],
    "a still image (PNG, JPEG, BMP, TIFF, WebP), whatever its extension "
    "(`still.png`, `still.mp4`)": _still,
    "missing file": lambda tmp, clip: ["detect", str(clip), "--params", str(tmp / "none.yaml")],
    "empty file (or only comments)": _params("# nothing\n"),
    "not a mapping (a list, a number)": _params("- 1\n- 2\n"),
    "not YAML": _params("tau: [\n"),
    "a key given twice": _params("tau: 0.3\ntau: 0.2\n"),
    "unknown key": _params("gamma: 1\n"),
    "wrong type": _params("tau: big\n"),
    "out of range": _params("tau: 0.6\n"),
    "not one of the choices": _params("border: wrap\n"),
    "cross-field rules": _params("S_p: 3\nN_p: 5\n"),
    "models of one run (`--model afvnn,lgmd`) asking for different `gaze_stabilisation`":
        lambda tmp, clip: ["detect", str(clip), "--model", "afvnn,lgmd",
                           "--set", "gaze_stabilisation=translation"],
    "models of one run asking for different `gaze_stabilisation` and `black_bars`":
        lambda tmp, clip: ["detect", str(clip), "--model", "afvnn,lgmd",
                           "--params", "forward-camera"],
    "NaN or infinity (`.nan`, `nan`, `inf`, `1e309`)": _params("B_l: .nan\n"),
    "a file over 1 MiB, or a pipe or device that never ends": _params("#" * (1 << 20) + "\n"),
    "YAML aliases expanding to more than 10,000 values": _params(
        "w_uv: [[&a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1], &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a],"
        " &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b], &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]"
        "], *d, *d]\n"),
    "lists nested too deeply for the YAML reader": _params("w_uv: " + "[" * 100000 + "\n"),
    "`--set KEY=V` (a bare key: AFVNN's) or `--params` when only LGMD runs":
        lambda tmp, clip: ["detect", str(clip), "--model", "lgmd", "--set", "tau=0.3"],
    "`--set` without `=`, or a bad value": lambda tmp, clip: ["detect", str(clip), "--set", "tau"],
    "missing column": lambda tmp, clip: ["batch", str(clip.parent), "--labels",
                                         _file(tmp, "l.csv", "video,start_frame\nclip.avi,1\n")],
    "a file over 1 MiB (some 25,000 rows), or a pipe that never ends":
        _labels("clip.avi,1,2\n" * 90000),
    "end before start": _labels("clip.avi,9,3\n"),
    "negative frame": _labels("clip.avi,-1,3\n"),
    "non-integer frame": _labels("clip.avi,1,2.5\n"),
    "start or end alone": _labels("clip.avi,1,\n"),
    "a row given twice (same video and frames, `020` = `20`; or two negative rows)":
        _labels("clip.avi,20,25\nclip.avi,020,25\n"),
    "a region running past the end of the video (`end_frame` 10^23)":
        _labels("clip.avi,20," + "1" + "0" * 23 + "\n"),
    "`batch`: a labelled video not in the folder": _labels("clip.avi,5,9\ngone.avi,1,2\n"),
    "`detect --labels`: the video is not in the file": lambda tmp, clip: [
        "detect", str(clip), "--plot", str(tmp / "p.png"), "--labels",
        _file(tmp, "l.csv", "video,start_frame,end_frame\nother.avi,1,2\n")],
    "output directory does not exist": lambda tmp, clip: [
        "detect", str(clip), "--csv", str(tmp / "no" / "x.csv")],
    "`--out` whose parent does not exist": lambda tmp, clip: [
        "detect", str(clip), "--out", str(tmp / "no" / "such")],
    "an output that is an input: the video (`SOURCE`, a `batch` video: `FOLDER`), `--labels`, "
    "`--params`, `--lgmd-params`, `--baseline`, the `RESULTS` of `report`":
        lambda tmp, clip: ["detect", str(clip), "--csv", str(clip)],
    "two outputs that are one file (`--json` and `--markdown`)": lambda tmp, clip: [
        "batch", str(clip.parent), "--labels", _file(tmp, "l.csv", "video,start_frame,end_frame\n"
                                                     "clip.avi,5,9\n"),
        "--json", str(tmp / "r"), "--markdown", str(tmp / "r")],
}

#: Rows their named tests run, and why not here.
RUN_ELSEWHERE = {
    "unreadable file": "root reads any file; the named test runs it as another user",
    "zero-frame video (a container with no frame)": "needs a container without frames",
    "truncated avi": "needs a damaged file cut at the right byte",
    "mp4 without its `moov` index (truncated mp4v/H.264)": "needs a damaged file",
    "camera index that does not open (`afvnn detect 7`)": "opens a device",
    "a camera or stream faster than the models (`afvnn detect 0`)": "needs a live feed",
    "read-only directory (`/sys` as root; mode 500 otherwise), for the CSV, MCAP or PNG":
        "a system path as root",
    "`--out` that cannot be created (`/proc/x`)": "a system path",
    "`batch --cache` folder that cannot be created (`/proc/x`)": "a system path",
    "a frame-cache entry that is damaged (truncated, wrong CRC)": "no message: behaviour",
    "disk full mid-run (a write raising `ENOSPC`)": "a write failing mid-run",
    "Ctrl-C mid-video (`detect`)": "a signal mid-run",
    "Ctrl-C during `batch` (once or twice, with workers or `--jobs 1`)": "a signal mid-run",
    "SIGKILL of `batch`": "a signal mid-run",
    "the process stepping the second model killed mid-run": "a child killed mid-run",
}


def _rows_with_tests() -> list[Row]:
    return [r for r in doc_rows() if r.tests]


def _key(row: Row, table: dict[str, str] | dict[str, Case]) -> str | None:
    """The key of ``table`` the row's input starts with (the doc may say more after it)."""
    keys = [k for k in table if row.input.startswith(k)]
    assert len(keys) <= 1, keys
    return keys[0] if keys else None


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """videos/clip.avi: 30 frames, alone in its folder."""
    d = tmp_path_factory.mktemp("videos")
    return write_video(d / "clip.avi", ground_approach_frames(n=30, size=64, contact=25))


@pytest.mark.parametrize("row", [r for r in _rows_with_tests() if _key(r, CASES)],
                         ids=lambda r: r.input[:40])
def test_the_row_is_what_the_tool_does(row: Row, clip: Path, tmp_path: Path) -> None:
    case = CASES[_key(row, CASES) or ""]
    res = CliRunner().invoke(cli, case(tmp_path, clip), prog_name="afvnn")
    assert "Traceback" not in res.output
    assert str(res.exit_code) == row.exit, res.output
    prefix = "afvnn: error: " if res.exit_code else "afvnn: warning: "
    lines = [ln.removeprefix(prefix) for ln in res.stderr.splitlines() if ln.startswith(prefix)]
    assert len(lines) == 1, res.stderr
    assert _pattern(_message(row.message)).fullmatch(lines[0]), (lines[0], row.message)


def _defined_tests() -> dict[str, set[str]]:
    found = {}
    for path in (ROOT / "tests").glob("test_*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        found[path.name] = {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}
    return found


@pytest.mark.parametrize("row", _rows_with_tests(), ids=lambda r: r.input[:40])
def test_every_row_is_run_here_or_by_the_tests_it_names(row: Row) -> None:
    assert (_key(row, CASES) is None) != (_key(row, RUN_ELSEWHERE) is None), row.input
    defined, where = _defined_tests(), "test_errors.py"
    file = re.search(r"\(`tests/(test_\w+\.py)`\)", row.tests)
    if file:
        where = file.group(1)
    names = re.findall(r"`(test_\w+)`", row.tests)
    assert names or row.tests == "same two tests", row.tests
    for name in names:
        assert name in defined[where], f"{name} is not in tests/{where}"
