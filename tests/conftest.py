"""Shared fixtures: small videos written on the fly, the batch folder, the real-clips folder."""

from __future__ import annotations

import signal
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest
from helpers import REAL_CLIPS, batch_folder, write_video

# A run started in the background of a shell without job control ('cmd &') inherits SIGINT
# ignored, and so would every afvnn it starts: the Ctrl-C tests would see no Ctrl-C. A
# Python handler, unlike SIG_IGN, is reset to the default at exec, so the children get it too.
if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def make_video(tmp_path: Path) -> Callable[..., Path]:
    def make(frames: Sequence[np.ndarray], name: str = "clip.avi", fps: float = 25.0) -> Path:
        return write_video(tmp_path / name, frames, fps)

    return make


@pytest.fixture
def real_clips() -> Path:
    if not (REAL_CLIPS / "labels.csv").exists():
        pytest.skip(f"real clips not present at {REAL_CLIPS}")
    return REAL_CLIPS


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """The batch folder of :func:`helpers.batch_folder`, labels in ``tmp_path/labels.csv``."""
    return batch_folder(tmp_path)
