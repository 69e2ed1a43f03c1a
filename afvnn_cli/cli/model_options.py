"""The options that choose the models and their parameters, shared by ``detect`` and ``batch``.

``--params FILE`` and ``--set KEY=VALUE`` (bare keys: the primary model's;
``--set lgmd.T_s=0.8``: another model's), ``--model NAMES`` for one or several
models over one decode, and ``--NAME-params FILE`` for each other registered
model. The command receives ``model_names`` and ``tables`` (each model's
parameter table, :func:`afvnn_cli.models.resolve_tables`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import click

from afvnn_cli.models import MODELS, PRIMARY, model_class, parse_model_names, resolve_tables
from afvnn_cli.params import describe


def _set_help() -> str:
    keys = ", ".join(row[0] for row in describe(model_class(PRIMARY).table))
    others = [m for m in MODELS if m != PRIMARY]
    example = f" Another model's keys take its name: --set {others[0]}.KEY=VALUE." if others else ""
    return (f"Override one parameter, e.g. --set tau=0.3 (repeatable). Keys: {keys}."
            f"{example} See 'afvnn params show --model NAME'.")


def _model_callback(ctx: click.Context, param: click.Parameter, value: str) -> list[str]:
    try:
        return parse_model_names(value)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None


def _file_kwarg(model: str) -> str:
    return f"{model}_params_file"


def parameter_files(ctx: click.Context) -> dict[str, list[str]]:
    """The parameter files given (``--params``, ``--NAME-params``), by option: inputs."""
    files = {"--params": ctx.params.get("params_file")}
    files.update({f"--{m}-params": ctx.params.get(_file_kwarg(m)) for m in MODELS if m != PRIMARY})
    return {option: [path] for option, path in files.items() if path}


def model_options(f: Callable[..., Any]) -> Callable[..., Any]:
    """``--params``, ``--set``, ``--model`` and ``--NAME-params``, resolved to ``tables``.

    The decorated command is called with ``model_names: list[str]`` and
    ``tables: dict[str, ParamTable]`` instead of the raw option values (which
    stay in ``ctx.params``).
    """
    others = [m for m in MODELS if m != PRIMARY]

    @functools.wraps(f)
    def command(*args: Any, **kwargs: Any) -> Any:
        files = {PRIMARY: kwargs.pop("params_file")}
        files.update({m: kwargs.pop(_file_kwarg(m)) for m in others})
        assignments = kwargs.pop("assignments")
        names = kwargs["model_names"]
        for m, path in files.items():
            if path and m not in names:  # it would be silently ignored
                option = "--params" if m == PRIMARY else f"--{m}-params"
                pair = ",".join(dict.fromkeys([PRIMARY, m, *names]))
                raise click.UsageError(f"{option} needs --model {m} (or {pair})")
        kwargs["tables"] = resolve_tables(names, files, assignments)
        return f(*args, **kwargs)

    for m in reversed(others):
        command = click.option(
            f"--{m}-params", _file_kwarg(m), type=click.Path(dir_okay=False),
            help=f"{m.upper()} parameter YAML or a shipped table's name (see 'afvnn "
                 f"params show --model {m} --yaml', 'afvnn params --list'); default: its "
                 "defaults.")(command)
    names = "|".join(MODELS)
    command = click.option(
        "--model", "model_names", default=PRIMARY, show_default=True,
        callback=_model_callback, metavar=f"{names}|{','.join(list(MODELS)[:2])}",
        help="Model(s) to run over one decode of the video. --params and bare --set keys "
             f"apply to {PRIMARY}; --NAME-params and --set NAME.KEY=VALUE to model NAME.")(command)
    command = click.option("--set", "assignments", multiple=True, metavar="KEY=VALUE",
                           help=_set_help())(command)
    command = click.option(
        "--params", "params_file", type=click.Path(dir_okay=False),
        help="Parameter YAML, or the name of a shipped table ('literal'; see 'afvnn params "
             "--list'). Keys as in table1; keys left out keep their defaults: the paper's "
             "Table 1 and the readings of docs/model.md.")(command)
    return command
