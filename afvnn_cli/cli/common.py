"""Pieces shared by the subcommands: progress and the console."""

from __future__ import annotations

import os
import sys

from rich.console import Console

from afvnn_cli.progress import err_console, frame_progress

__all__ = ["console", "err_console", "frame_progress", "progress_enabled"]

console = Console(highlight=False)


def progress_enabled(quiet: bool) -> bool:
    """A progress bar only for a person at a terminal: not with --quiet, in CI or in a pipe."""
    return not quiet and not os.environ.get("CI") and sys.stderr.isatty()
