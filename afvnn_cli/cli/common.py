"""Pieces shared by the subcommands: progress, the consoles, stdout as an output."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from rich.console import Console, ConsoleDimensions

from afvnn_cli.atomic import check_writable
from afvnn_cli.errors import OutputError
from afvnn_cli.progress import err_console, frame_progress

__all__ = ["STDOUT", "cache_folder", "console", "err_console", "frame_progress", "in_ci",
           "out_console", "progress_enabled"]

#: The output path that means standard output (``--csv -``, ``--json -``).
STDOUT = "-"
# Wide enough for any table: rich pads nothing, it only stops wrapping and cropping.
_UNBOUNDED = 100_000


class LogConsole(Console):
    """A console that wraps and crops only for a terminal.

    Into a pipe or a CI log rich would wrap at 80 columns (or the width of
    whatever terminal started the job) and crop tables: the last columns of a
    batch table vanished. There, nothing has to fit, so lines are never cut.
    """

    @property
    def size(self) -> ConsoleDimensions:
        size = super().size
        return size if self.is_terminal else ConsoleDimensions(_UNBOUNDED, size.height)

    @size.setter
    def size(self, value: tuple[int, int]) -> None:
        self.width, self.height = value


console = LogConsole(highlight=False)
#: Where the human summary goes when stdout carries data (``--csv -``, ``--json -``).
summary_err_console = LogConsole(stderr=True, highlight=False)


def out_console(data_on_stdout: bool) -> Console:
    """The console for human-readable output: stderr when stdout carries data."""
    return summary_err_console if data_on_stdout else console


def in_ci() -> bool:
    """Whether ``CI`` is set to a true value; ``CI=false``, ``CI=0`` and ``CI=`` are not CI."""
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no", "off")


def progress_enabled(quiet: bool) -> bool:
    """A progress bar only for a person at a terminal: not with --quiet, in CI or in a pipe."""
    return not quiet and not in_ci() and sys.stderr.isatty()


def cache_folder(folder: str) -> Path:
    """``--cache``'s folder, created if missing and checked writable before any work."""
    path = Path(folder)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create cache folder {path}: {exc.strerror or exc}") from None
    check_writable(path / "probe")
    return path
