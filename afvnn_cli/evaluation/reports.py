"""The batch results document and what is rendered from it: Markdown, JUnit XML, JSON.

Everything here works on the results document (a JSON-ready dict, see
:func:`results_document`), so ``afvnn report`` renders saved results exactly as
``afvnn batch`` did, without re-running anything.

A document of several models run over one decode (``models: [afvnn, lgmd]``)
keeps each video's shared facts (frames, truth, status) once and its per-model
ones (:data:`PER_MODEL_KEYS`) under ``video["models"][name]``; the totals of
each model are under ``totals["models"][name]``. :func:`model_view` turns it
into the single-model document of one model, which every renderer reads; the
tables then put the models' columns side by side, as the paper's Tables 2 and 3.
"""

from __future__ import annotations

import json
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from afvnn_cli.atomic import atomic_write
from afvnn_cli.errors import OutputError
from afvnn_cli.evaluation.metrics import Totals, VideoScore

FORMAT = "afvnn-batch-results"
#: 2 added ``models`` (and multi-model documents), ``complete`` and each video's
#: ``source``; version 1 documents (one model) are still read.
SCHEMA_VERSION = 2
READABLE_VERSIONS = (1, 2)
#: A video's fields that belong to one model; the others are shared by all models.
PER_MODEL_KEYS = ("detected", "outputs", "metrics")
#: GitHub refuses a step summary of 1 MiB or more; stay a little below.
STEP_SUMMARY_LIMIT = 1024 * 1024 - 1024

Doc = dict[str, Any]


# --- building the document ---------------------------------------------------------------

def score_to_dict(score: VideoScore) -> dict[str, Any]:
    """The JSON form of one video's metrics."""
    return {
        "success": score.success,
        "precision": score.precision,
        "recall": score.recall,
        "f1": score.f1,
        "tp": score.tp,
        "fp": score.fp,
        "fn": score.fn,
        "alarmed": score.alarmed,
        "false_alarms": [list(r) for r in score.false_alarms],
        "regions": [
            {
                "start": r.start, "end": r.end, "outcome": r.outcome, "score": r.score,
                "coverage": r.coverage, "detected": [list(d) for d in r.detected],
                "latency_frames": r.latency_frames, "latency_s": r.latency_s,
            }
            for r in score.regions
        ],
    }


def totals_to_dict(t: Totals) -> dict[str, Any]:
    """The JSON form of the summed counts and the ratios of the sums."""
    return {
        "videos": t.videos, "regions": t.regions, "found": t.found, "partial": t.partial,
        "missed": t.missed, "success": t.success, "negatives": t.negatives,
        "negatives_alarmed": t.negatives_alarmed, "false_alarms": t.false_alarms,
        "tp": t.tp, "fp": t.fp, "fn": t.fn,
        "precision": t.precision, "recall": t.recall, "f1": t.f1,
        "median_latency_frames": t.median_latency_frames,
    }


def results_document(videos: Sequence[Mapping[str, Any]], totals: Totals | Mapping[str, Totals],
                     **meta: Any) -> Doc:
    """Assemble the document: ``meta`` (version, command, params, ...), videos, totals.

    ``videos`` are the per-video records built by :func:`afvnn_cli.batch.video_record`
    (one model, ``totals`` a :class:`Totals`) or merged by :func:`merge_models`
    (several, ``totals`` maps each model name to its :class:`Totals`).
    """
    statuses = [v["status"] for v in videos]
    counts = {"errors": sum(s in ("error", "missing") for s in statuses),
              "unlabelled": statuses.count("unlabelled")}
    if isinstance(totals, Totals):
        summed = {**totals_to_dict(totals), **counts}
    else:
        summed = {**counts, "models": {m: totals_to_dict(t) for m, t in totals.items()}}
    return {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        **meta,
        "videos": [dict(v) for v in videos],
        "totals": summed,
    }


def merge_models(records: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """One video's records of several models (name -> single-model record) as one record.

    The shared fields come from the first model's record (they agree: one decode).
    """
    first = next(iter(records.values()))
    merged = {k: v for k, v in first.items() if k not in PER_MODEL_KEYS}
    merged["models"] = {m: {k: r[k] for k in PER_MODEL_KEYS} for m, r in records.items()}
    return merged


def model_names(doc: Mapping[str, Any]) -> list[str]:
    """The models of a document, in column order (a version 1 document has one)."""
    return list(doc.get("models") or [doc.get("model", "afvnn")])


def model_view(doc: Doc, model: str) -> Doc:
    """The single-model document of ``model``; a single-model ``doc`` is returned as is."""
    names = model_names(doc)
    if len(names) == 1:
        return doc
    videos = [{**{k: v for k, v in video.items() if k != "models"}, **video["models"][model]}
              for video in doc["videos"]]
    counts = {k: v for k, v in doc["totals"].items() if k != "models"}
    return {**doc, "model": model, "models": [model], "videos": videos,
            "totals": {**doc["totals"]["models"][model], **counts}}


# --- JSON ----------------------------------------------------------------------------------

def write_json(doc: Doc, path: str | os.PathLike[str]) -> None:
    with atomic_write(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=2, allow_nan=False)
        f.write("\n")


def read_json(path: str | os.PathLike[str]) -> Doc:
    """Load a results document written by ``afvnn batch --json``.

    Raises
    ------
    OutputError
        Unreadable file, invalid JSON, or not a results document.
    """
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise OutputError(f"results file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise OutputError(f"cannot read results file {path}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise OutputError(f"{path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    if (not isinstance(doc, dict) or doc.get("format") != FORMAT
            or not isinstance(doc.get("videos"), list) or not isinstance(doc.get("totals"), dict)):
        raise OutputError(f"{path}: not an afvnn batch results file (write one with --json)")
    if doc.get("schema_version") not in READABLE_VERSIONS:
        raise OutputError(f"{path}: results schema version {doc.get('schema_version')!r}, "
                          f"this afvnn reads versions "
                          f"{', '.join(map(str, READABLE_VERSIONS))}")
    return doc


# --- text helpers --------------------------------------------------------------------------

def format_regions(regions: Iterable[Sequence[int]]) -> str:
    """``12-25, 27-52`` (single frames as ``31``); ``none`` for no region."""
    parts = [f"{a}" if a == b else f"{a}-{b}" for a, b in regions]
    return ", ".join(parts) or "none"


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.0f} %"


def _ratio(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def format_latency(video: Mapping[str, Any]) -> str:
    """Per true region: frames (and seconds) from the first alarm to the contact."""
    regions = (video.get("metrics") or {}).get("regions", [])
    parts = []
    for r in regions:
        if r["latency_frames"] is None:
            parts.append("-")
        elif r["latency_s"] is None:
            parts.append(f"{r['latency_frames']} f")
        else:
            parts.append(f"{r['latency_frames']} f ({r['latency_s']:.2f} s)")
    return ", ".join(parts) or "-"


def format_success(video: Mapping[str, Any]) -> str:
    if video["status"] in ("error", "missing"):
        return f"{video['status']}: {video['error']}"
    if video["status"] == "unlabelled":
        return "unlabelled"
    return _pct(video["metrics"]["success"])


def false_alarm_count(video: Mapping[str, Any]) -> str:
    metrics = video.get("metrics")
    return "-" if not metrics else str(len(metrics["false_alarms"]))


def _single_rows(doc: Doc) -> list[list[str]]:
    rows = []
    for v in doc["videos"]:
        truth = "unlabelled" if v["truth"] is None else format_regions(v["truth"])
        detected = "-" if v["status"] == "missing" else format_regions(v["detected"])
        frames = str(v["frames"]) if v["status"] != "missing" else "-"
        rows.append([v["name"], frames, truth, detected, format_success(v), format_latency(v),
                     false_alarm_count(v)])
    return rows


def table_rows(doc: Doc) -> list[list[str]]:
    """The Table-2-style rows shared by the Markdown report and the terminal table.

    With several models each model's columns (regions, success, latency, false
    alarms) follow the shared ones, model after model, as in :func:`headers`.
    """
    per_model = [_single_rows(model_view(doc, m)) for m in model_names(doc)]
    return [row[0][:3] + [c for r in row for c in r[3:]] for row in zip(*per_model, strict=True)]


HEADERS = ("video", "frames", "true regions", "detected regions", "success", "latency",
           "false alarms")
#: Columns right-aligned in the tables (counts and percentages).
RIGHT_ALIGNED = ("frames", "success", "false alarms")


def headers(doc: Doc) -> list[str]:
    """Column titles of :func:`table_rows`: ``AFVNN regions, AFVNN success, ...`` per model."""
    names = model_names(doc)
    if len(names) == 1:
        return list(HEADERS)
    per_model = ("regions", "success", "latency", "false alarms")
    return [*HEADERS[:3], *(f"{m.upper()} {h}" for m in names for h in per_model)]


def right_aligned(header: str) -> bool:
    return header.endswith(RIGHT_ALIGNED)


def totals_lines(doc: Doc) -> list[str]:
    """The totals as list items; with several models a block per model, headed by its name."""
    names = model_names(doc)
    if len(names) == 1:
        return _totals_lines(doc)
    lines = []
    for m in names:
        lines += [f"{m.upper()}:", *_totals_lines(model_view(doc, m))]
    return lines


def _totals_lines(doc: Doc) -> list[str]:
    t = doc["totals"]
    latency = t["median_latency_frames"]
    return [
        f"- videos: {t['videos']} scored ({t['negatives']} negative), {t['errors']} errors, "
        f"{t['unlabelled']} unlabelled",
        f"- true regions: {t['regions']}: {t['found']} found, {t['partial']} partly found, "
        f"{t['missed']} missed; success {_pct(t['success'])} (summed over regions)",
        f"- frames: TP {t['tp']}, FP {t['fp']}, FN {t['fn']}; precision {_ratio(t['precision'])}, "
        f"recall {_ratio(t['recall'])}, F1 {_ratio(t['f1'])}",
        f"- false alarms: {t['false_alarms']} regions outside every true region; "
        f"negatives with an alarm: {t['negatives_alarmed']} of {t['negatives']}",
        f"- median latency: {'-' if latency is None else f'{latency:g} frames'} before contact",
    ]


# --- Markdown ------------------------------------------------------------------------------

def _cell(text: str) -> str:
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def render_markdown(doc: Doc, max_bytes: int | None = None) -> str:
    """A Markdown report: the per-video table and the totals.

    With ``max_bytes`` video rows are dropped from the end (and a note says how
    many) until the UTF-8 text fits; the header and totals are always kept.
    """
    cols = headers(doc)
    head = [
        f"## afvnn batch: {_cell(str(doc.get('folder', '')))}",
        "",
        f"afvnn {doc.get('version', '?')}, model {doc.get('model', '?')}, "
        f"tolerance {doc.get('tolerance', 0)} frames",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "|".join("---:" if right_aligned(h) else "---" for h in cols) + "|",
    ]
    rows = ["| " + " | ".join(_cell(c) for c in row) + " |" for row in table_rows(doc)]
    tail = ["", "**Totals**", "", *totals_lines(doc), ""]

    def text(kept: int) -> str:
        omitted = len(rows) - kept
        note = ([f"| ... {omitted} more rows in the JSON results |" + " |" * (len(cols) - 1)]
                if omitted else [])
        return "\n".join(head + rows[:kept] + note + tail)

    kept = len(rows)
    out = text(kept)
    while max_bytes is not None and kept > 0 and len(out.encode()) > max_bytes:
        kept = max(0, kept - max(1, (len(out.encode()) - max_bytes) // 80))
        out = text(kept)
    return out


def write_markdown(doc: Doc, path: str | os.PathLike[str]) -> None:
    with atomic_write(path, "w", encoding="utf-8") as f:
        f.write(render_markdown(doc))


def append_step_summary(doc: Doc, path: str | os.PathLike[str],
                        limit: int = STEP_SUMMARY_LIMIT) -> bool:
    """Append the Markdown report to GitHub's step summary, keeping the file under ``limit``.

    The runner collects this file after the step, so it is appended in one
    write rather than replaced. Returns False when no room is left.
    """
    path = Path(path)
    try:
        used = path.stat().st_size if path.exists() else 0
        room = limit - used - 1
        text = render_markdown(doc, max_bytes=room)
        if len(text.encode()) > room:
            return False
        with path.open("a", encoding="utf-8") as f:
            f.write("\n" + text)
    except OSError as exc:
        raise OutputError(f"cannot append to GITHUB_STEP_SUMMARY {path}: "
                          f"{exc.strerror or exc}") from None
    return True


# --- JUnit XML -----------------------------------------------------------------------------

_XML_BAD = re.compile("[^\u0009\u000a\u000d\u0020-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def _x(text: str) -> str:
    """Drop characters XML 1.0 cannot hold (decoder messages may carry them)."""
    return _XML_BAD.sub("?", text)


def _cases(video: Mapping[str, Any]) -> list[tuple[str, str, str | None]]:
    """(name, kind, message) per test case; kind is pass, failure, error or skipped."""
    name = video["name"]
    detected = format_regions(video.get("detected") or [])
    if video["status"] == "unlabelled":
        return [(f"{name} unlabelled", "skipped", "no labels for this video")]
    truth = video["truth"] or []
    names = ([f"{name} region {i} ({format_regions([r])})" for i, r in enumerate(truth, 1)]
             or [f"{name} negative"])
    if video["status"] in ("error", "missing"):
        return [(n, "error", f"{video['status']}: {video['error']}") for n in names]
    metrics = video["metrics"]
    if not truth:
        if metrics["alarmed"]:
            return [(names[0], "failure", f"false alarm on a negative video: detected {detected}")]
        return [(names[0], "pass", None)]
    cases = []
    for n, r in zip(names, metrics["regions"], strict=True):
        if r["outcome"] == "found":
            cases.append((n, "pass", None))
        else:
            cases.append((n, "failure", f"{r['outcome']} (coverage {100 * r['coverage']:.0f} %, "
                                        f"score {100 * r['score']:.0f} %): detected {detected}"))
    return cases


def _model_cases(doc: Doc, video_index: int) -> list[tuple[str, str, str, str | None]]:
    """(classname, name, kind, message) of one video's cases, for every model of ``doc``.

    With several models each case is named after its model (``lgmd: clip.mp4 region 1``,
    class ``afvnn.lgmd.clip.mp4``), so a CI report lists the models apart.
    """
    names = model_names(doc)
    out = []
    for m in names:
        video = model_view(doc, m)["videos"][video_index]
        prefix, cls = (f"{m}: ", f"afvnn.{m}.") if len(names) > 1 else ("", "afvnn.")
        out += [(cls + video["name"], prefix + n, kind, message)
                for n, kind, message in _cases(video)]
    return out


def render_junit(doc: Doc) -> str:
    """JUnit XML: one test case per true region and per negative video (per model).

    Missing or undecodable videos are ``<error>``, missed or partly found regions
    and alarms on negatives ``<failure>``, unlabelled videos ``<skipped>``.
    """
    counts = {"tests": 0, "failure": 0, "error": 0, "skipped": 0}
    total_time = 0.0
    suite = ET.Element("testsuite", name="afvnn batch")
    for i, video in enumerate(doc["videos"]):
        cases = _model_cases(doc, i)
        share = float(video.get("seconds") or 0.0) / len(cases)
        for classname, name, kind, message in cases:
            counts["tests"] += 1
            total_time += share
            case = ET.SubElement(suite, "testcase", classname=_x(classname),
                                 name=_x(name), time=f"{share:.3f}")
            if kind != "pass":
                counts[kind] += 1
                ET.SubElement(case, kind, message=_x(message or ""), type=kind).text = _x(
                    message or "")
    attrs = {"tests": str(counts["tests"]), "failures": str(counts["failure"]),
             "errors": str(counts["error"]), "skipped": str(counts["skipped"]),
             "time": f"{total_time:.3f}"}
    suite.attrib.update(attrs)
    if doc.get("created"):
        suite.set("timestamp", str(doc["created"]))
    root = ET.Element("testsuites", name="afvnn", **attrs)
    root.append(suite)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def write_junit(doc: Doc, path: str | os.PathLike[str]) -> None:
    with atomic_write(path, "w", encoding="utf-8") as f:
        f.write(render_junit(doc))


# --- regression gate -----------------------------------------------------------------------

def regressions(doc: Doc, baseline: Doc) -> list[str]:
    """What got worse since ``baseline``: one line per lower success or new false alarm.

    Compared model by model (lines are prefixed ``MODEL: `` when either document
    has several); a model of the baseline absent from ``doc`` is one line. A video
    of the baseline that is now missing or failed counts as a drop to 0 %; videos
    new since the baseline cannot regress.
    """
    now_models, old_models = model_names(doc), model_names(baseline)
    prefixed = len(now_models) > 1 or len(old_models) > 1
    out = []
    for m in old_models:
        prefix = f"{m}: " if prefixed else ""
        if m not in now_models:
            out.append(f"{m}: model not in these results (baseline has {', '.join(old_models)})")
            continue
        out += [prefix + line
                for line in _regressions(model_view(doc, m), model_view(baseline, m))]
    return out


def _regressions(doc: Doc, baseline: Doc) -> list[str]:
    now = {v["name"]: v for v in doc["videos"]}
    out = []
    for old in baseline.get("videos", []):
        name, old_m = old["name"], old.get("metrics")
        if not old_m:
            continue
        new = now.get(name)
        new_m = new.get("metrics") if new else None
        if not new_m:
            why = "absent from these results" if new is None else f"{new['status']}: {new['error']}"
            out.append(f"{name}: {why} (was success {_pct(old_m['success'])})")
            continue
        if old_m["success"] is not None and (new_m["success"] or 0.0) < old_m["success"] - 1e-9:
            out.append(f"{name}: success {_pct(old_m['success'])} -> {_pct(new_m['success'])}")
        new_fa = {tuple(r) for r in new_m["false_alarms"]}
        old_fa = {tuple(r) for r in old_m["false_alarms"]}
        if len(new_fa) > len(old_fa):
            out.append(f"{name}: false alarms {format_regions(sorted(old_fa))} -> "
                       f"{format_regions(sorted(new_fa))}")
    return out


def write_reports(doc: Doc, markdown: str | None = None, junit: str | None = None,
                  json_path: str | None = None) -> list[str]:
    """Write the requested reports; with ``--markdown`` also the GitHub step summary.

    Returns warnings to show (a step summary that did not fit).
    """
    warnings = []
    if json_path:
        write_json(doc, json_path)
    if junit:
        write_junit(doc, junit)
    if markdown:
        write_markdown(doc, markdown)
        summary = os.environ.get("GITHUB_STEP_SUMMARY")
        if summary and not append_step_summary(doc, summary):
            warnings.append(f"GITHUB_STEP_SUMMARY {summary} is full (1 MiB); summary not added")
    return warnings
