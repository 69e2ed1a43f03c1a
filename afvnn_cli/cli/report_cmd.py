"""``afvnn report``: render saved batch results again, without re-running detection."""

from __future__ import annotations

import click

from afvnn_cli.atomic import check_writable
from afvnn_cli.cli.batch_cmd import print_results
from afvnn_cli.cli.common import console
from afvnn_cli.evaluation.document import read_json
from afvnn_cli.evaluation.render import write_reports
from afvnn_cli.outputs import check_clashes


@click.command()
@click.argument("results", type=click.Path())
@click.option("--markdown", "markdown_path", type=click.Path(dir_okay=False),
              help="Markdown report (also appended to $GITHUB_STEP_SUMMARY when set).")
@click.option("--junit", "junit_path", type=click.Path(dir_okay=False),
              help="JUnit XML: one test case per true region and per negative video.")
@click.option("-q", "--quiet", is_flag=True, help="Do not print the results table.")
def report(results: str, markdown_path: str | None, junit_path: str | None, quiet: bool) -> None:
    """Render RESULTS.json (from 'afvnn batch --json') as Markdown and JUnit XML."""
    check_clashes({"--markdown": [markdown_path] if markdown_path else [],
                   "--junit": [junit_path] if junit_path else []}, {"RESULTS": [results]})
    doc = read_json(results)
    for path in (markdown_path, junit_path):
        if path:
            check_writable(path)
    for warning in write_reports(doc, markdown_path, junit_path):
        click.echo(f"afvnn: warning: {warning}", err=True)
    if not quiet:
        print_results(doc, console)
