"""Pieces shared by the subcommands: parameter options, progress, the console."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from afvnn_cli.errors import ParamError
from afvnn_cli.params import Params, describe, from_mapping, load_params, parse_assignment

console = Console(highlight=False)
err_console = Console(stderr=True, highlight=False)


def _set_help() -> str:
    keys = ", ".join(row[0] for row in describe())
    return f"Override one parameter, e.g. --set tau=0.3 (repeatable). Keys: {keys}."


def param_options(f: Callable[..., Any]) -> Callable[..., Any]:
    """``--params FILE`` and ``--set KEY=VALUE``, resolved into ``params: Params``."""
    f = click.option("--set", "assignments", multiple=True, metavar="KEY=VALUE",
                     help=_set_help())(f)
    f = click.option("--params", "params_file", type=click.Path(dir_okay=False),
                     help="Parameter YAML (keys as in configs/table1.yaml; keys left out keep "
                          "their defaults: the paper's Table 1 and the readings of "
                          "docs/model.md).")(f)
    return f


def resolve_params(params_file: str | None, assignments: tuple[str, ...],
                   cls: type[Any] = Params) -> Any:
    """The table ``cls`` from its defaults, then ``--params FILE``, then each ``--set``."""
    params = load_params(params_file, cls=cls)
    if not assignments:
        return params
    changes = dict(parse_assignment(a) for a in assignments)
    try:
        return from_mapping(changes, params)
    except ParamError as exc:
        raise ParamError(f"--set: {exc}") from None


def progress_enabled(quiet: bool) -> bool:
    """A progress bar only for a person at a terminal: not with --quiet, in CI or in a pipe."""
    return not quiet and not os.environ.get("CI") and sys.stderr.isatty()


@contextmanager
def frame_progress(enabled: bool, label: str) -> Iterator[Callable[[int, int | None], None] | None]:
    """A rich progress bar over frames; yields the pipeline's progress callback (or None)."""
    if not enabled:
        yield None
        return
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("frames"),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        task = bar.add_task(label, total=None)

        def update(done: int, total: int | None) -> None:
            bar.update(task, completed=done, total=total)

        yield update
