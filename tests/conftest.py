"""Shared fixtures: small videos written on the fly, and the real-clips folder."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import cv2
import numpy as np
import pytest

REAL_CLIPS = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real-clips"


def write_video(path: Path, frames: Sequence[np.ndarray], fps: float = 25.0,
                fourcc: str = "MJPG") -> Path:
    """Write gray or BGR uint8 frames to ``path`` (MJPG .avi by default: near-lossless)."""
    h, w = frames[0].shape[:2]
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (w, h))
    assert out.isOpened(), f"cannot write {path}"
    for f in frames:
        out.write(cv2.cvtColor(f, cv2.COLOR_GRAY2BGR) if f.ndim == 2 else f)
    out.release()
    return path


def looming_frames(n: int = 40, size: int = 128, contact: int = 36, r0: float = 3.0,
                   seed: int = 0) -> list[np.ndarray]:
    """A dark disc approaching at constant speed (r ~ 1/(t_c - t)) over a textured background."""
    rng = np.random.default_rng(seed)
    bg = (rng.random((size, size)) * 80 + 100).astype(np.uint8)
    yy, xx = np.mgrid[0:size, 0:size]
    frames = []
    for t in range(n):
        r = min(r0 * contact / max(contact - t, 0.5), 2 * size)
        f = bg.copy()
        f[(xx - size / 2) ** 2 + (yy - size / 2) ** 2 <= r * r] = 20
        frames.append(f)
    return frames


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
