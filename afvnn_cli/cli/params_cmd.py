"""``afvnn params``: show the effective parameter table, validate a file."""

from __future__ import annotations

import click
import yaml
from rich.table import Table

from afvnn_cli.cli.common import console, param_options, resolve_params
from afvnn_cli.params import describe, format_value, load_params


@click.group()
def params() -> None:
    """Inspect and check parameter tables (the paper's Table 1 plus our open choices)."""


@params.command("show")
@param_options
@click.option("--yaml", "as_yaml", is_flag=True, help="Print as YAML, ready to edit.")
def show(params_file: str | None, assignments: tuple[str, ...], as_yaml: bool) -> None:
    """Print the effective parameters: defaults, overridden by --params and --set."""
    p = resolve_params(params_file, assignments)
    values = p.to_dict()
    if as_yaml:
        click.echo(yaml.safe_dump(values, sort_keys=False), nl=False)
        return
    table = Table(title="AFVNN / AVCDM parameters")
    for col in ("key", "value", "default", "allowed", "source", "meaning"):
        table.add_column(col, overflow="fold")
    for key, default, bounds, source, help_text in describe():
        value = format_value(values[key])
        mark = "" if value == default else "[bold yellow]*[/]"
        table.add_row(key, value + mark, default, bounds, source, help_text)
    console.print(table)


@params.command("validate")
@click.argument("file", type=click.Path(dir_okay=False))
def validate_cmd(file: str) -> None:
    """Check FILE; exit 0 when valid, 2 with the offending key when not."""
    load_params(file)
    console.print(f"{file}: valid")
