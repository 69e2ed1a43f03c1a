"""The MCAP sink and reader: round-trip against the CSV, schemas, alarms, frames, atomicity."""

from __future__ import annotations

import base64
import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from helpers import FPS, ScriptedModel, images, looming_frames, scripted_info, write_video
from hypothesis import given, settings
from hypothesis import strategies as st
from jsonschema import Draft202012Validator
from mcap.reader import make_reader

import afvnn_cli
from afvnn_cli.cli.main import cli
from afvnn_cli.mcap_reader import JsonDecoderFactory, McapReadError, read_mcap, read_mcap_metadata
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import Params
from afvnn_cli.pipeline import frames_from_arrays, run_frames
from afvnn_cli.video import Frame
from afvnn_cli.writers import mcap_writer
from afvnn_cli.writers.base import RunInfo
from afvnn_cli.writers.mcap_writer import ALARM_TOPIC, FRAME_TOPIC, SIGNALS_TOPIC, MCAPWriter


def run_scripted(path: Path, alarms: list[int], frames: bool = False,
                 bad: dict[int, float] | None = None) -> list[np.ndarray]:
    model = ScriptedModel(alarms, bad)
    imgs = images(len(alarms))
    run_frames(frames_from_arrays(imgs, FPS), scripted_info(model, len(alarms)), model,
               [MCAPWriter(path, frames=frames)])
    return imgs


def messages(path: Path, topic: str) -> list[tuple[Any, Any, Any]]:
    """(schema, message record, decoded JSON) of every message on ``topic``, in log order."""
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[JsonDecoderFactory()])
        return [(m.schema, m.message, m.decoded_message)
                for m in reader.iter_decoded_messages(topics=[topic])]


def strict_json(data: bytes) -> Any:
    def reject(name: str) -> None:
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(data, parse_constant=reject)


def assert_valid(path: Path, topic: str) -> list[Any]:
    """Every message on ``topic`` is strict JSON valid against its channel's JSON Schema.

    A ``null`` (a non-finite float) stands for an absent value: the schemas give one
    type name per field, as Foxglove requires, and leave those fields unrequired.
    """
    decoded = []
    for schema, message, value in messages(path, topic):
        assert schema.encoding == "jsonschema"
        schema_json = json.loads(schema.data)
        Draft202012Validator.check_schema(schema_json)
        present = {k: v for k, v in strict_json(message.data).items() if v is not None}
        Draft202012Validator(schema_json).validate(present)
        decoded.append(value)
    return decoded


@pytest.fixture
def cli_run(tmp_path: Path) -> dict[str, Any]:
    """One CLI run over a 40-frame looming clip writing CSV and MCAP (with frames)."""
    video = write_video(tmp_path / "clip.avi", looming_frames(40), FPS)
    csv_path, mcap_path = tmp_path / "clip.csv", tmp_path / "clip.mcap"
    res = CliRunner().invoke(cli, ["detect", str(video), "--csv", str(csv_path),
                                   "--mcap", str(mcap_path), "--mcap-frames", "-q"])
    assert res.exit_code == 0, res.output
    return {"csv": csv_path, "mcap": mcap_path}


def test_signals_equal_the_csv_of_the_same_run(cli_run: dict[str, Any]) -> None:
    with cli_run["csv"].open() as f:
        rows = list(csv.DictReader(f))
    signals = assert_valid(cli_run["mcap"], SIGNALS_TOPIC)
    assert len(signals) == len(rows) == 40
    for row, msg in zip(rows, signals, strict=True):
        assert list(msg)[: len(row)] == list(row)  # CSV columns first, in CSV order
        for key, text in row.items():
            want = int(text) if isinstance(msg[key], int) else float(text)
            assert msg[key] == want, key
    debug = set(signals[0]) - set(rows[0])
    assert debug == set(AFVNNModel.debug_columns)


def test_read_mcap_equals_the_csv_dataframe(cli_run: dict[str, Any]) -> None:
    pd.testing.assert_frame_equal(read_mcap(cli_run["mcap"]), afvnn_cli.read_csv(cli_run["csv"]),
                                  check_exact=True)
    wide = read_mcap(cli_run["mcap"], debug=True)
    assert list(wide.columns[10:]) == list(AFVNNModel.debug_columns)


def test_timestamps_summary_and_metadata(cli_run: dict[str, Any]) -> None:
    path = cli_run["mcap"]
    for _, message, value in messages(path, SIGNALS_TOPIC):
        assert message.log_time == message.publish_time == round(value["time_s"] * 1e9)
        assert message.log_time == value["frame"] * 40_000_000  # 25 fps: 40 ms a frame
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    # The index that lets tools seek: chunk and metadata indexes, statistics.
    assert summary is not None and summary.chunk_indexes
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert [m.name for m in summary.metadata_indexes] == ["afvnn"]
    topics = {c.topic: c.id for c in summary.channels.values()}
    assert summary.statistics.channel_message_counts[topics[SIGNALS_TOPIC]] == 40
    meta = read_mcap_metadata(path)
    assert meta["source"] == "clip.avi" and meta["fps"] == FPS
    assert (meta["width"], meta["height"], meta["frames"]) == (128, 128, 40)
    assert meta["partial"] is False and meta["version"] == afvnn_cli.__version__
    assert meta["params"] == Params().to_dict()
    assert meta["columns"] == ["frame", "time_s", *AFVNNModel.columns]


def test_frames_channel_holds_the_model_input(cli_run: dict[str, Any], tmp_path: Path) -> None:
    frames = assert_valid(cli_run["mcap"], FRAME_TOPIC)
    assert len(frames) == 40
    assert all(len(base64.b64decode(m["data"])) == 128 * 128 == m["width"] * m["height"]
               for m in frames)
    # Exact pixels, from in-memory frames: the message carries what the model saw.
    path = tmp_path / "scripted.mcap"
    imgs = run_scripted(path, [0] * 5, frames=True)
    decoded = assert_valid(path, FRAME_TOPIC)
    for img, (_, message, m) in zip(imgs, messages(path, FRAME_TOPIC), strict=True):
        pixels = np.frombuffer(base64.b64decode(m["data"]), np.uint8)
        assert np.array_equal(pixels.reshape(m["height"], m["step"]), img)
        assert m["encoding"] == "mono8"
        assert m["timestamp"]["sec"] * 10**9 + m["timestamp"]["nsec"] == message.log_time
    assert len(decoded) == 5


def test_no_frames_channel_by_default(tmp_path: Path) -> None:
    path = tmp_path / "s.mcap"
    run_scripted(path, [0, 0, 0])
    assert messages(path, FRAME_TOPIC) == []
    assert len(messages(path, SIGNALS_TOPIC)) == 3


def test_alarm_channel_carries_state_changes_only(tmp_path: Path) -> None:
    path = tmp_path / "alarm.mcap"
    run_scripted(path, [0, 1, 1, 0, 0, 1, 1, 1])
    got = [(m["frame"], m["alarm"], m["start_frame"], m.get("end_frame"), m["at_end"])
           for m in assert_valid(path, ALARM_TOPIC)]
    # On at 1, off at 3 closing 1-2; on at 5, still on at the last frame 7: closed 5-7.
    assert got == [(1, True, 1, None, False), (3, False, 1, 2, False),
                   (5, True, 5, None, False), (7, False, 5, 7, True)]
    off = assert_valid(path, ALARM_TOPIC)[1]
    assert (off["start_time_s"], off["end_time_s"]) == (1 / FPS, 2 / FPS)


def test_non_finite_values_are_null(tmp_path: Path) -> None:
    path = tmp_path / "nan.mcap"
    run_scripted(path, [0, 0, 0, 0], bad={1: math.nan, 2: math.inf, 3: -math.inf})
    signals = assert_valid(path, SIGNALS_TOPIC)  # strict JSON: no NaN/Infinity tokens
    assert [m["medulla_sum"] is None for m in signals] == [False, True, True, True]
    table = read_mcap(path, debug=True)
    assert table["medulla_sum"].isna().tolist() == [False, True, True, True]


def _interrupt_after(frames: list[np.ndarray], k: int) -> Iterator[Frame]:
    for frame in frames_from_arrays(frames, FPS):
        if frame.index == k:
            raise KeyboardInterrupt
        yield frame


def test_interrupted_run_finishes_a_partial_file(tmp_path: Path) -> None:
    path = tmp_path / "cut.mcap"
    model = ScriptedModel([0, 1, 1, 1, 1, 1])
    result = run_frames(_interrupt_after(images(6), 4), scripted_info(model, 6), model,
                        [MCAPWriter(path)])
    assert result.interrupted
    meta = read_mcap_metadata(path)
    assert meta["partial"] is True and meta["frames"] == 4
    assert len(assert_valid(path, SIGNALS_TOPIC)) == 4
    # The open alarm region is closed at the last frame written.
    assert assert_valid(path, ALARM_TOPIC)[-1]["end_frame"] == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.mcap"]


class _Failing:
    """A sink that breaks mid-run, so the pipeline must abort every other sink."""

    def open(self, info: RunInfo) -> None: ...

    def write(self, record: dict[str, Any], frame: Any = None) -> None:
        if record["frame"] == 2:
            raise RuntimeError("sink broke")

    def close(self, partial: bool = False) -> None: ...

    def abort(self) -> None: ...


def test_failed_run_leaves_no_file_and_no_temp(tmp_path: Path) -> None:
    model = ScriptedModel([0] * 5)
    with pytest.raises(RuntimeError):
        run_frames(frames_from_arrays(images(5), FPS), scripted_info(model, 5), model,
                   [MCAPWriter(tmp_path / "x.mcap"), _Failing()])
    assert list(tmp_path.iterdir()) == []


def test_sigkill_mid_run_leaves_no_file_claiming_completion(tmp_path: Path) -> None:
    frames = looming_frames(400, contact=390)
    video = write_video(tmp_path / "long.avi", frames, FPS)
    target = tmp_path / "long.mcap"
    env = {**os.environ, "CI": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "afvnn_cli", "detect", str(video),
                             "--mcap", str(target), "-q"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    # Kill as soon as the temporary file exists: decoding has started.
    while (not list(tmp_path.glob(".afvnn-*.tmp")) and proc.poll() is None
           and time.monotonic() < deadline):
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    if target.exists():  # the run won the race: then the file must be whole
        assert read_mcap_metadata(target)["frames"] == 400
        assert read_mcap_metadata(target)["partial"] is False
    else:
        assert proc.returncode == -signal.SIGKILL
    assert list(tmp_path.glob(".afvnn-*.tmp")) or target.exists()


def test_reader_errors_are_one_line(tmp_path: Path) -> None:
    whole = tmp_path / "whole.mcap"
    run_scripted(whole, [0] * 5)
    data = whole.read_bytes()
    bad = tmp_path / "bad.mcap"
    for content in (b"hello", data[:100], data[: len(data) // 2], data[:-1]):
        bad.write_bytes(content)
        with pytest.raises(McapReadError, match="cannot read MCAP") as err:
            read_mcap(bad)
        assert "\n" not in str(err.value)
    with pytest.raises(McapReadError, match="not found"):
        read_mcap_metadata(tmp_path / "missing.mcap")


_VALUES = st.one_of(
    st.integers(-(2**70), 2**70), st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-310, 5e-324, 1.7976931348623157e308, True, False]),
    st.text(max_size=4))


@settings(max_examples=150, deadline=None, database=None, derandomize=True)
@given(st.lists(_VALUES, min_size=3, max_size=3))
def test_fast_signals_encoding_is_byte_for_byte_json_dumps(values: list[Any]) -> None:
    keys = ("frame", "time_s", "membrane_potential")
    record = dict(zip(keys, values, strict=True))
    expected = json.dumps({k: mcap_writer.finite(v) for k, v in record.items()},
                          allow_nan=False, separators=(",", ":")).encode()
    assert mcap_writer.signals_encoder(keys)(record) == expected
