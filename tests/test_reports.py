"""Reports rendered from the batch results document: JUnit XML, Markdown, JSON, step summary."""

from __future__ import annotations

import copy
import dataclasses
import json
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest

from afvnn_cli.batch import Entry, VideoResult, video_row
from afvnn_cli.errors import OutputError
from afvnn_cli.evaluation.document import Document, Status, build_document, read_json, write_json
from afvnn_cli.evaluation.regressions import regressions
from afvnn_cli.evaluation.render import (
    append_step_summary,
    render_junit,
    render_markdown,
    write_reports,
)


def _doc() -> Document:
    """Seven videos covering every status and outcome."""
    rows = [
        # name, truth, detected (None: missing), error
        ("found.avi", [(10, 19), (30, 39)], [(12, 19), (31, 38)], None),
        ("partial.avi", [(10, 49)], [(20, 21), (70, 72)], None),
        ("neg_clean.avi", [], [], None),
        ("neg_alarm.avi", [], [(5, 7)], None),
        ("broken.avi", [(3, 4)], [], "cannot open video: broken.avi \x00\x07"),
        ("gone.avi", [], None, None),
        ("a|b.avi", None, [(1, 2)], None),
    ]
    records, scores = [], []
    for name, truth, detected, error in rows:
        entry = Entry(name, None if detected is None else Path(name), truth)
        result = None if detected is None else [VideoResult(
            name, name, frames=80, fps=20.0, regions=detected, seconds=1.0, error=error)]
        record, score = video_row(entry, result, ["afvnn"], tolerance=0)
        records.append(record)
        scores += score.values()
    return build_document(records, {"afvnn": scores}, ["afvnn"], version="1.2.3",
                          command="afvnn batch x", folder="x", tolerance=0,
                          params={"afvnn": {"tau": 0.25}}, created="2026-01-01T00:00:00+00:00")


def test_junit_essentials() -> None:
    root = ET.fromstring(render_junit(_doc()).encode())
    assert root.tag == "testsuites"
    (suite,) = root.findall("testsuite")
    cases = suite.findall("testcase")
    # 2 + 1 regions, 3 negatives (one missing), 1 region of the broken video, 1 unlabelled.
    assert len(cases) == 8
    names = [c.get("name") for c in cases]
    assert len(set(names)) == len(names)
    for c in cases:
        assert c.get("classname") and c.get("time") is not None
    failures = suite.findall("testcase/failure")
    errors = suite.findall("testcase/error")
    skipped = suite.findall("testcase/skipped")
    assert (len(failures), len(errors), len(skipped)) == (2, 2, 1)
    for el in (root, suite):
        assert el.get("tests") == "8"
        assert (el.get("failures"), el.get("errors"), el.get("skipped")) == ("2", "2", "1")
        float(el.get("time") or "x")
    by_name = {c.get("name"): c for c in cases}
    partial = by_name["partial.avi region 1 (10-49)"].find("failure")
    assert partial is not None and "detected 20-21, 70-72" in (partial.get("message") or "")
    alarm = by_name["neg_alarm.avi negative"].find("failure")
    assert alarm is not None and "detected 5-7" in (alarm.get("message") or "")
    assert by_name["gone.avi negative"].find("error") is not None
    assert by_name["found.avi region 2 (30-39)"].find("failure") is None
    # The decoder's control characters are replaced, so the XML parses at all.
    assert "\x00" not in (by_name["broken.avi region 1 (3-4)"].find("error").get("message") or "")


def test_junit_times_add_up_to_the_suite_time() -> None:
    suite = ET.fromstring(render_junit(_doc()).encode()).find("testsuite")
    assert suite is not None
    total = sum(float(c.get("time") or 0) for c in suite.findall("testcase"))
    # Six videos ran for 1 s each; the missing one took no time.
    assert total == pytest.approx(6.0, abs=0.01)
    assert float(suite.get("time") or 0) == pytest.approx(6.0, abs=0.01)


def test_markdown_table_and_totals() -> None:
    md = render_markdown(_doc())
    lines = md.splitlines()
    header = next(i for i, line in enumerate(lines) if line.startswith("| video |"))
    rows = lines[header + 2: header + 9]
    assert len(rows) == 7 and all(r.startswith("| ") for r in rows)
    assert lines[header + 9] == ""
    assert ("| found.avi | 80 | 10-19, 30-39 | 12-19, 31-38 | 100 % "
            "| 7 f (0.35 s), 8 f (0.40 s) | 0 |") in rows
    assert any(r.startswith("| a\\|b.avi |") and "unlabelled" in r for r in rows)
    assert any("missing: labelled but not found" in r for r in rows)
    # Found 2 + partial 1 of 3 regions: (1 + 1 + 0.5) / 3 = 83 %.
    assert "success 83 %" in md
    assert "negatives with an alarm: 1 of 2" in md


def test_markdown_cap_drops_rows_and_says_so() -> None:
    doc = _doc()
    doc.videos = doc.videos * 200
    full = render_markdown(doc)
    capped = render_markdown(doc, max_bytes=4000)
    assert len(full.encode()) > 4000 >= len(capped.encode())
    assert "more rows in the JSON results" in capped
    assert "**Totals**" in capped


def test_json_round_trip(tmp_path: Path) -> None:
    doc = _doc()
    path = tmp_path / "r.json"
    write_json(doc, path)
    back = read_json(path)
    assert back == doc
    assert json.loads(path.read_text()) == json.loads(json.dumps(doc.to_json()))
    assert render_markdown(back) == render_markdown(doc)
    assert render_junit(back) == render_junit(doc)


@pytest.mark.parametrize(("text", "message"), [
    ("{not json", "not valid JSON"),
    ('{"format": "something-else"}', "not an afvnn batch results file"),
    ('{"format": "afvnn-batch-results", "schema_version": 99, "videos": [], "totals": {}}',
     "schema version"),
])
def test_bad_results_files(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "r.json"
    path.write_text(text)
    with pytest.raises(OutputError, match=message):
        read_json(path)
    with pytest.raises(OutputError, match="not found"):
        read_json(tmp_path / "absent.json")


def test_step_summary_is_appended(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    summary = tmp_path / "summary.md"
    summary.write_text("# earlier step\n")
    monkeypatch.setenv("GITHUB_STEP_SUMMARY", str(summary))
    write_reports(_doc(), markdown=str(tmp_path / "r.md"))
    text = summary.read_text()
    assert text.startswith("# earlier step\n")
    assert text.endswith((tmp_path / "r.md").read_text())


def test_step_summary_stays_below_the_cap(tmp_path: Path) -> None:
    doc = _doc()
    doc.videos = doc.videos * 100
    summary = tmp_path / "summary.md"
    summary.write_text("x" * 1000)
    assert append_step_summary(doc, summary, limit=6000)
    assert 1000 < summary.stat().st_size < 6000
    # No room left: nothing appended, and the caller is told.
    assert not append_step_summary(doc, summary, limit=summary.stat().st_size + 50)


def test_regressions() -> None:
    base = _doc()
    assert regressions(base, base) == []
    now = copy.deepcopy(base)
    by_name = {v.name: v.models["afvnn"] for v in now.videos}
    by_name["found.avi"].metrics["success"] = 0.5
    by_name["neg_clean.avi"].metrics["false_alarms"] = [[1, 2]]
    by_name["partial.avi"].metrics["success"] = 1.0  # an improvement is no regression
    lines = regressions(now, base)
    assert lines == ["found.avi: success 100 % -> 50 %",
                     "neg_clean.avi: false alarms none -> 1-2"]
    now.videos = [v for v in now.videos if v.name != "found.avi"]
    assert regressions(now, base)[0] == "found.avi: absent from these results (was success 100 %)"


def _as_version(doc: Document, version: int) -> dict[str, Any]:
    """``doc`` as a one-model run of schema ``version`` 1 or 2 wrote it: model fields flat."""
    data = doc.to_json()
    (model,) = data.pop("models")
    counts = {k: data["totals"][k] for k in ("errors", "unlabelled")}
    data.update(schema_version=version, model=model, params=data["params"][model],
                totals={**data["totals"]["models"][model], **counts})
    for video in data["videos"]:
        video.update(video.pop("models")[model])
        if version == 1:
            del video["source"]
    if version == 2:
        data["models"] = [model]
    return data


@pytest.mark.parametrize("version", [1, 2])
def test_older_results_files_are_read_in_the_one_shape(tmp_path: Path, version: int) -> None:
    doc = _doc()
    path = tmp_path / "old.json"
    path.write_text(json.dumps(_as_version(doc, version)))
    old = read_json(path)
    assert old.models == ["afvnn"] and old.params == {"afvnn": {"tau": 0.25}}
    assert [v.models["afvnn"] for v in old.videos] == [v.models["afvnn"] for v in doc.videos]
    assert render_markdown(old) == render_markdown(doc)
    assert render_junit(old) == render_junit(doc)
    assert regressions(doc, old) == [] and regressions(old, doc) == []


def test_one_shape_whatever_the_number_of_models() -> None:
    one = _doc()
    two = dataclasses.replace(
        one, models=["afvnn", "lgmd"], totals={**one.totals, "lgmd": one.totals["afvnn"]},
        videos=[dataclasses.replace(v, models={**v.models, "lgmd": v.models["afvnn"]})
                for v in one.videos])
    shapes = []
    for doc in (one, two):
        data = doc.to_json()
        shapes.append((sorted(data), sorted(data["videos"][0]), sorted(data["totals"])))
        assert all(sorted(v["models"]) == doc.models for v in data["videos"])
        assert sorted(data["totals"]["models"]) == doc.models
    assert shapes[0] == shapes[1]
    assert two.only("afvnn") == one


def test_statuses_are_one_enum() -> None:
    doc = _doc()
    assert {v.status for v in doc.videos} == set(Status)
    assert [s.value for s in Status if s.failed] == ["error", "missing"]
    assert (doc.errors, doc.unlabelled) == (2, 1)
    assert json.loads(json.dumps(doc.to_json()))["videos"][4]["status"] == "error"
