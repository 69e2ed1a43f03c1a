"""``afvnn detect``: one video to per-frame signals and collision regions."""

from __future__ import annotations

import sys

import click
from rich.table import Table

from afvnn_cli.cli.common import console, frame_progress, param_options, progress_enabled, resolve_params
from afvnn_cli.errors import EXIT_INTERRUPTED, AfvnnError
from afvnn_cli.pipeline import RunResult, run
from afvnn_cli.writers.csv_writer import CSVWriter


def _seconds(result: RunResult, frame: int) -> str:
    fps = result.info.fps
    return f"{frame / fps:.2f} s" if fps else "-"


def print_summary(result: RunResult) -> None:
    """Frames, processing speed and collision regions, as a rich table."""
    rate = result.frames / result.seconds if result.seconds > 0 else float("inf")
    fps = f"{result.info.fps:g}" if result.info.fps else "unknown"
    console.print(
        f"[bold]{result.info.source}[/]: {result.frames} frames (video {fps} fps), "
        f"processed at {rate:,.0f} frames/s"
    )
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


@click.command()
@click.argument("source")
@param_options
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False),
              help="Write the per-frame signals to this CSV.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no summary.")
def detect(source: str, params_file: str | None, assignments: tuple[str, ...],
           csv_path: str | None, quiet: bool) -> None:
    """Run AFVNN + AVCDM over SOURCE: a video file, a camera index (0) or a stream URL.

    Prints the collision regions (maximal runs of alarmed frames). The CSV has
    frame,time_s,membrane_potential,threshold,spike,direction_h,direction_v,
    direction_ok,spike_ok,alarm; the last four are I_D, I_P and C of Eq. 15-17.
    """
    params = resolve_params(params_file, assignments)
    sinks = []
    if csv_path:
        sinks.append(CSVWriter(csv_path))
    with frame_progress(progress_enabled(quiet), "detect") as progress:
        result = run(source, params, sinks, progress)
    if not quiet:
        print_summary(result)
    if result.interrupted:
        click.echo("afvnn: error: interrupted; outputs hold the frames processed", err=True)
        sys.exit(EXIT_INTERRUPTED)
    if result.error:
        err = AfvnnError(result.error)
        err.exit_code = 1
        raise err
