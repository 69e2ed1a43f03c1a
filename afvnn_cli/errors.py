"""Errors that the CLI turns into one stderr line and an exit code."""

from __future__ import annotations

EXIT_OK = 0
EXIT_PROCESSING = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class AfvnnError(Exception):
    """Base class: ``str(err)`` is the one line shown to the user."""

    exit_code = EXIT_USAGE


class ParamError(AfvnnError):
    """A parameter file or value is invalid (configuration error, exit 2)."""


class VideoError(AfvnnError):
    """A video source cannot be opened or holds no frames (input error, exit 2)."""


class VideoTruncatedError(AfvnnError):
    """Decoding stopped early on a damaged file; frames before it were processed."""

    exit_code = EXIT_PROCESSING


class LabelsError(AfvnnError):
    """A labels file is malformed; the message names the line."""


class OutputError(AfvnnError):
    """An output cannot be written (exit 2: the user must choose another path)."""
