"""What is rendered from a results document: text tables, Markdown, JUnit XML.

Everything here reads a :class:`~afvnn_cli.evaluation.document.Document`, so
``afvnn report`` renders saved results exactly as ``afvnn batch`` did. With
several models the tables put each model's columns side by side, as the paper's
Tables 2 and 3, and the JUnit cases are named after their model.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from afvnn_cli.atomic import atomic_write
from afvnn_cli.errors import OutputError
from afvnn_cli.evaluation.document import Document, ModelResult, Status, VideoRecord, write_json

#: GitHub refuses a step summary of 1 MiB or more; stay a little below.
STEP_SUMMARY_LIMIT = 1024 * 1024 - 1024


# --- text helpers --------------------------------------------------------------------------

def format_regions(regions: Iterable[Sequence[int]],
                   label: Callable[[int], str] = str) -> str:
    """``12-25, 27-52`` (single frames as ``31``); ``none`` for no region.

    ``label`` writes a frame (its index by default).

    >>> format_regions([(12, 25), (31, 31)])
    '12-25, 31'
    """
    parts = [label(a) if a == b else f"{label(a)}-{label(b)}" for a, b in regions]
    return ", ".join(parts) or "none"


def pct(x: float | None) -> str:
    """A ratio as a whole percentage; ``-`` for none.

    >>> pct(0.833)
    '83 %'
    """
    return "-" if x is None else f"{100 * x:.0f} %"


def _ratio(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def format_latency(result: ModelResult) -> str:
    """Per true region: frames (and seconds) from the first alarm to the contact."""
    parts = []
    for r in (result.metrics or {}).get("regions", []):
        if r["latency_frames"] is None:
            parts.append("-")
        elif r["latency_s"] is None:
            parts.append(f"{r['latency_frames']} f")
        else:
            parts.append(f"{r['latency_frames']} f ({r['latency_s']:.2f} s)")
    return ", ".join(parts) or "-"


def format_success(video: VideoRecord, result: ModelResult) -> str:
    if video.status.failed:
        return f"{video.status.value}: {video.error}"
    if video.status is Status.UNLABELLED or result.metrics is None:
        return "unlabelled"
    return pct(result.metrics["success"])


def false_alarm_count(result: ModelResult) -> str:
    return "-" if not result.metrics else str(len(result.metrics["false_alarms"]))


def _model_cells(video: VideoRecord, result: ModelResult) -> list[str]:
    detected = "-" if video.status is Status.MISSING else format_regions(result.detected)
    return [detected, format_success(video, result), format_latency(result),
            false_alarm_count(result)]


def labelled(doc: Document) -> bool:
    """Whether any video of ``doc`` has labels (a batch without ``--labels`` has none)."""
    return any(v.truth is not None for v in doc.videos)


def format_times(regions: Iterable[Sequence[int]], fps: float | None) -> str:
    """:func:`format_regions` in seconds: the ``time_s`` of the CSV's first and last frames.

    ``-`` where the video has no frame rate (an image sequence).

    >>> format_times([(68, 72), (90, 90)], 30.0)
    '2.27-2.40, 3.00'
    """
    if not fps:
        return "-"
    return format_regions(regions, lambda frame: f"{frame / fps:.2f}")


def _found_cells(video: VideoRecord, result: ModelResult) -> list[str]:
    """A model's cells where nothing is scored: its regions in frames and in seconds."""
    if video.status.failed:
        return [f"{video.status.value}: {video.error}", "-"]
    return [format_regions(result.detected), format_times(result.detected, video.fps)]


def table_rows(doc: Document) -> list[list[str]]:
    """The Table-2-style rows shared by the Markdown report and the terminal table.

    The shared columns (video, frames, true regions) come first, then each
    model's (regions, success, latency, false alarms), model after model. Where
    no video is labelled, each model's regions in frames and in seconds instead.
    """
    rows = []
    scored = labelled(doc)
    for v in doc.videos:
        frames = str(v.frames) if v.status is not Status.MISSING else "-"
        if not scored:
            rows.append([v.name, frames,
                         *(c for m in doc.models for c in _found_cells(v, v.models[m]))])
            continue
        truth = "unlabelled" if v.truth is None else format_regions(v.truth)
        rows.append([v.name, frames, truth,
                     *(c for m in doc.models for c in _model_cells(v, v.models[m]))])
    return rows


HEADERS = ("video", "frames", "true regions", "detected regions", "success", "latency",
           "false alarms")
#: The columns where no video is labelled: what each model found, nothing scored.
FOUND_HEADERS = ("video", "frames", "detected regions", "seconds")
#: Columns right-aligned in the tables (counts and percentages).
RIGHT_ALIGNED = ("frames", "success", "false alarms")


def headers(doc: Document) -> list[str]:
    """Column titles of :func:`table_rows`: ``AFVNN regions, AFVNN success, ...`` per model."""
    shared, own = (HEADERS[:3], HEADERS[3:]) if labelled(doc) else (FOUND_HEADERS[:2],
                                                                     FOUND_HEADERS[2:])
    if len(doc.models) == 1:
        return [*shared, *own]
    per_model = ("regions", *own[1:])
    return [*shared, *(f"{m.upper()} {h}" for m in doc.models for h in per_model)]


def right_aligned(header: str) -> bool:
    return header.endswith(RIGHT_ALIGNED)


def totals_lines(doc: Document) -> list[str]:
    """The totals as list items; with several models a block per model, headed by its name."""
    lines_of = _totals_lines if labelled(doc) else _found_lines
    if len(doc.models) == 1:
        return lines_of(doc, doc.models[0])
    lines = []
    for m in doc.models:
        lines += [f"{m.upper()}:", *lines_of(doc, m)]
    return lines


def _found_lines(doc: Document, model: str) -> list[str]:
    """The totals where no video is labelled: how many videos alarmed, nothing scored."""
    ran = [v for v in doc.videos if not v.status.failed]
    alarmed = [v for v in ran if v.models[model].detected]
    regions = sum(len(v.models[model].detected) for v in ran)
    return [f"- videos: {len(ran)} run, {len(alarmed)} with an alarm "
            f"({_count(regions, 'region')}), {_count(doc.errors, 'error')}; no labels, "
            "so nothing is scored"]


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _totals_lines(doc: Document, model: str) -> list[str]:
    t = doc.totals[model]
    latency = t["median_latency_frames"]
    return [
        f"- videos: {t['videos']} scored ({t['negatives']} negative), {doc.errors} errors, "
        f"{doc.unlabelled} unlabelled",
        f"- true regions: {t['regions']}: {t['found']} found, {t['partial']} partly found, "
        f"{t['missed']} missed; success {pct(t['success'])} (summed over regions)",
        f"- frames: TP {t['tp']}, FP {t['fp']}, FN {t['fn']}; precision {_ratio(t['precision'])}, "
        f"recall {_ratio(t['recall'])}, F1 {_ratio(t['f1'])}",
        f"- false alarms: {t['false_alarms']} regions outside every true region; "
        f"negatives with an alarm: {t['negatives_alarmed']} of {t['negatives']}",
        f"- median latency: {'-' if latency is None else f'{latency:g} frames'} before contact",
    ]


# --- Markdown ------------------------------------------------------------------------------

def _cell(text: str) -> str:
    return text.replace("\\", "\\\\").replace("|", "\\|").replace("\n", " ")


def render_markdown(doc: Document, max_bytes: int | None = None) -> str:
    """A Markdown report: the per-video table and the totals.

    With ``max_bytes`` video rows are dropped from the end (and a note says how
    many) until the UTF-8 text fits; the header and totals are always kept.
    """
    cols = headers(doc)
    scoring = f"tolerance {doc.tolerance} frames" if labelled(doc) else "no labels: regions found"
    head = [
        f"## afvnn batch: {_cell(doc.folder)}",
        "",
        f"afvnn {doc.version}, model {','.join(doc.models)}, {scoring}",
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


def write_markdown(doc: Document, path: str | os.PathLike[str]) -> None:
    with atomic_write(path, "w", encoding="utf-8") as f:
        f.write(render_markdown(doc))


def append_step_summary(doc: Document, path: str | os.PathLike[str],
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


def _cases(video: VideoRecord, result: ModelResult) -> list[tuple[str, str, str | None]]:
    """(name, kind, message) per test case; kind is pass, failure, error or skipped."""
    name = video.name
    detected = format_regions(result.detected)
    if video.status is Status.UNLABELLED:
        return [(f"{name} unlabelled", "skipped", "no labels for this video")]
    truth = video.truth or []
    names = ([f"{name} region {i} ({format_regions([r])})" for i, r in enumerate(truth, 1)]
             or [f"{name} negative" if video.truth is not None else f"{name} unlabelled"])
    if video.status.failed or result.metrics is None:
        return [(n, "error", f"{video.status.value}: {video.error}") for n in names]
    metrics = result.metrics
    if not truth:
        if metrics["alarmed"]:
            return [(names[0], "failure", f"false alarm on a negative video: detected {detected}")]
        return [(names[0], "pass", None)]
    cases: list[tuple[str, str, str | None]] = []
    for n, r in zip(names, metrics["regions"], strict=True):
        if r["outcome"] == "found":
            cases.append((n, "pass", None))
        else:
            cases.append((n, "failure", f"{r['outcome']} (coverage {100 * r['coverage']:.0f} %, "
                                        f"score {100 * r['score']:.0f} %): detected {detected}"))
    return cases


def _model_cases(doc: Document, video: VideoRecord) -> list[tuple[str, str, str, str | None]]:
    """(classname, name, kind, message) of one video's cases, for every model of ``doc``.

    With several models each case is named after its model (``lgmd: clip.mp4 region 1``,
    class ``afvnn.lgmd.clip.mp4``), so a CI report lists the models apart.
    """
    out = []
    for m in doc.models:
        prefix, cls = (f"{m}: ", f"afvnn.{m}.") if len(doc.models) > 1 else ("", "afvnn.")
        out += [(cls + video.name, prefix + n, kind, message)
                for n, kind, message in _cases(video, video.models[m])]
    return out


def render_junit(doc: Document) -> str:
    """JUnit XML: one test case per true region and per negative video (per model).

    Missing or undecodable videos are ``<error>``, missed or partly found regions
    and alarms on negatives ``<failure>``, unlabelled videos ``<skipped>``.
    """
    counts = {"tests": 0, "failure": 0, "error": 0, "skipped": 0}
    total_time = 0.0
    suite = ET.Element("testsuite", name="afvnn batch")
    for video in doc.videos:
        cases = _model_cases(doc, video)
        share = float(video.seconds or 0.0) / len(cases)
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
    if doc.created:
        suite.set("timestamp", str(doc.created))
    root = ET.Element("testsuites", {"name": "afvnn", **attrs})
    root.append(suite)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def write_junit(doc: Document, path: str | os.PathLike[str]) -> None:
    with atomic_write(path, "w", encoding="utf-8") as f:
        f.write(render_junit(doc))


def write_reports(doc: Document, markdown: str | None = None, junit: str | None = None,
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
