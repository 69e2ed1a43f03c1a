"""A progress bar over frames on stderr, for the CLI and for ``detect(progress=True)``."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

err_console = Console(stderr=True, highlight=False)
#: Seconds between two updates of a frame progress bar.
_PROGRESS_EVERY_S = 0.05


@contextmanager
def frame_progress(enabled: bool, label: str) -> Iterator[Callable[[int, int | None], None] | None]:
    """A rich progress bar over frames; yields the pipeline's progress callback (or None)."""
    if not enabled:
        yield None
        return
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("frames"),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
        # No refresh thread: the updates below redraw the bar. A thread of its own would
        # keep a run from decoding in a forked process (decoder_process.available).
        auto_refresh=False,
    ) as bar:
        task = bar.add_task(label, total=None)
        shown = [-_PROGRESS_EVERY_S]

        def update(done: int, total: int | None) -> None:
            # The bar redraws 20 times a second; an update per frame would cost ~10 us each.
            now = time.monotonic()
            if now - shown[0] >= _PROGRESS_EVERY_S or done == total:
                shown[0] = now
                bar.update(task, completed=done, total=total, refresh=True)

        yield update
