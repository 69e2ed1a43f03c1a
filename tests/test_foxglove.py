"""Foxglove shows every afvnn topic: one type name per field, checked in Python and in Node.

The Node check reads the file with Foxglove's own MCAP reader (``@mcap/core``) and
compares ``foxglove.*`` schemas with ``@foxglove/schemas``; it runs when ``node``
and ``npm`` are on PATH and installs those packages once into a cache directory
outside the repository (nothing from npm is committed).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from foxglove_rule import foxglove_errors
from helpers import ground_approach_frames, write_video
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import Writer

from afvnn_cli.cli.main import cli
from afvnn_cli.writers.mcap_writer import ALARM_TOPIC, FRAME_TOPIC, SIGNALS_TOPIC

NODE_PACKAGES = ("@mcap/core@2.2.2", "@foxglove/schemas@2.1.0", "fzstd@0.1.1")
CHECK_JS = Path(__file__).parent / "foxglove" / "check.js"


@pytest.fixture(scope="module")
def mcaps(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Every topic afvnn writes: both models, frames on, a clip that alarms."""
    d = tmp_path_factory.mktemp("fox")
    video = write_video(d / "ground.avi", ground_approach_frames(60), 25.0)
    res = CliRunner().invoke(cli, ["detect", str(video), "--model", "afvnn,lgmd", "--mcap",
                                   str(d / "run.mcap"), "--mcap-frames", "--mcap-layers",
                                   "-q"])
    assert res.exit_code == 0, res.output
    return {"afvnn": d / "run.afvnn.mcap", "lgmd": d / "run.lgmd.mcap"}


def schemas(path: Path) -> dict[str, tuple[str, dict[str, Any]]]:
    """topic -> (schema name, parsed JSON Schema) of every channel in ``path``."""
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {c.topic: (summary.schemas[c.schema_id].name,
                      json.loads(summary.schemas[c.schema_id].data))
            for c in summary.channels.values()}


def test_every_schema_afvnn_writes_passes_foxglove_rule(mcaps: dict[str, Path]) -> None:
    seen = {}
    for model, path in mcaps.items():
        for topic, (name, schema) in schemas(path).items():
            assert foxglove_errors(schema) == [], (model, topic)
            seen[(model, topic)] = name
    assert seen[("afvnn", SIGNALS_TOPIC)] == "afvnn.Signals.afvnn"
    assert seen[("lgmd", SIGNALS_TOPIC)] == "afvnn.Signals.lgmd"
    assert seen[("afvnn", ALARM_TOPIC)] == "afvnn.Alarm"
    assert seen[("afvnn", FRAME_TOPIC)] == "foxglove.RawImage"
    for layer in ("retina", "lamina", "medulla", "direction"):
        assert seen[("afvnn", f"/afvnn/layer/{layer}")] == "foxglove.RawImage"


def test_the_rule_refuses_what_foxglove_refuses() -> None:
    ok = {"type": "object", "properties": {"x": {"type": "number"},
                                           "t": {"type": "object", "properties": {
                                               "sec": {"type": "integer"}}}}}
    assert foxglove_errors(ok) == []
    union = {"type": "object", "properties": {"x": {"type": ["number", "null"]}}}
    assert foxglove_errors(union) == ["x: unsupported type ['number', 'null'] "
                                      "(Foxglove takes one type name)"]
    nested = {"type": "object", "properties": {"t": {"type": "object", "properties": {
        "sec": {"type": "null"}}}}}
    assert foxglove_errors(nested) == ["t.sec: unsupported type 'null' (Foxglove takes one "
                                       "type name)"]


def _node_modules() -> Path:
    """The npm packages of the check, installed once into a cache outside the repository."""
    if not (shutil.which("node") and shutil.which("npm")):
        pytest.skip("node/npm not on PATH: the Foxglove reader check needs them")
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "afvnn-foxglove"
    modules = cache / "-".join(p.replace("/", "_") for p in NODE_PACKAGES) / "node_modules"
    if modules.is_dir():
        return modules
    modules.parent.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=modules.parent.parent))
    proc = subprocess.run(["npm", "install", "--no-audit", "--no-fund", "--no-save",
                           "--prefix", str(tmp), *NODE_PACKAGES],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        shutil.rmtree(tmp, ignore_errors=True)
        pytest.skip(f"npm could not install {' '.join(NODE_PACKAGES)}: {proc.stderr[-300:]}")
    os.replace(tmp, modules.parent)  # atomic: a half-done install is never used
    return modules


def foxglove_check(path: Path) -> dict[str, Any]:
    modules = _node_modules()
    proc = subprocess.run(["node", str(CHECK_JS), str(path)], capture_output=True, text=True,
                          timeout=120, env={**os.environ, "NODE_PATH": str(modules)})
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_foxglove_reader_accepts_every_topic(mcaps: dict[str, Path]) -> None:
    report = foxglove_check(mcaps["afvnn"])
    assert report["errors"] == []
    topics = report["topics"]
    assert topics[SIGNALS_TOPIC] == {"schema": "afvnn.Signals.afvnn", "messages": 60}
    assert topics[FRAME_TOPIC] == {"schema": "foxglove.RawImage", "messages": 60}
    assert topics[ALARM_TOPIC]["messages"] >= 1
    assert foxglove_check(mcaps["lgmd"])["errors"] == []


def test_foxglove_reader_check_catches_a_union(tmp_path: Path) -> None:
    """The Node check is not a rubber stamp: the old nullable schema is refused."""
    path = tmp_path / "union.mcap"
    schema = {"type": "object", "title": "old", "properties": {"x": {"type": ["number", "null"]}}}
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("old", SchemaEncoding.JSONSchema, json.dumps(schema).encode())
        cid = w.register_channel("/old", MessageEncoding.JSON, sid)
        w.add_message(cid, log_time=0, publish_time=0, data=b'{"x": null}')
        w.finish()
    assert foxglove_check(path)["errors"] == ['/old: x: unsupported type ["number","null"]']
