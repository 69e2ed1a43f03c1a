"""``afvnn detect``: one video to per-frame signals and collision regions."""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path
from typing import Any

import click
from rich.console import Console
from rich.table import Table

from afvnn_cli.atomic import atomic_write, check_writable
from afvnn_cli.cli.common import STDOUT, frame_progress, out_console, progress_enabled
from afvnn_cli.cli.model_options import model_options, parameter_files
from afvnn_cli.errors import EXIT_INTERRUPTED, VideoTruncatedError
from afvnn_cli.evaluation.document import score_to_dict
from afvnn_cli.evaluation.metrics import clip_warnings, score_video
from afvnn_cli.labels import read_labels
from afvnn_cli.layers import layer_images
from afvnn_cli.models import build_models
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.outputs import Named, Outputs, check_clashes, file_stem, named_paths, output_dir
from afvnn_cli.pipeline import RunResult, run_models
from afvnn_cli.version import __version__
from afvnn_cli.video import describe_source
from afvnn_cli.writers.plot import Region, TitleNote


def _seconds(result: RunResult, frame: int) -> str:
    fps = result.info.fps
    return f"{frame / fps:.2f} s" if fps else "-"


def _rate(result: RunResult) -> float | None:
    return result.frames / result.seconds if result.seconds > 0 else None


def print_summary(result: RunResult, console: Console) -> None:
    """Frames, processing speed and collision regions, as a rich table."""
    rate = _rate(result) or float("inf")
    fps = f"{result.info.fps:g}" if result.info.fps else "unknown"
    console.print(
        f"[bold]{result.info.source}[/]: {result.frames} frames (video {fps} fps), "
        f"processed at {rate:,.0f} frames/s"
    )
    pool = result.retina_pool()
    if pool is not None and pool["pixels"] > 1:
        # A slow video runs a coarser retina (retina_pool_below_fps): say so, since it
        # changes what the model resolves.
        console.print(f"retina pooled {pool['pixels']}x{pool['pixels']} pixels per "
                      f"photoreceptor from frame {pool['from_frame']} (slow video: "
                      "retina_pool_below_fps)")
    if result.partial:
        why = "interrupted" if result.interrupted else "video damaged"
        console.print(f"[yellow]partial result ({why}): outputs hold the frames processed[/]")
    if not result.regions:
        console.print("no collision regions")
        return
    table = Table(title="collision regions")
    for col in ("#", "frames", "seconds", "length"):
        table.add_column(col, justify="right")
    for i, (a, b) in enumerate(result.regions, 1):
        table.add_row(str(i), f"{a}-{b}", f"{_seconds(result, a)} - {_seconds(result, b)}",
                      str(b - a + 1))
    console.print(table)


def _time(result: RunResult, frame: int) -> float | None:
    fps = result.info.fps
    return round(frame / fps, 6) if fps else None


def json_summary(results: list[RunResult], truth: list[Region] | None,
                 outputs: list[Any]) -> dict[str, Any]:
    """``detect --json``: what the human summary says, for a program to read.

    ``frames_per_s`` times the pass over the frames (decoding, models, per-frame
    writes), as the human summary does; ``metrics`` is there with ``--labels``
    (the batch report's per-video figures); ``retina_pool`` where the retina may pool
    (:meth:`RunResult.retina_pool`).
    """
    first = results[0]
    models = {}
    for r in results:
        mine: dict[str, Any] = {
            "regions": [{"start": a, "end": b, "start_s": _time(r, a), "end_s": _time(r, b)}
                        for a, b in r.regions],
            "alarmed_frames": sum(b - a + 1 for a, b in r.regions),
        }
        pool = r.retina_pool()
        if pool is not None:
            mine["retina_pool"] = pool
        if truth is not None:
            mine["metrics"] = score_to_dict(score_video(truth, r.regions, r.frames, r.info.fps))
        models[r.info.model] = mine
    rate = _rate(first)
    return {
        "format": "afvnn-detect",
        "version": __version__,
        "source": first.info.source,
        "frames": first.frames,
        "fps": first.info.fps,
        "width": first.info.width,
        "height": first.info.height,
        "seconds": round(first.seconds, 6),
        "frames_per_s": None if rate is None else round(rate, 1),
        "partial": first.partial,
        "interrupted": first.interrupted,
        "error": first.error,
        "truth": None if truth is None else [list(t) for t in truth],
        "models": models,
        "outputs": [str(p) for p in outputs],
    }


def true_regions(labels_file: str, source: str) -> list[Region] | None:
    """The labelled regions of ``source`` (by file name); None, with a warning, if unlisted."""
    labels = read_labels(labels_file)
    name = describe_source(source)
    if name not in labels:
        click.echo(f"afvnn: warning: {name} is not in {labels_file}; plotting without "
                   "true regions", err=True)
        return None
    return labels[name]


def _ratio(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def score_note(truth: list[Region]) -> TitleNote:
    """The plot title's success figures, computed when the detection is known."""

    def note(detected: list[Region], frames: int, fps: float | None) -> str:
        s = score_video(truth, detected, frames, fps)
        alarms = f"false alarms {len(s.false_alarms)}"
        if s.success is None:
            return f"negative video: {alarms}"
        latency = "/".join(str(r.latency_frames) for r in s.regions if r.latency_frames is not None)
        return (f"success {s.success:.0%}, precision {_ratio(s.precision)}, recall "
                f"{_ratio(s.recall)}, F1 {_ratio(s.f1)}, latency {latency or '-'} frames, {alarms}")

    return note


@click.command()
@click.argument("source")
@model_options
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False),
              help="Write the per-frame signals to this CSV. With several models the CSV "
                   "and MCAP are per model (run.csv -> run.afvnn.csv, run.lgmd.csv); the "
                   "plot is one PNG with a panel per model.")
@click.option("--mcap", "mcap_path", type=click.Path(dir_okay=False),
              help="Write an MCAP (Foxglove, mcap CLI): /afvnn/signals per frame with the "
                   "debug columns, /afvnn/alarm on state changes, run metadata.")
@click.option("--mcap-frames", is_flag=True,
              help="Also log the model-size input frames (foxglove.RawImage) on /afvnn/frame.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False),
              help="Write a PNG plot: membrane potential, threshold, spikes, regions, direction.")
@click.option("--mcap-layers", is_flag=True,
              help="Also log AFVNN's layers as foxglove.RawImage on /afvnn/layer/retina "
                   "(128x128), lamina (96x96), medulla (32x32) and direction (the 25 blocks' "
                   "arrows), with the fixed 8-bit mappings of afvnn_cli/layers.py.")
@click.option("--video", "video_path", type=click.Path(dir_okay=False),
              help="Write the input video, in its own colour, size and fps, annotated: a "
                   "red border while alarmed, a strip "
                   "chart of potential and threshold with spike ticks, the direction arrow "
                   "and winning block, frame and time, the true region with --labels; one "
                   "video for several models. By suffix: .webm (VP8, plays in browsers), "
                   ".mp4 (H.264 where OpenCV has it, else mp4v: not for browsers), .avi (MJPG).")
@click.option("-o", "--out", "out_dir", type=click.Path(file_okay=False),
              help="Write <stem>.csv, <stem>.mcap and <stem>.png named after the video into "
                   "DIR (created if its parent exists); --csv/--mcap/--plot override one each.")
@click.option("--labels", "labels_file", type=click.Path(dir_okay=False),
              help="Labels CSV (video,start_frame,end_frame): shade the video's true regions "
                   "in the plot and put success figures in its title.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, allow_dash=True),
              help="Write a machine-readable summary (regions per model, metrics with "
                   "--labels, timing) to this JSON file; '-' prints it on stdout (the human "
                   "summary then goes to stderr).")
@click.option("--topic", help="With a ROS 2 bag (SOURCE.mcap): the image topic to read "
                             "(sensor_msgs Image mono8/rgb8/bgr8 or CompressedImage JPEG/PNG); "
                             "default: the bag's only image topic. Needs 'afvnn[ros]'.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no summary.")
def detect(source: str, model_names: list[str], tables: dict[str, Any], csv_path: str | None,
           mcap_path: str | None, mcap_frames: bool, mcap_layers: bool,
           plot_path: str | None, video_path: str | None, out_dir: str | None,
           labels_file: str | None,
           json_path: str | None, topic: str | None, quiet: bool) -> None:
    """Run AFVNN + AVCDM over SOURCE: a video file, a camera index (0) or a stream URL.

    Prints the collision regions (maximal runs of alarmed frames). The CSV has
    frame,time_s,membrane_potential,threshold,spike,direction_h,direction_v,
    direction_ok,spike_ok,alarm; the last four are I_D, I_P and C of Eq. 15-17.
    With --model lgmd (the Yue & Rind 2006 baseline, docs/lgmd.md) it has
    frame,time_s,membrane_potential,threshold,spike,ffi,alarm.
    """
    if mcap_frames and not (mcap_path or out_dir):
        raise click.UsageError("--mcap-frames needs --mcap or --out")
    if mcap_layers and not (mcap_path or out_dir):
        raise click.UsageError("--mcap-layers needs --mcap or --out")
    if labels_file and not (plot_path or out_dir or json_path or video_path):
        raise click.UsageError("--labels is used by the plot, the video and the JSON "
                               "summary; give --plot, --video, --out or --json")
    if csv_path == STDOUT and len(model_names) > 1:
        raise click.UsageError("--csv - writes one model's CSV; with several models give "
                               "--csv FILE (one file per model)")
    if csv_path == STDOUT and json_path == STDOUT:
        raise click.UsageError("--csv - and --json - would share stdout; send one to a file")
    if json_path and json_path != STDOUT:
        check_writable(json_path)
    truth = true_regions(labels_file, source) if labels_file else None
    models = build_models(model_names, tables)
    with output_dir(out_dir) as out:
        paths = named_paths(file_stem(describe_source(source)), out,
                            {"csv": csv_path, "mcap": mcap_path, "plot": plot_path,
                             # --out never adds a video on its own: only when asked.
                             **({"video": video_path} if video_path else {})})
        outputs = Outputs(paths, tuple(model_names), truth,
                          score_note(truth) if truth is not None else None, mcap_frames,
                          {m.name: functools.partial(layer_images, m) for m in models
                           if isinstance(m, AFVNNModel)} if mcap_layers else None)
        given = {k for k, p in (("csv", csv_path), ("mcap", mcap_path), ("plot", plot_path),
                                ("video", video_path)) if p}
        inputs: Named = {"SOURCE": [source] if Path(source).exists() else [],
                         "--labels": [labels_file] if labels_file else [],
                         **parameter_files(click.get_current_context())}
        named: dict[str, list[str | Path]] = {
            k: [f for f in v if str(f) != STDOUT] for k, v in outputs.by_option(given).items()}
        if json_path and json_path != STDOUT:
            named["--json"] = [json_path]
        check_clashes(named, inputs)
        written = [p for p in outputs.written() if str(p) != STDOUT]
        # Every writer checks its path now, before a single frame is decoded.
        sinks = outputs.sinks()
        with frame_progress(progress_enabled(quiet), "detect") as progress:
            results = run_models(source, models, sinks, progress, topic=topic)
    human = out_console(STDOUT in (csv_path, json_path))
    if json_path:
        files = [*written, *([json_path] if json_path != STDOUT else [])]
        summary = json_summary(results, truth, files)
        text = json.dumps(summary, indent=2, allow_nan=False) + "\n"
        if json_path == STDOUT:
            click.echo(text, nl=False)
        else:
            with atomic_write(json_path, "w", encoding="utf-8") as f:
                f.write(text)
            written.append(Path(json_path))
    if not quiet:
        for result in results:
            if len(results) > 1:
                human.print(f"[bold]model {result.info.model}[/]")
            print_summary(result, human)
        if written:
            human.print("wrote " + ", ".join(str(p) for p in written))
    if results[0].dropped:
        # Even with --quiet: the outputs have gaps, and nothing else says so.
        r = results[0]
        click.echo(f"afvnn: warning: dropped {r.dropped} of {r.frames + r.dropped} frames of "
                   f"{r.info.source}: the models could not keep up, so the oldest waiting "
                   "frames were skipped (their frame numbers are missing from the outputs)",
                   err=True)
    result = results[0]
    if truth and result.frames > 0 and labels_file:
        for line in clip_warnings(labels_file, describe_source(source), truth, result.frames):
            click.echo(f"afvnn: warning: {line}", err=True)
    if result.interrupted:
        click.echo("afvnn: error: interrupted; outputs hold the frames processed", err=True)
        sys.exit(EXIT_INTERRUPTED)
    if result.error:
        raise VideoTruncatedError(result.error)  # exit 1: the outputs hold the frames before it
