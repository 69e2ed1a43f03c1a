"""``afvnn params``: show the effective parameter table, validate a file."""

from __future__ import annotations

from pathlib import Path

import click
import yaml
from rich.table import Table

from afvnn_cli.cli.common import console
from afvnn_cli.models import MODELS, PRIMARY, model_class, resolve_tables
from afvnn_cli.params import describe, format_value, load_params, packaged_configs

_model = click.option("--model", type=click.Choice(sorted(MODELS)), default=PRIMARY,
                      show_default=True, help="Whose table.")


@click.group(invoke_without_command=True)
@click.option("--list", "list_tables", is_flag=True,
              help="List the parameter tables shipped with afvnn (usable as --params NAME).")
@click.pass_context
def params(ctx: click.Context, list_tables: bool) -> None:
    """Inspect and check parameter tables (the paper's Table 1 plus our open choices)."""
    if list_tables:
        for name, path in packaged_configs().items():
            click.echo(f"{name}\t{_summary(path)}\t{path}")
    elif ctx.invoked_subcommand is None:
        click.echo(ctx.get_help())


def _summary(path: Path) -> str:
    """A shipped table's first sentence, from its leading comment: what it is."""
    words = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        words.append(line.lstrip("# ").strip())
    return " ".join(words).split(". ")[0].rstrip(".") + "."


@params.command("show")
@_model
@click.option("--params", "params_file", type=click.Path(dir_okay=False),
              help="Parameter YAML to apply over the defaults.")
@click.option("--set", "assignments", multiple=True, metavar="KEY=VALUE",
              help="Override one parameter (repeatable).")
@click.option("--yaml", "as_yaml", is_flag=True, help="Print as YAML, ready to edit.")
def show(model: str, params_file: str | None, assignments: tuple[str, ...],
         as_yaml: bool) -> None:
    """Print the effective parameters: defaults, overridden by --params and --set.

    A '*' marks a value that differs from the default.
    """
    cls = model_class(model).table
    p = resolve_tables([model], {model: params_file}, assignments, primary=model)[model]
    values = p.to_dict()
    if as_yaml:
        click.echo(yaml.safe_dump(values, sort_keys=False), nl=False)
        return
    table = Table(title=f"{model} parameters")
    for col in ("key", "value", "allowed", "source", "meaning"):
        table.add_column(col, overflow="fold")
    for key, default, bounds, source, help_text in describe(cls):
        value = format_value(values[key])
        mark = "" if value == default else " [bold yellow]*[/]"
        table.add_row(key, value + mark, bounds, source, help_text)
    console.print(table)


@params.command("validate")
@_model
@click.argument("file", type=click.Path(dir_okay=False))
def validate_cmd(model: str, file: str) -> None:
    """Check FILE; exit 0 when valid, 2 with the offending key when not."""
    load_params(file, cls=model_class(model).table)
    console.print(f"{file}: valid {model} parameters")
