"""``afvnn batch``: every video of a folder, against labels if given; reports, a regression gate."""

from __future__ import annotations

import json
import os
import shlex
import stat
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import closing, contextmanager, suppress
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import click
import cv2
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from afvnn_cli.atomic import check_writable
from afvnn_cli.batch import (
    VIDEO_EXTENSIONS,
    Entry,
    VideoResult,
    VideoTask,
    failed,
    find_videos,
    match_labels,
    video_row,
)
from afvnn_cli.cli.common import (
    STDOUT,
    cache_folder,
    err_console,
    out_console,
    progress_enabled,
)
from afvnn_cli.cli.model_options import model_options, parameter_files
from afvnn_cli.errors import (
    EXIT_INTERRUPTED,
    EXIT_PROCESSING,
    LabelsError,
    VideoError,
)
from afvnn_cli.evaluation.document import Document, Status, build_document, read_json, write_json
from afvnn_cli.evaluation.metrics import VideoScore, clip_warnings
from afvnn_cli.evaluation.regressions import regressions
from afvnn_cli.evaluation.render import (
    headers,
    labelled,
    right_aligned,
    table_rows,
    totals_lines,
    write_reports,
)
from afvnn_cli.executors import EXECUTORS, finish_after_interrupt, import_distributed, run_tasks
from afvnn_cli.labels import read_labels
from afvnn_cli.models import build_models
from afvnn_cli.outputs import check_clashes, output_dir, output_stems
from afvnn_cli.resume import reusable, run_settings
from afvnn_cli.version import __version__


def print_results(doc: Document, console: Console) -> None:
    """The per-video table and the totals, on the terminal or into a log.

    With several models on a terminal only their regions and success are
    columns (the paper's layout, to fit); into a pipe or a CI log, where
    nothing is cropped, every column is kept, as in the Markdown report.
    """
    cols = headers(doc)
    keep = [i for i, h in enumerate(cols)
            if len(doc.models) == 1 or not console.is_terminal or not h.endswith(_TERMINAL_DROPS)]
    table = Table(title="afvnn batch results")
    for i in keep:
        table.add_column(cols[i], justify="right" if right_aligned(cols[i]) else "left",
                         overflow="fold", min_width=12 if cols[i] == "video" else None)
    # Dim marks a video left out of the scores, which says nothing where none is scored.
    style = {Status.OK: None, Status.UNLABELLED: "dim" if labelled(doc) else None,
             Status.ERROR: "red", Status.MISSING: "red"}
    for video, row in zip(doc.videos, table_rows(doc), strict=True):
        table.add_row(*(row[i] for i in keep), style=style[video.status])
    console.print(table)
    for line in totals_lines(doc):
        console.print(line, markup=False)


_TERMINAL_DROPS = (" latency", " false alarms")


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
        elif isinstance(value, list):  # --model, parsed into names
            argv += [p.opts[-1], ",".join(value)]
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
                                   Callable[[list[VideoResult]], None]]]:
    """Two bars, videos and frames; yields (per-frame callback, per-video callback)."""
    if not enabled:
        yield None, lambda results: None
        return
    done: dict[str, int] = {}
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=err_console, transient=True) as bar:
        videos = bar.add_task("videos", total=len(entries))
        frames = bar.add_task("frames", total=_frame_total(entries))

        def on_frames(name: str, count: int) -> None:
            done[name] = count
            bar.update(frames, completed=sum(done.values()))

        def on_video(results: list[VideoResult]) -> None:
            on_frames(results[0].name, results[0].frames)
            bar.advance(videos)

        yield on_frames, on_video


def _entries(folder: str, labels_path: str | None) -> list[Entry]:
    labels = read_labels(labels_path) if labels_path else {}
    videos = find_videos(folder)
    if not videos:
        raise VideoError(f"no videos ({', '.join(sorted(VIDEO_EXTENSIONS))}) under {folder}")
    entries = match_labels(folder, videos, labels)
    if labels and all(e.path is None or e.truth is None for e in entries):
        raise LabelsError(f"none of the {len(labels)} videos in {labels_path} is under {folder}")
    return entries


def _document(entries: list[Entry], results: dict[str, list[VideoResult]],
              tasks: dict[str, VideoTask], final: bool, meta: dict[str, Any]) -> Document:
    """The results document of the videos done so far (``final``: of every video).

    ``meta`` holds the document's run fields, among them ``models`` and ``tolerance``.

    In the final document a video that never ran is an error row ``not run:
    interrupted``; before that it is left out, so the file lists what completed.
    """
    names, records = meta["models"], []
    scores: dict[str, list[VideoScore]] = {m: [] for m in names}
    for e in entries:
        result = results.get(e.name)
        if e.path is not None and result is None:
            if not final:
                continue
            result = failed(tasks[e.name], "not run: interrupted")
        record, score = video_row(e, result, names, meta["tolerance"])
        records.append(record)
        for m, s in score.items():
            scores[m].append(s)
    return build_document(records, scores, **meta)


@click.command()
@click.argument("folder", type=click.Path())
@click.option("--labels", "labels_path", type=click.Path(),
              help="Labels CSV (video,start_frame,end_frame; other columns ignored). Without "
                   "it every video is run and none is scored: the reports list the regions "
                   "found, in frames and seconds.")
@click.option("--out", "out_dir", type=click.Path(file_okay=False),
              help="Directory for per-video outputs (--csv/--mcap/--plot), named after the "
                   "video's path under FOLDER; created if its parent exists.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Cores to use: worker processes, one video and one core each (default: the "
                   "number of CPUs; 1 runs in this process on one core); with "
                   "--executor dask and no --scheduler, the workers of the local Dask cluster.")
@model_options
@click.option("--csv", "csv_out", is_flag=True, help="Per-frame CSV of every video into --out.")
@click.option("--mcap", "mcap_out", is_flag=True, help="An MCAP of every video into --out.")
@click.option("--plot", "plot_out", is_flag=True,
              help="A PNG plot of every video (true regions shaded; with several models one "
                   "panel each) into --out.")
@click.option("--video", "video_out", is_flag=True,
              help="The annotated video of every video into --out (<stem>.webm, VP8: plays "
                   "in browsers); see 'afvnn detect --help'.")
@click.option("--junit", "junit_path", type=click.Path(dir_okay=False),
              help="JUnit XML: one test case per true region and per negative video.")
@click.option("--markdown", "markdown_path", type=click.Path(dir_okay=False),
              help="Markdown report (also appended to $GITHUB_STEP_SUMMARY when set).")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, allow_dash=True),
              help="Everything machine-readable, rewritten after every video; input of "
                   "'afvnn report', --baseline and --resume.")
@click.option("--resume", is_flag=True,
              help="Continue the run whose --json results are at the given path: videos it "
                   "finished with the same models, parameters and file (size, mtime) are "
                   "not run again.")
@click.option("--baseline", "baseline_path", type=click.Path(dir_okay=False),
              help="Earlier --json results: exit 1 if any success drops or a false alarm is new.")
@click.option("--cache", "cache_dir", type=click.Path(file_okay=False),
              help="Frame-cache folder (created if missing): each video's decoded gray frames "
                   "at the retina size are kept there, so a re-run over the same videos does "
                   "not decode them again; an edited video (size, mtime) is decoded afresh. "
                   "Bags, and --video (the input's colour), read the inputs themselves.")
@click.option("--tolerance", type=click.IntRange(min=0), default=0, show_default=True,
              help="Frames an alarm may start or end outside a true region.")
@click.option("--executor", type=click.Choice(EXECUTORS), default="local", show_default=True,
              help="local: a process pool on this machine; dask: a Dask cluster (needs "
                   "pip install 'afvnn[dask]'; workers read the videos by path).")
@click.option("--scheduler", metavar="ADDRESS",
              help="With --executor dask: an existing scheduler, e.g. tcp://host:8786 "
                   "(default: start a local cluster of --jobs workers).")
@click.option("--dashboard", is_flag=True, help="With --executor dask: serve the Dask dashboard.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no results table.")
@click.pass_context
def batch(ctx: click.Context, folder: str, labels_path: str | None, out_dir: str | None,
          jobs: int | None, model_names: list[str], tables: dict[str, Any], csv_out: bool,
          mcap_out: bool, plot_out: bool, video_out: bool, junit_path: str | None,
          markdown_path: str | None,
          json_path: str | None, resume: bool, baseline_path: str | None,
          cache_dir: str | None, tolerance: int, executor: str, scheduler: str | None,
          dashboard: bool, quiet: bool) -> None:
    """Run detection over every video under FOLDER and score it against --labels.

    Videos are found by extension, recursively, and matched to the labels by file
    name (or by path under FOLDER). Unlabelled videos are run but not scored
    (without --labels, every video: the reports then list the regions found);
    labelled videos that are missing, and videos that cannot be decoded, become
    error rows. With --model afvnn,lgmd both models run over one decode of each
    video and the reports put them side by side. Exit 0 when all went well, 1
    when a video failed or (with --baseline) a result regressed, 2 for usage,
    configuration or I/O errors, 130 when interrupted (--resume continues).
    """
    started, started_ns = time.perf_counter(), time.time_ns()
    build_models(model_names, tables)  # a table the model refuses fails here, not per video
    if executor != "dask" and (scheduler or dashboard):
        raise click.UsageError("--scheduler and --dashboard need --executor dask")
    if executor == "dask":
        import_distributed()
    if resume and not json_path:
        raise click.UsageError("--resume needs --json PATH: the results file of the run "
                               "to continue")
    if baseline_path and not labels_path:
        raise click.UsageError("--baseline needs --labels: a regression is a score that "
                               "drops, and nothing is scored without labels")
    if resume and json_path == STDOUT:
        raise click.UsageError("--resume needs --json PATH, a file to read back, not '-'")
    # --json - prints the document on stdout at the end; the table then goes to stderr.
    json_stdout = json_path == STDOUT
    if json_stdout:
        json_path = None
    baseline = read_json(baseline_path) if baseline_path else None
    for path in (junit_path, markdown_path, json_path):
        if path:
            check_writable(path)
    outputs = tuple(k for k, on in (("csv", csv_out), ("mcap", mcap_out), ("plot", plot_out),
                                    ("video", video_out))
                    if on)
    if outputs and not out_dir:
        raise click.UsageError("--csv, --mcap, --plot and --video need --out DIR")
    with output_dir(out_dir) as out:
        cache = str(cache_folder(cache_dir)) if cache_dir else None
        entries = _entries(folder, labels_path)
        runnable = [e for e in entries if e.path is not None]
        stems = output_stems([e.name for e in runnable], out) if out and outputs else {}
        tasks = {e.name: VideoTask(e.name, str(e.path), tables, stems.get(e.name), outputs,
                                   tuple(model_names), e.truth, cache) for e in runnable}
        _check_clashes(ctx, runnable, tasks.values())
        settings = run_settings(model_names, tables)
        results: dict[str, list[VideoResult]] = {}
        if resume and json_path and Path(json_path).exists():
            results = reusable(read_json(json_path), list(tasks.values()), settings)
        meta = dict(version=__version__, command=command_line(ctx), folder=str(folder),
                    labels=labels_path or "", **settings, tolerance=tolerance,
                    executor=executor, jobs=jobs or os.cpu_count())

        def document(final: bool, interrupted: bool = False) -> Document:
            return _document(entries, results, tasks, final, {
                **meta, "interrupted": interrupted, "complete": final and not interrupted,
                "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                "seconds": round(time.perf_counter() - started, 3)})

        todo = [t for name, t in tasks.items() if name not in results]
        interrupted = False
        show = progress_enabled(quiet)
        frame_progress: list[Callable[[str, int], None] | None] = [None]

        def on_frames(name: str, count: int) -> None:
            if frame_progress[0] is not None:
                frame_progress[0](name, count)

        # Local workers start here, before the progress display starts its thread.
        finished = run_tasks(todo, jobs or os.cpu_count() or 1, on_frames if show else None,
                             executor, scheduler, dashboard, _announce)
        with closing(finished), batch_progress(show, runnable) as (frame_progress[0], on_video):
            by_name = {e.name: e for e in entries}
            for done in results.values():
                warn_clipped(labels_path or "", by_name[done[0].name].truth, done[0])
                on_video(done)

            def record(result: list[VideoResult]) -> None:
                results[result[0].name] = result
                warn_clipped(labels_path or "", by_name[result[0].name].truth, result[0])
                on_video(result)
                if json_path:  # what completed so far, for --resume after a crash
                    write_json(document(final=False), json_path)

            try:
                for result in finished:
                    record(result)
            except KeyboardInterrupt:
                interrupted = True
                finish_after_interrupt(finished, record)
        if interrupted:
            remove_unreported(tasks.values(), results, started_ns)
        doc = document(final=True, interrupted=interrupted)
        for warning in write_reports(doc, markdown_path, junit_path, json_path):
            click.echo(f"afvnn: warning: {warning}", err=True)
        if json_stdout:
            click.echo(json.dumps(doc.to_json(), indent=2, allow_nan=False))
        if not quiet:
            print_results(doc, out_console(json_stdout))
        _exit(doc, baseline, interrupted)


def _check_clashes(ctx: click.Context, runnable: list[Entry],
                   tasks: Iterable[VideoTask]) -> None:
    """No report or per-video output may replace an input or another output."""
    p = ctx.params
    per_video = [f for t in tasks for files in t.plan().by_option().values() for f in files]
    json_file = None if p["json_path"] == STDOUT else p["json_path"]
    outputs = {"--json": [json_file], "--markdown": [p["markdown_path"]],
               "--junit": [p["junit_path"]], "--out": per_video}
    inputs = {"FOLDER": [e.path for e in runnable if e.path is not None],
              "--labels": [p["labels_path"]], "--baseline": [p["baseline_path"]],
              **parameter_files(ctx)}  # not --json: --resume reads and rewrites it by design
    check_clashes({k: [f for f in v if f] for k, v in outputs.items()},
                  {k: [f for f in v if f] for k, v in inputs.items()})


def remove_unreported(tasks: Iterable[VideoTask], results: Mapping[str, list[VideoResult]],
                      since_ns: int) -> None:
    """Delete the outputs this run wrote for videos the reports do not hold as done.

    After an interruption a video cut short (``--jobs 1``), or killed by a second
    Ctrl-C, may have written some of its files; the reports say it did not run,
    so its files must not look finished. Only regular files written since the run
    started (``since_ns``) are removed: an earlier run's outputs stay.
    """
    for task in tasks:
        done = results.get(task.name)
        if done is not None and all(r.done and not r.interrupted for r in done):
            continue
        for path in task.plan().written():
            with suppress(OSError):
                st = path.lstat()
                if stat.S_ISREG(st.st_mode) and st.st_mtime_ns >= since_ns:
                    path.unlink()


def warn_clipped(labels_path: str, truth: list[tuple[int, int]] | None,
                 result: VideoResult) -> None:
    """One warning per labelled region that runs past the end of the video that ran."""
    if truth is not None and not result.error and result.frames > 0:
        for line in clip_warnings(labels_path, result.name, truth, result.frames):
            click.echo(f"afvnn: warning: {line}", err=True)


def _announce(message: str) -> None:
    click.echo(f"afvnn: {message}", err=True)


def _exit(doc: Document, baseline: Document | None, interrupted: bool) -> None:
    if interrupted:
        click.echo("afvnn: error: interrupted; the reports hold the videos finished", err=True)
        sys.exit(EXIT_INTERRUPTED)
    failed = doc.errors
    worse = regressions(doc, baseline) if baseline is not None else []
    for line in worse:
        click.echo(f"afvnn: regression: {line}", err=True)
    if baseline is not None and not worse:
        click.echo("afvnn: no regression against the baseline", err=True)
    if failed:
        click.echo(f"afvnn: error: {failed} video(s) missing or not decodable", err=True)
    if worse or failed:
        sys.exit(EXIT_PROCESSING)
