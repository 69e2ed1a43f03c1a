"""Atomic output files: written under a temporary name beside the target, renamed on success."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from afvnn_cli.errors import OutputError


def _check_target(path: Path) -> Path:
    """The checks that give a clear message: a directory, a missing or read-only parent."""
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise OutputError(f"output path is a directory: {path}")
    if not parent.is_dir():
        raise OutputError(f"output directory does not exist: {parent}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"output directory is not writable: {parent}")
    return parent


def _temp_beside(path: Path, suffix: str) -> tuple[int, str]:
    try:
        return tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Fail early, before any work, when ``path`` cannot be written.

    Raises
    ------
    OutputError
        The parent directory is missing or not writable, or the path is a directory.
    """
    path = Path(path)
    _check_target(path)
    # os.access trusts permission bits, which root bypasses; a read-only mount or a
    # pseudo file system (/sys) refuses even root, so try a file for real.
    fd, probe = _temp_beside(path, ".probe")
    os.close(fd)
    os.unlink(probe)
    return path


class AtomicFile:
    """A file that appears at ``path`` only when :meth:`commit` is called.

    Until then it lives as ``.NAME.XXXX.tmp`` in the same directory, so the final
    rename is atomic and a crash never leaves a file that looks complete.
    """

    def __init__(self, path: str | os.PathLike[str], mode: str = "w", **kwargs: Any):
        self.path = Path(path)
        _check_target(self.path)
        # Creating the temporary file is itself the real test of writability.
        fd, tmp = _temp_beside(self.path, ".tmp")
        self.tmp = Path(tmp)
        self.file: IO[Any] = os.fdopen(fd, mode, **kwargs)
        self.done = False

    def commit(self) -> None:
        """Flush, close and rename into place."""
        if self.done:
            return
        try:
            self.file.flush()
            os.fsync(self.file.fileno())
            self.file.close()
            os.chmod(self.tmp, 0o644)
            os.replace(self.tmp, self.path)
        except OSError as exc:
            self.abort()
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self.done = True

    def abort(self) -> None:
        """Close and delete the temporary file; the target is left untouched."""
        if self.done:
            return
        self.done = True
        with contextlib.suppress(OSError):
            self.file.close()
        with contextlib.suppress(OSError):
            self.tmp.unlink()


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Context manager over :class:`AtomicFile`: commit on success, abort on any exception."""
    f = AtomicFile(path, mode, **kwargs)
    try:
        yield f.file
    except BaseException:
        f.abort()
        raise
    f.commit()
