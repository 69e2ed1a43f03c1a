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


def _texture(size: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    coarse = (rng.random((size // 4, size // 4)) * 80 + 100).astype(np.uint8)
    return np.kron(coarse, np.ones((4, 4), dtype=np.uint8))


def ground_approach_frames(n: int = 60, size: int = 128, contact: int = 50,
                           seed: int = 0) -> list[np.ndarray]:
    """A dark ball rolling toward a low camera: it grows as 1/(t_c - t) and moves down."""
    rng = np.random.default_rng(seed + 1)
    bg = _texture(size, seed).astype(np.float64)
    yy, xx = np.mgrid[0:size, 0:size]
    frames = []
    for t in range(n):
        s = min(contact / max(contact - t, 0.5), 60.0) if t <= contact else 60.0
        r, cy = 2.0 * s * size / 128, (50 + 6 * s) * size / 128
        f = bg.copy()
        f[(xx - size / 2) ** 2 + (yy - cy) ** 2 <= r * r] = 20
        frames.append(np.clip(f + rng.normal(0, 2, f.shape), 0, 255).astype(np.uint8))
    return frames


def bar_frames(angle_deg: float, n: int = 40, size: int = 128, speed: float = 2.0,
               seed: int = 0) -> list[np.ndarray]:
    """A dark bar across its motion, translating at ``angle_deg`` (0 = right, 90 = up)."""
    rng = np.random.default_rng(seed + 1)
    bg = _texture(size, seed).astype(np.float64)
    a = np.deg2rad(angle_deg)
    ux, uy = np.cos(a), -np.sin(a)
    yy, xx = np.mgrid[0:size, 0:size] - size / 2
    along, across = xx * ux + yy * uy, -xx * uy + yy * ux
    frames = []
    for t in range(n):
        f = bg.copy()
        f[(np.abs(along - (t - n / 2) * speed) < 5) & (np.abs(across) < 20)] = 20
        frames.append(np.clip(f + rng.normal(0, 2, f.shape), 0, 255).astype(np.uint8))
    return frames


def run_model(frames: Sequence[np.ndarray], params=None) -> dict[str, np.ndarray]:
    """Feed frames one at a time to a fresh AFVNN model; columns stacked over frames."""
    from afvnn_cli.models.afvnn import AFVNNModel

    model = AFVNNModel(params)
    rows = [model.step(f[None]) for f in frames]
    return {k: np.array([r[k][0] for r in rows]) for k in rows[0]}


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
