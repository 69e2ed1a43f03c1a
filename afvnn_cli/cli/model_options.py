"""``--model`` and ``--lgmd-params``: choosing one or several models for one decode.

Shared by ``afvnn detect`` and any command that runs models over videos
(``build_models`` then :func:`afvnn_cli.pipeline.run_models`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from afvnn_cli.models import MODELS, Model, make_model
from afvnn_cli.models.lgmd_params import LgmdParams
from afvnn_cli.params import Params, load_params


def parse_model_names(text: str) -> list[str]:
    """``"afvnn,lgmd"`` -> ``["afvnn", "lgmd"]``; unknown or repeated names are an error.

    Raises
    ------
    click.BadParameter
        Shown by the CLI as one usage-error line (exit 2).
    """
    names = [n.strip() for n in text.split(",")]
    for name in names:
        if name not in MODELS:
            raise click.BadParameter(
                f"unknown model {name!r}; choose from {', '.join(MODELS)} "
                "(several: comma-separated, e.g. afvnn,lgmd)"
            )
    if len(set(names)) != len(names):
        raise click.BadParameter(f"a model is named twice in {text!r}")
    return names


def _model_callback(ctx: click.Context, param: click.Parameter, value: str) -> list[str]:
    return parse_model_names(value)


def model_options(f: Callable[..., Any]) -> Callable[..., Any]:
    """``--model NAMES`` (resolved to ``model_names: list[str]``) and ``--lgmd-params FILE``."""
    f = click.option("--lgmd-params", "lgmd_params_file", type=click.Path(dir_okay=False),
                     help="LGMD parameter YAML (keys as in configs/lgmd.yaml); default: "
                          "the values of configs/lgmd.yaml.")(f)
    f = click.option("--model", "model_names", default="afvnn", show_default=True,
                     callback=_model_callback, metavar="afvnn|lgmd|afvnn,lgmd",
                     help="Model(s) to run over one decode of the video. --params/--set "
                          "apply to afvnn, --lgmd-params to lgmd.")(f)
    return f


def build_models(names: list[str], afvnn_params: Params,
                 lgmd_params_file: str | None) -> list[Model]:
    """One model per name, each with its own parameter table.

    Raises
    ------
    click.UsageError
        ``--lgmd-params`` was given but lgmd is not among ``names``.
    ParamError
        The LGMD parameter file is missing or invalid.
    """
    if lgmd_params_file and "lgmd" not in names:
        raise click.UsageError("--lgmd-params needs --model lgmd (or afvnn,lgmd)")
    tables: dict[str, Any] = {
        "afvnn": afvnn_params,
        "lgmd": load_params(lgmd_params_file, cls=LgmdParams),
    }
    return [make_model(name, tables.get(name)) for name in names]


def per_model_path(path: str, model: str, n_models: int) -> Path:
    """Output path for ``model``: ``path`` itself for one model, else ``stem.model.suffix``.

    >>> per_model_path("out/run.csv", "lgmd", 2).as_posix()
    'out/run.lgmd.csv'
    """
    p = Path(path)
    if n_models == 1:
        return p
    return p.with_name(f"{p.stem}.{model}{p.suffix}")
