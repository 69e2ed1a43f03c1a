"""Atomic output files: written under a temporary name beside the target, renamed on success.

What is at the target decides how it is written:

* nothing, or a regular file: a temporary file in the same directory, renamed
  over the target when complete (a crash never leaves a file that looks finished);
* a symlink: its target, atomically as above; the link itself stays a link;
* a character device or a FIFO (``/dev/null``, a named pipe a reader waits on):
  opened and written directly, never replaced by a regular file;
* anything else (a block device, a socket): refused.

Temporary names are short (``.afvnn-HOST-PID-RAND.tmp``, well under the 255-byte
limit even beside a 250-byte name) and say which process made them, so that a
file left by a killed run is recognised and removed the next time afvnn writes
into that directory (:func:`remove_stale`).
"""

from __future__ import annotations

import contextlib
import os
import re
import socket
import stat
import tempfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from afvnn_cli.errors import OutputError

#: Identifies this machine in temporary names: a process id means nothing on another
#: host sharing the directory (a Dask cluster on network storage).
_HOST = f"{zlib.crc32(socket.gethostname().encode()) & 0xFFFF:04x}"
_TEMP = re.compile(r"\.afvnn-([0-9a-f]{4})-(\d+)-[\w]+\.(?:tmp|probe)(?:\.\w+)?")
_cleaned: set[str] = set()


def _is_special(mode: int) -> bool:
    return stat.S_ISCHR(mode) or stat.S_ISFIFO(mode)


def resolve_target(path: str | os.PathLike[str]) -> tuple[Path, bool]:
    """Where a write to ``path`` lands, and whether it is written directly (a device, a FIFO).

    A symlink resolves to its target (followed to the end; a dangling link's target is
    created).

    Raises
    ------
    OutputError
        The path is a directory, a block device or a socket.
    """
    given = Path(path)
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    try:
        mode = target.stat().st_mode
    except OSError:
        return target, False
    if stat.S_ISDIR(mode):
        raise OutputError(f"output path is a directory: {given}")
    if _is_special(mode):
        return target, True
    if not stat.S_ISREG(mode):
        raise OutputError(f"output path is not a regular file, a device or a FIFO: {given}")
    return target, False


def _check_parent(path: Path) -> Path:
    """The checks that give a clear message: a missing or read-only parent."""
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"output directory does not exist: {parent}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"output directory is not writable: {parent}")
    return parent


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: it exists, under another user
        return True
    return True


def remove_stale(directory: str | os.PathLike[str]) -> list[Path]:
    """Delete afvnn's temporary files in ``directory`` whose process (on this host) is gone.

    Only names of the :func:`temp_beside` form are touched; a live run's files and
    those of other machines stay. Returns what was removed.
    """
    removed: list[Path] = []
    try:
        names = os.listdir(directory)
    except OSError:
        return removed
    for name in names:
        m = _TEMP.fullmatch(name)
        if m is None or m.group(1) != _HOST or _alive(int(m.group(2))):
            continue
        p = Path(directory) / name
        with contextlib.suppress(OSError):
            p.unlink()
            removed.append(p)
    return removed


def temp_beside(path: str | os.PathLike[str], suffix: str = ".tmp") -> tuple[int, str]:
    """Create a temporary file in ``path``'s directory: ``(fd, name)``, as ``mkstemp``.

    The first time a process writes into a directory, stale temporary files of
    killed runs there are removed.
    """
    parent = Path(path).parent if str(Path(path).parent) else Path(".")
    key = os.path.realpath(parent)
    if key not in _cleaned:
        _cleaned.add(key)
        remove_stale(parent)
    try:
        return tempfile.mkstemp(prefix=f".afvnn-{_HOST}-{os.getpid()}-", suffix=suffix,
                                dir=parent)
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc.strerror or exc}") from None


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Fail early, before any work, when ``path`` cannot be written; return ``path``.

    Raises
    ------
    OutputError
        The parent directory is missing or not writable, or the path is a directory,
        a block device or a socket, or a device or FIFO this user may not write.
    """
    target, direct = resolve_target(path)
    if direct:
        if not os.access(target, os.W_OK):
            raise OutputError(f"cannot write {path}: Permission denied")
        return Path(path)
    _check_parent(target)
    # os.access trusts permission bits, which root bypasses; a read-only mount or a
    # pseudo file system (/sys) refuses even root, so try a file for real.
    fd, probe = temp_beside(target, ".probe")
    os.close(fd)
    os.unlink(probe)
    return Path(path)


class AtomicFile:
    """A file that appears at ``path`` only when :meth:`commit` is called.

    Until then it lives under a temporary name in the target's directory, so the
    final rename is atomic. A device or FIFO is written directly (``tmp`` is None):
    there is nothing to rename over, and replacing it would destroy it.
    """

    def __init__(self, path: str | os.PathLike[str], mode: str = "w", **kwargs: Any):
        self.path = Path(path)
        self.target, direct = resolve_target(self.path)
        self.tmp: Path | None = None
        if direct:
            try:
                self.file: IO[Any] = open(self.target, mode, **kwargs)  # noqa: SIM115
            except OSError as exc:
                raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        else:
            _check_parent(self.target)
            # Creating the temporary file is itself the real test of writability.
            fd, tmp = temp_beside(self.target, ".tmp")
            try:
                self.file = os.fdopen(fd, mode, **kwargs)
            except BaseException:
                # No caller holds this file yet, so nothing else could remove it. (A
                # failed open may have closed the descriptor already.)
                with contextlib.suppress(OSError):
                    os.close(fd)
                with contextlib.suppress(OSError):
                    Path(tmp).unlink()
                raise
            self.tmp = Path(tmp)
        self.done = False

    def commit(self) -> None:
        """Flush, close and rename into place."""
        if self.done:
            return
        try:
            self.file.flush()
            if self.tmp is None:
                self.file.close()
            else:
                os.fsync(self.file.fileno())
                self.file.close()
                os.chmod(self.tmp, 0o644)
                os.replace(self.tmp, self.target)
        except OSError as exc:
            self.abort()
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self.done = True

    def abort(self) -> None:
        """Close and delete the temporary file; the target is left untouched.

        (A device or FIFO has already received what was written before the abort.)
        """
        if self.done:
            return
        self.done = True
        with contextlib.suppress(OSError):
            self.file.close()
        if self.tmp is not None:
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
