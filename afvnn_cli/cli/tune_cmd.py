"""``afvnn tune``: fit a model's parameters to labelled clips, cross-validated by clip."""

from __future__ import annotations

import os
import shlex
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import click
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from afvnn_cli.atomic import check_writable
from afvnn_cli.cli.common import cache_folder, console, err_console, progress_enabled
from afvnn_cli.errors import EXIT_INTERRUPTED, OutputError
from afvnn_cli.evaluation.objectives import OBJECTIVES, Objective, parse_warning
from afvnn_cli.models import MODELS, make_model, model_class
from afvnn_cli.outputs import check_clashes
from afvnn_cli.params import load_params
from afvnn_cli.pipeline import view_of
from afvnn_cli.tuning.clips import load_clips, pair_sources, plan_clips
from afvnn_cli.tuning.evaluator import Evaluator
from afvnn_cli.tuning.folds import DEFAULT_GROUP, group_keys
from afvnn_cli.tuning.report import summary_lines, write_outputs
from afvnn_cli.tuning.space import build_space, load_space_spec
from afvnn_cli.tuning.study import SAMPLERS, TuneConfig, Tuner, import_optuna


def _warn(message: str) -> None:
    click.echo(f"afvnn: warning: {message}", err=True)


def command_line(ctx: click.Context) -> str:
    """The invocation rebuilt from the parsed options (stable, whatever the caller's argv)."""
    argv = ["afvnn", ctx.info_name or "tune"]
    for p in ctx.command.params:
        value = ctx.params.get(p.name or "")
        if value is None or value is False or value == ():
            continue
        values = value if isinstance(value, tuple) else (value,)
        if isinstance(p, click.Argument):
            argv += [str(v) for v in values]
        elif isinstance(p, click.Option) and p.is_flag:
            argv.append(p.opts[-1])
        else:
            for v in values:
                argv += [p.opts[-1], str(v)]
    return shlex.join(argv)


def default_storage(out: str) -> str:
    """``sqlite:///`` of ``OUT`` with the suffix ``.optuna.db``, beside it."""
    path = Path(out).with_suffix(".optuna.db").resolve()
    if path.exists() and not path.is_file():
        raise OutputError(f"study storage is not a regular file: {path}")
    return f"sqlite:///{path}"


def _check_outputs(outputs: dict[str, str | None], inputs: dict[str, list[str]]) -> None:
    """Every output writable, none of them an input or another output."""
    check_clashes({k: [v] for k, v in outputs.items() if v}, inputs)
    for option, path in outputs.items():
        if path and option != "--storage":
            check_writable(path)


@contextmanager
def tune_progress(enabled: bool) -> Iterator[Callable[[str, int, int, float | None], None] | None]:
    """A rich bar over all trials, naming the study running and its best score so far."""
    if not enabled:
        yield None
        return
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("trials, best {task.fields[best]}"), TimeElapsedColumn(),
                  TimeRemainingColumn(), console=err_console, transient=True) as bar:
        task = bar.add_task("tuning", total=None, best="-")

        def update(label: str, done: int, total: int, best: float | None) -> None:
            bar.update(task, description=label, completed=done, total=total,
                       best="-" if best is None else f"{best:.3f}")

        yield update


@click.command()
@click.argument("folders", nargs=-1, required=True, type=click.Path(), metavar="FOLDER...")
@click.option("--labels", "labels", multiple=True, type=click.Path(),
              help="Labels CSV of a FOLDER (repeat once per FOLDER, in order; default: "
                   "FOLDER/labels.csv).")
@click.option("--model", type=click.Choice(list(MODELS)), default="afvnn",
              show_default=True, help="The model whose table is fitted.")
@click.option("--params", "params_file", type=click.Path(dir_okay=False),
              help="Start setting (a YAML of the model's table; default: its defaults). It is "
                   "the first trial of every study, and the setting kept when tuning does "
                   "not beat it on held-out clips.")
@click.option("--space", "space_file", type=click.Path(dir_okay=False),
              help="YAML narrowing the search space: KEY: [low, high] or [choice, ...], "
                   "fixed: {KEY: value}, search: [KEY, ...] (docs/evaluation.md).")
@click.option("--trials", type=click.IntRange(min=1), default=50, show_default=True,
              help="Trials per study (the shipped fit and each fold get the same budget).")
@click.option("--folds", type=click.IntRange(min=1), default=3, show_default=True,
              help="Cross-validation folds by clip, stratified (1: no cross-validation).")
@click.option("--repeats", type=click.IntRange(min=1), default=1, show_default=True,
              help="Cross-validations on other splits (repeat r: the folds of seed + r - 1); "
                   "the cross-validated score is their mean. One split's figure moves with "
                   "where its clips fell.")
@click.option("--objective", type=click.Choice(OBJECTIVES), default="hits", show_default=True,
              help="hits: hit rate before contact - weight x share of non-collisions "
                   "alarmed; success: the paper's success rate - the same; f1: frame-level F1.")
@click.option("--weight", type=click.FloatRange(min=0), default=1.0, show_default=True,
              help="Weight of the share of non-collisions alarmed (hits, success).")
@click.option("--min-warning", default="0", show_default=True, metavar="N|Ns",
              help="hits: least warning before contact, frames (3) or seconds (0.1s).")
@click.option("--tolerance", type=click.IntRange(min=0), default=10, show_default=True,
              help="Frames an alarm may come before a labelled region and still count "
                   "(as afvnn batch --tolerance).")
@click.option("--group", default=DEFAULT_GROUP, show_default=True, metavar="REGEX",
              help="Clips whose names are equal once REGEX is removed share a fold (the "
                   "default keeps a scene's 30 and 60 fps versions together); '' for none.")
@click.option("--sampler", type=click.Choice(SAMPLERS), default="tpe", show_default=True,
              help="Optuna sampler: seeded TPE, or CMA-ES (categoricals by TPE).")
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the samplers and the folds.")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=None,
              help="Processes evaluating the clips of a trial (default: the number of CPUs).")
@click.option("--out", required=True, type=click.Path(dir_okay=False),
              help="The fitted parameter YAML (valid for 'afvnn params validate').")
@click.option("--report", "report_path", type=click.Path(dir_okay=False),
              help="Markdown report: training and held-out scores per fold and per clip.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="Everything machine-readable.")
@click.option("--storage", metavar="URL",
              help="Optuna storage URL (default: sqlite:///OUT.optuna.db beside --out).")
@click.option("--study", "study_name", metavar="NAME",
              help="Prefix of the study names (default: the stem of --out).")
@click.option("--resume", is_flag=True,
              help="Continue the studies in the storage up to --trials each.")
@click.option("--keep-tuned", is_flag=True,
              help="Write the tuned setting even when the start scores higher held out.")
@click.option("--cache", "cache_dir", type=click.Path(file_okay=False),
              help="Frame-cache folder (created if missing), as afvnn batch --cache: a re-run "
                   "reads the decoded frames instead of decoding the clips again.")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar and no summary.")
@click.pass_context
def tune(ctx: click.Context, folders: tuple[str, ...], labels: tuple[str, ...], model: str,
         params_file: str | None, space_file: str | None, trials: int, folds: int,
         repeats: int, objective: str, weight: float, min_warning: str, tolerance: int, group: str,
         sampler: str,
         seed: int, jobs: int | None, out: str, report_path: str | None,
         json_path: str | None, storage: str | None, study_name: str | None, resume: bool,
         keep_tuned: bool, cache_dir: str | None, quiet: bool) -> None:
    """Fit the parameters of --model to the labelled clips of FOLDER(s) with Optuna.

    Several FOLDERs are tuned together (real clips beside the stimulus suite);
    ROS 2 bags in them are clips too, as in 'afvnn batch'.
    Every clip is decoded once; a trial runs the model over the frames in memory
    and scores it as 'afvnn batch --tolerance' does. By default the setting is
    cross-validated by clip: each fold's study tunes on the other folds and is
    scored on the held-out one; the shipped setting is fitted on all clips with
    the same budget, and written only if that cross-validated score beats the
    start's (the report says which). Ctrl-C writes the best setting found so far
    (exit 130); --resume continues. Exit 2 for bad input.
    """
    import_optuna()
    cls = model_class(model).table
    start = load_params(params_file, cls=cls)
    space = build_space(model, cls, start, load_space_spec(space_file))
    config = TuneConfig(model, start, space,
                        Objective(objective, weight, parse_warning(min_warning)),
                        trials, folds, sampler, seed, tolerance, keep_tuned, group, repeats)
    if repeats > 1 and folds < 2:
        raise click.UsageError("--repeats needs --folds 2 or more")
    group_keys([], group)  # a bad REGEX fails here, before any decoding
    sources = pair_sources(folders, labels)
    url = storage or default_storage(out)
    planned = plan_clips(sources, _warn)
    db = [url.removeprefix("sqlite:///")] if url.startswith("sqlite:///") else []
    _check_outputs({"--out": out, "--report": report_path, "--json": json_path,
                    "--storage": db[0] if db else None},
                   {"--params": [params_file] if params_file else [],
                    "--space": [space_file] if space_file else [],
                    "--labels": [s.labels for s in sources],
                    "FOLDER": [str(p.path) for p in planned]})
    if folds > len(planned):
        raise click.UsageError(f"--folds {folds} is more than the {len(planned)} clips")
    jobs = jobs or os.cpu_count() or 1
    if not quiet:
        click.echo(f"afvnn: decoding {len(planned)} clips", err=True)
    cache = str(cache_folder(cache_dir)) if cache_dir else None
    first = make_model(model, start)
    clips = load_clips(planned, first.frame_size, jobs, _warn, cache, view_of([first]))
    command = command_line(ctx)
    with Evaluator(clips, model, tolerance, jobs) as evaluator:
        tuner = Tuner(config, clips, evaluator, url, study_name or Path(out).stem, resume)
        with tune_progress(progress_enabled(quiet)) as progress:
            result = tuner.run(progress)
    if result.shipped is None:
        click.echo("afvnn: error: interrupted before any trial finished; nothing written",
                   err=True)
        sys.exit(EXIT_INTERRUPTED)
    write_outputs(result, command, out, report_path, json_path)
    if not quiet:
        for line in summary_lines(result):
            console.print(line, markup=False, highlight=False)
        spt = result.seconds_per_trial
        if spt is not None:
            console.print(f"time: {spt:.2f} s per trial, {result.seconds:.0f} s in all",
                          markup=False)
    if result.interrupted:
        click.echo(f"afvnn: error: interrupted; {out} holds the best setting found so far "
                   "(not cross-validated); --resume continues", err=True)
        sys.exit(EXIT_INTERRUPTED)
    for a, b in result.same_splits():
        _warn(f"--repeats: repeats {a} and {b} split the clips the same way (too few clips "
              "of a kind for another split), so the mean counts that split twice")
    if result.chosen == "start":
        _warn(f"tuning did not beat the start setting on held-out clips; {out} holds the "
              "start (--keep-tuned writes the tuned one)")
