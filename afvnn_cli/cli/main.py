"""``afvnn``: the command group, and how errors become one stderr line and an exit code."""

from __future__ import annotations

import sys
import traceback
from collections.abc import Sequence
from typing import Any

import click

from afvnn_cli.errors import EXIT_INTERRUPTED, EXIT_PROCESSING, EXIT_USAGE, AfvnnError
from afvnn_cli.version import __version__


def _error(prog: str, message: str) -> None:
    click.echo(f"{prog}: error: {message}", err=True)


class AfvnnGroup(click.Group):
    """A group whose errors print one line on stderr; ``--debug`` adds the traceback."""

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             **kwargs: Any) -> Any:
        argv = list(sys.argv[1:] if args is None else args)
        debug = "--debug" in argv
        prog = prog_name or "afvnn"
        if not argv:
            # A bare ``afvnn`` asks what the tool does: the help, plainly, not as an error.
            with self.make_context(prog, ["--help"], resilient_parsing=True) as ctx:
                click.echo(ctx.get_help())
            sys.exit(0)
        try:
            # Not standalone whatever is asked: the errors below are this group's to print.
            rv = super().main(args=argv, prog_name=prog, complete_var=complete_var,
                              standalone_mode=False, **kwargs)
        except click.exceptions.UsageError as exc:
            # One prefix for every error (docs/errors.md); the hint names the subcommand.
            cmd = exc.ctx.command_path if exc.ctx else prog
            _error(prog, f"{exc.format_message()} (see '{cmd} --help')")
            sys.exit(EXIT_USAGE)
        except click.exceptions.Abort:
            _error(prog, "interrupted")
            sys.exit(EXIT_INTERRUPTED)
        except click.exceptions.ClickException as exc:
            _error(prog, exc.format_message())
            sys.exit(exc.exit_code)
        except AfvnnError as exc:
            if debug:
                traceback.print_exc()
            _error(prog, str(exc))
            sys.exit(exc.exit_code)
        except KeyboardInterrupt:
            _error(prog, "interrupted")
            sys.exit(EXIT_INTERRUPTED)
        except BrokenPipeError:
            sys.exit(EXIT_PROCESSING)
        except Exception as exc:
            if debug:
                traceback.print_exc()
            _error(prog, f"internal error: {type(exc).__name__}: {exc} (rerun with --debug)")
            sys.exit(EXIT_PROCESSING)
        sys.exit(rv if isinstance(rv, int) else 0)


@click.group(cls=AfvnnGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, "-V", "--version", prog_name="afvnn")
@click.option("--debug", is_flag=True, help="Show a traceback on errors (for developers).")
def cli(debug: bool) -> None:
    """Detect imminent collisions in video with the fly-inspired AFVNN network.

    Zhang, Yue & Zhang, Neurocomputing 153 (2015): retina -> lamina -> medulla ->
    lobula gives one membrane potential per frame; AVCDM turns it into spikes,
    a motion direction and collision alarms.
    """


def _register() -> None:
    # Each subcommand lives in its own module; register them here, one line each.
    from afvnn_cli.cli.batch_cmd import batch
    from afvnn_cli.cli.detect import detect
    from afvnn_cli.cli.layers_cmd import layers
    from afvnn_cli.cli.params_cmd import params
    from afvnn_cli.cli.report_cmd import report
    from afvnn_cli.cli.synth_cmd import synth
    from afvnn_cli.cli.tune_cmd import tune

    cli.add_command(batch)
    cli.add_command(detect)
    cli.add_command(layers)
    cli.add_command(params)
    cli.add_command(report)
    cli.add_command(synth)
    cli.add_command(tune)


_register()
