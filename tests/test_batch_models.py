"""``afvnn batch --model afvnn,lgmd``: both models over one decode, reported side by side."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from helpers import invoke_batch

import afvnn_cli.pipeline
from afvnn_cli.cli.main import cli
from afvnn_cli.evaluation.document import Document
from afvnn_cli.evaluation.regressions import regressions
from afvnn_cli.evaluation.render import format_regions
from afvnn_cli.video import VideoSource

NAMES = ["approach.avi", "nested/loom.AVI", "still.avi"]


def _batch(videos: Path, tmp_path: Path, tag: str, *args: str) -> dict[str, Any]:
    out = tmp_path / f"{tag}.json"
    res = invoke_batch(str(videos), "--labels", str(tmp_path / "labels.csv"), "--jobs", "1",
                  "--json", str(out), "--quiet", "--out", str(tmp_path / tag), "--csv", *args)
    assert res.exit_code == 0, res.output
    return json.loads(out.read_text())


@pytest.fixture
def decodes(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Every video the pipeline opens (in this process: --jobs 1)."""
    opened: list[str] = []

    class Counting(VideoSource):
        def __init__(self, source: Any, *args: Any, **kwargs: Any) -> None:
            opened.append(Path(str(source)).name)
            super().__init__(source, *args, **kwargs)

    monkeypatch.setattr(afvnn_cli.pipeline, "VideoSource", Counting)
    return opened


def test_one_decode_equals_separate_batches(folder: Path, tmp_path: Path,
                                            decodes: list[str]) -> None:
    both = _batch(folder, tmp_path, "both", "--model", "afvnn,lgmd")
    assert sorted(decodes) == ["approach.avi", "loom.AVI", "still.avi"]  # once each
    assert both["models"] == ["afvnn", "lgmd"] and "model" not in both
    assert " --model afvnn,lgmd " in both["command"]
    for m in ("afvnn", "lgmd"):
        alone = _batch(folder, tmp_path, m, "--model", m)
        assert [v["name"] for v in both["videos"]] == NAMES
        for v, w in zip(both["videos"], alone["videos"], strict=True):
            mine, its = v["models"][m], w["models"][m]
            assert (v["frames"], mine["detected"], mine["metrics"]) == (
                w["frames"], its["detected"], its["metrics"])
            # Per-model outputs are named per model, and hold what the model alone writes.
            csv = Path(mine["outputs"]["csv"])
            assert csv.name.endswith(f".{m}.csv")
            assert csv.read_bytes() == Path(its["outputs"]["csv"]).read_bytes()
        assert both["totals"]["models"][m] == alone["totals"]["models"][m]
        assert both["totals"]["errors"] == alone["totals"]["errors"]
    # The two models really differ on this folder, or the comparison above proves little.
    assert ([v["models"]["afvnn"] for v in both["videos"]]
            != [v["models"]["lgmd"] for v in both["videos"]])


def test_side_by_side_reports(folder: Path, tmp_path: Path) -> None:
    md, xml, saved = tmp_path / "r.md", tmp_path / "r.xml", tmp_path / "r.json"
    res = invoke_batch(str(folder), "--labels", str(tmp_path / "labels.csv"), "--jobs", "1",
                  "--model", "afvnn,lgmd", "--json", str(saved), "--markdown", str(md),
                  "--junit", str(xml), "--out", str(tmp_path / "o"), "--plot")
    assert res.exit_code == 0, res.output
    lines = md.read_text().splitlines()
    header = next(line for line in lines if line.startswith("| video |"))
    assert header.split(" | ")[:6] == ["| video", "frames", "true regions", "AFVNN regions",
                                       "AFVNN success", "AFVNN latency"]
    assert "| LGMD regions | LGMD success |" in header
    doc = json.loads(saved.read_text())
    row = next(line for line in lines if line.startswith("| nested/loom.AVI |")).split(" | ")
    loom = {m: doc["videos"][1]["models"][m] for m in ("afvnn", "lgmd")}
    assert row[3] == format_regions(loom["afvnn"]["detected"])
    assert row[7] == format_regions(loom["lgmd"]["detected"])
    assert loom["afvnn"]["detected"] != loom["lgmd"]["detected"]
    assert "AFVNN:" in lines and "LGMD:" in lines
    # JUnit: every case once per model, named after it.
    cases = ET.parse(xml).getroot().findall("testsuite/testcase")
    names = [c.get("name") or "" for c in cases]
    assert len(names) == 2 * 3 and len(set(names)) == 6
    assert "lgmd: nested/loom.AVI region 1 (30-39)" in names
    assert {c.get("classname") for c in cases if (c.get("name") or "").startswith("afvnn: ")} \
        == {f"afvnn.afvnn.{n}" for n in NAMES}
    # One PNG per video, showing both models.
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["approach.png", "nested",
                                                                  "still.png"]
    # `afvnn report` renders the saved multi-model results exactly as the batch did.
    again = tmp_path / "again.md"
    assert CliRunner().invoke(cli, ["report", str(saved), "--markdown", str(again),
                                    "-q"]).exit_code == 0
    assert again.read_text() == md.read_text()


def test_baseline_gate_per_model(folder: Path, tmp_path: Path) -> None:
    labels = str(tmp_path / "labels.csv")
    base = tmp_path / "base.json"
    assert invoke_batch(str(folder), "--labels", labels, "--json", str(base), "--jobs", "1",
                   "--model", "afvnn,lgmd", "--quiet").exit_code == 0
    doc = json.loads(base.read_text())
    assert regressions(Document.from_json(doc), Document.from_json(doc)) == []
    # LGMD scored higher on loom in the baseline than now: an LGMD regression only.
    loom = doc["videos"][1]["models"]["lgmd"]["metrics"]
    loom["success"] += 0.5
    better = tmp_path / "better.json"
    better.write_text(json.dumps(doc))
    res = invoke_batch(str(folder), "--labels", labels, "--baseline", str(better), "--jobs", "1",
                  "--model", "afvnn,lgmd", "--quiet")
    assert res.exit_code == 1
    lines = [line for line in res.stderr.splitlines() if "regression:" in line]
    assert len(lines) == 1 and lines[0].startswith("afvnn: regression: lgmd: nested/loom.AVI")
    # A single-model AFVNN baseline is compared with the AFVNN columns only ...
    both = Document.from_json(json.loads(base.read_text()))
    afvnn_only = both.only("afvnn")
    assert regressions(both, afvnn_only) == []
    # ... and a model the baseline has but these results lack cannot pass silently.
    lgmd_only = both.only("lgmd")
    assert regressions(afvnn_only, lgmd_only) == [
        "lgmd: model not in these results (baseline has lgmd)"]
