"""``afvnn synth``: render stimulus scenarios to video files plus their ``labels.csv``."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import click
from click.core import ParameterSource
from rich.table import Table

from afvnn_cli.cli.common import console
from afvnn_cli.outputs import output_dir
from afvnn_cli.synth import SCENARIOS, SynthError, render, scenario
from afvnn_cli.synth.spec import describe
from afvnn_cli.synth.suite import SUITES, Entry, suite
from afvnn_cli.synth.writer import FORMATS, write_clips


def parse_size(text: str) -> tuple[int, int]:
    """``"WxH"`` -> ``(w, h)`` (the bounds are checked by the renderer)."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise SynthError(f"--size must look like 256x256, got {text!r}")
    return int(m.group(1)), int(m.group(2))


def parse_sets(assignments: tuple[str, ...], names: list[str]) -> dict[str, dict[str, str]]:
    """Per-scenario ``{key: text}`` from ``--set KEY=VALUE``.

    A key applies to every chosen scenario that has it, and must exist in at least one.
    """
    chosen: dict[str, dict[str, str]] = {name: {} for name in names}
    for item in assignments:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SynthError(f"--set expects KEY=VALUE, got {item!r}")
        takers = [n for n in names
                  if key in {f[0] for f in describe(SCENARIOS[n].params)}]
        if not takers:
            raise SynthError(f"--set {key}: no such parameter in {', '.join(names)} "
                             "(see 'afvnn synth --list')")
        for n in takers:
            chosen[n][key] = value.strip()
    return chosen


def print_list() -> None:
    """Every scenario with its parameters and defaults."""
    for name, spec in SCENARIOS.items():
        kind = "positive" if spec.positive else "negative"
        table = Table(title=f"{name} ({kind}): {spec.summary}", title_justify="left")
        for col in ("parameter", "default", "meaning"):
            table.add_column(col)
        for row in describe(spec.params):
            table.add_row(*row)
        console.print(table)


def _region_text(regions: list[tuple[int, int]]) -> str:
    if not regions:
        return "negative"
    return "collision " + ", ".join(f"{a}-{b}" for a, b in regions)


_FIXED_BY_SUITE = {"--scenario": "names", "--name": "stem", "--size": "size_text",
                   "--frames": "frames"}
"""Options a suite fixes per clip (flag -> click parameter name); ``--fps`` re-times the
approach, robot and wall suites instead."""


@click.command()
@click.argument("outdir", required=False)
@click.option("-s", "--scenario", "names", multiple=True, metavar="NAME",
              help=f"Scenario to render (repeatable; default all): {', '.join(SCENARIOS)}.")
@click.option("--name", "stem", metavar="STEM",
              help="Output file name without extension (one scenario only; default: "
                   "the scenario name).")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Random seed: same seed, byte-identical frames.")
@click.option("--size", "size_text", default="256x256", show_default=True, metavar="WxH",
              help="Frame size in pixels (even numbers).")
@click.option("--fps", type=float, default=25.0, show_default=True,
              help="Frame rate (with --suite approach, robot or wall: every clip at this "
                   "rate).")
@click.option("--frames", type=int, default=80, show_default=True, help="Frames per clip.")
@click.option("--format", "fmt", type=click.Choice(sorted(FORMATS)), default="mp4",
              show_default=True, help="mp4 (mp4v codec) or avi (MJPG, near lossless).")
@click.option("--set", "assignments", multiple=True, metavar="KEY=VALUE",
              help="Scenario parameter (repeatable); applies to every chosen scenario that "
                   "has it. See --list.")
@click.option("--suite", "suite_name", metavar="NAME",
              help=f"Render a named suite instead ({', '.join(SUITES)}): each clip has its "
                   "own scenario, size, fps and length (see docs/stimuli.md).")
@click.option("--list", "list_", is_flag=True, help="List scenarios and their parameters.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")
def synth(outdir: str | None, names: tuple[str, ...], stem: str | None, seed: int,
          size_text: str, fps: float, frames: int, fmt: str, assignments: tuple[str, ...],
          suite_name: str | None, list_: bool, quiet: bool) -> None:
    """Render synthetic stimuli into OUTDIR, one video per scenario, plus labels.csv.

    Approaches are labelled from the frame where the image's relative expansion
    rate reaches label_rate (1/s by default: time to contact <= 1 s) to the contact
    frame (ttc-* and ego-* scenarios: where the image edge's speed reaches
    label_speed; wall-approach: its last label_s seconds); negatives get an empty
    row. labels.csv is merged with an existing one. --suite approach renders the
    constant-speed approaches and their negatives at 30 and 60 fps (with --fps F,
    once at F over the same 3 s), --suite robot the same for a ground robot's low
    camera, --suite wall for a camera flying into a textured wall, --suite all the
    approach, robot and classic suites. See docs/stimuli.md.
    """
    if list_:
        print_list()
        return
    if outdir is None:
        raise click.UsageError("missing argument OUTDIR")
    if suite_name is not None:
        ctx = click.get_current_context()
        fixed = [flag for flag, dest in _FIXED_BY_SUITE.items()
                 if ctx.get_parameter_source(dest) is not ParameterSource.DEFAULT]
        if fixed:
            raise SynthError(f"--suite sets each clip's own {', '.join(fixed)}")
        timed = ctx.get_parameter_source("fps") is not ParameterSource.DEFAULT
        entries = list(suite(suite_name, fps if timed else None))
    else:
        chosen = list(dict.fromkeys(names)) or list(SCENARIOS)
        for name in chosen:
            scenario(name)
        if stem is not None and (len(chosen) != 1 or not stem or Path(stem).name != stem):
            raise SynthError("--name needs exactly one --scenario and a plain file name")
        size = parse_size(size_text)
        entries = [Entry(stem or name, name, size, fps, frames) for name in chosen]
    sets = parse_sets(assignments, list(dict.fromkeys(e.scenario for e in entries)))
    # Render every clip lazily first, so any bad value fails before a file is written.
    jobs: list[tuple[str, Any, list[tuple[int, int]], Entry]] = []
    for e in entries:
        stream, regions = render(e.scenario, size=e.size, frames=e.frames, fps=e.fps,
                                 seed=seed, **{**e.params, **sets[e.scenario]})
        jobs.append((f"{e.stem}.{fmt}", stream, regions, e))
    with output_dir(outdir, "OUTDIR") as out:
        assert out is not None
        written = write_clips(out, [(filename, stream, e.fps, e.size, regions)
                                    for filename, stream, regions, e in jobs])
    if not quiet:
        for video, (_, _, regions, e) in zip(written, jobs, strict=True):
            click.echo(f"wrote {video.target}: {video.frames} frames {e.size[0]}x{e.size[1]} "
                       f"@ {e.fps:g} fps, {_region_text(regions)}")
