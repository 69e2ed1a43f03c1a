"""``afvnn batch``: every video of a folder against labels, reports and a regression gate."""

from __future__ import annotations

import os
import shlex
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import click
import cv2
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from afvnn_cli.atomic import check_writable
from afvnn_cli.batch import (
    VIDEO_EXTENSIONS,
    Entry,
    VideoResult,
    VideoTask,
    find_videos,
    match_labels,
    output_stems,
    run_tasks,
    video_record,
)
from afvnn_cli.cli.common import (
    console,
    err_console,
    param_options,
    progress_enabled,
    resolve_params,
)
from afvnn_cli.errors import EXIT_INTERRUPTED, EXIT_PROCESSING, LabelsError, OutputError, VideoError
from afvnn_cli.evaluation.metrics import totals
from afvnn_cli.evaluation.reports import (
    HEADERS,
    read_json,
    regressions,
    results_document,
    table_rows,
    totals_lines,
    write_reports,
)
from afvnn_cli.labels import read_labels
from afvnn_cli.version import __version__

Doc = dict[str, Any]


def print_results(doc: Doc) -> None:
    """The per-video table and the totals, on the terminal."""
    table = Table(title="afvnn batch results")
    for h in HEADERS:
        right = h in ("frames", "success", "false alarms")
        table.add_column(h, justify="right" if right else "left",
                         overflow="fold", min_width=12 if h == "video" else None)
    style = {"ok": None, "unlabelled": "dim", "error": "red", "missing": "red"}
    for video, row in zip(doc["videos"], table_rows(doc), strict=True):
        table.add_row(*row, style=style[video["status"]])
    console.print(table)
    for line in totals_lines(doc):
        console.print(line, markup=False)


def command_line(ctx: click.Context) -> str:
    """The invocation rebuilt from the parsed options (stable, whatever the caller's argv)."""
    argv = ["afvnn", ctx.info_name or "batch"]
    for p in ctx.command.params:
        value = ctx.params.get(p.name or "")
        if isinstance(p, click.Argument):
            argv.append(str(value))
        elif value is None or value is False or value == ():
            continue
        elif isinstance(p, click.Option) and p.is_flag:
            argv.append(p.opts[-1])
        else:
            for v in value if isinstance(value, tuple) else (value,):
                argv += [p.opts[-1], str(v)]
    return shlex.join(argv)


def _frame_total(entries: list[Entry]) -> int | None:
    total = 0
    for e in entries:
        cap = cv2.VideoCapture(str(e.path))
        count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) if cap.isOpened() else 0
        cap.release()
        total += max(count, 0)
    return total or None


@contextmanager
def batch_progress(enabled: bool, entries: list[Entry]
                   ) -> Iterator[tuple[Callable[[str, int], None] | None,
                                   Callable[[VideoResult], None]]]:
    """Two bars, videos and frames; yields (per-frame callback, per-video callback)."""
    if not enabled:
        yield None, lambda result: None
        return
    done: dict[str, int] = {}
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=err_console, transient=True) as bar:
        videos = bar.add_task("videos", total=len(entries))
        frames = bar.add_task("frames", total=_frame_total(entries))

        def on_frames(name: str, count: int) -> None:
            done[name] = count
            bar.update(frames, completed=sum(done.values()))

        def on_video(result: VideoResult) -> None:
            on_frames(result.name, result.frames)
            bar.advance(videos)

        yield on_frames, on_video


def _prepare_out(out_dir: str | None, outputs: tuple[str, ...]) -> Path | None:
    if outputs and not out_dir:
        raise click.UsageError("--csv, --mcap and --plot need --out DIR")
    if not out_dir:
        return None
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create output directory {out}: {exc.strerror or exc}") from None
    check_writable(out / "probe")
    return out


def _entries(folder: str, labels_path: str) -> list[Entry]:
    labels = read_labels(labels_path)
    videos = find_videos(folder)
    if not videos:
        raise VideoError(f"no videos ({', '.join(sorted(VIDEO_EXTENSIONS))}) under {folder}")
    entries = match_labels(folder, videos, labels)
    if labels and all(e.path is None or e.truth is None for e in entries):
        raise LabelsError(f"none of the {len(labels)} videos in {labels_path} is under {folder}")
    return entries


@click.command()
@click.argument("folder", type=click.Path())
@click.option("--labels", "labels_path", required=True, type=click.Path(),
              help="Labels CSV (video,start_frame,end_frame; other columns ignored).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False),
              help="Directory for per-video outputs (--csv/--mcap/--plot), named after the "
                   "video's path under FOLDER; created if missing.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Worker processes (default: the number of CPUs).")
@param_options
@click.option("--csv", "csv_out", is_flag=True, help="Per-frame CSV of every video into --out.")
@click.option("--mcap", "mcap_out", is_flag=True, help="An MCAP of every video into --out.")
@click.option("--plot", "plot_out", is_flag=True,
              help="A PNG plot of every video (true regions shaded) into --out.")
@click.option("--junit", "junit_path", type=click.Path(dir_okay=False),
              help="JUnit XML: one test case per true region and per negative video.")
@click.option("--markdown", "markdown_path", type=click.Path(dir_okay=False),
              help="Markdown report (also appended to $GITHUB_STEP_SUMMARY when set).")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="Everything machine-readable; input of 'afvnn report' and --baseline.")
@click.option("--baseline", "baseline_path", type=click.Path(dir_okay=False),
              help="Earlier --json results: exit 1 if any success drops or a false alarm is new.")
@click.option("--tolerance", type=click.IntRange(min=0), default=0, show_default=True,
              help="Frames an alarm may start or end outside a true region.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no results table.")
@click.pass_context
def batch(ctx: click.Context, folder: str, labels_path: str, out_dir: str | None,
          jobs: int | None, params_file: str | None, assignments: tuple[str, ...], csv_out: bool,
          mcap_out: bool, plot_out: bool,
          junit_path: str | None, markdown_path: str | None, json_path: str | None,
          baseline_path: str | None, tolerance: int, quiet: bool) -> None:
    """Run detection over every video under FOLDER and score it against --labels.

    Videos are found by extension, recursively, and matched to the labels by file
    name (or by path under FOLDER). Unlabelled videos are run but not scored;
    labelled videos that are missing, and videos that cannot be decoded, become
    error rows. Exit 0 when all went well, 1 when a video failed or (with
    --baseline) a result regressed, 2 for usage, configuration or I/O errors.
    """
    started = time.perf_counter()
    params = resolve_params(params_file, assignments)
    baseline = read_json(baseline_path) if baseline_path else None
    for path in (junit_path, markdown_path, json_path):
        if path:
            check_writable(path)
    outputs = tuple(k for k, on in (("csv", csv_out), ("mcap", mcap_out), ("plot", plot_out))
                    if on)
    out = _prepare_out(out_dir, outputs)
    entries = _entries(folder, labels_path)
    runnable = [e for e in entries if e.path is not None]
    stems = output_stems([e.name for e in runnable], out) if out and outputs else {}
    tasks = [VideoTask(e.name, str(e.path), params, stems.get(e.name), outputs, truth=e.truth)
             for e in runnable]
    results: dict[str, VideoResult] = {}
    interrupted = False
    with batch_progress(progress_enabled(quiet), runnable) as (on_frames, on_video):
        try:
            for result in run_tasks(tasks, jobs or os.cpu_count() or 1, on_frames):
                results[result.name] = result
                on_video(result)
        except KeyboardInterrupt:
            interrupted = True
    records, scores = [], []
    for e in entries:
        result = results.get(e.name)
        if e.path is not None and result is None:
            result = VideoResult(e.name, str(e.path), error="not run: interrupted")
        record, score = video_record(e, result, tolerance)
        records.append(record)
        if score is not None:
            scores.append(score)
    doc = results_document(
        records, totals(scores), version=__version__, command=command_line(ctx),
        folder=str(folder), labels=str(labels_path), model="afvnn", params=params.to_dict(),
        tolerance=tolerance, jobs=jobs or os.cpu_count(), interrupted=interrupted,
        created=datetime.now(timezone.utc).isoformat(timespec="seconds"),
        seconds=round(time.perf_counter() - started, 3),
    )
    for warning in write_reports(doc, markdown_path, junit_path, json_path):
        click.echo(f"afvnn: warning: {warning}", err=True)
    if not quiet:
        print_results(doc)
    _exit(doc, baseline, interrupted)


def _exit(doc: Doc, baseline: Doc | None, interrupted: bool) -> None:
    if interrupted:
        click.echo("afvnn: error: interrupted; the reports hold the videos finished", err=True)
        sys.exit(EXIT_INTERRUPTED)
    failed = doc["totals"]["errors"]
    worse = regressions(doc, baseline) if baseline is not None else []
    for line in worse:
        click.echo(f"afvnn: regression: {line}", err=True)
    if baseline is not None and not worse:
        click.echo("afvnn: no regression against the baseline", err=True)
    if failed:
        click.echo(f"afvnn: error: {failed} video(s) missing or not decodable", err=True)
    if worse or failed:
        sys.exit(EXIT_PROCESSING)
