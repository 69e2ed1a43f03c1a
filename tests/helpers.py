"""Helpers shared by the test modules: small videos and stimuli made on the fly, scripted models.

Test modules import these (``from helpers import ...``); the fixtures are in ``conftest.py``.
No test module imports another.
"""

from __future__ import annotations

import csv
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from click.testing import CliRunner, Result

import afvnn_cli
from afvnn_cli.cli.main import cli
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import Params
from afvnn_cli.writers.base import RunInfo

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


def texture(size: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    coarse = (rng.random((size // 4, size // 4)) * 80 + 100).astype(np.uint8)
    return np.kron(coarse, np.ones((4, 4), dtype=np.uint8))


def ground_approach_frames(n: int = 60, size: int = 128, contact: int = 50,
                           seed: int = 0) -> list[np.ndarray]:
    """A dark ball rolling toward a low camera: it grows as 1/(t_c - t) and moves down."""
    rng = np.random.default_rng(seed + 1)
    bg = texture(size, seed).astype(np.float64)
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
    bg = texture(size, seed).astype(np.float64)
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


def drifting_square(n: int, side: int = 32) -> list[np.ndarray]:
    """A bright square drifting and growing over texture: every output moves."""
    rng = np.random.default_rng(4)
    base = rng.integers(0, 120, (side, side), dtype=np.uint8)
    out = []
    for i in range(n):
        image = base.copy()
        r = 2 + i // 6
        c = 10 + i % 7
        image[max(0, c - r):c + r, max(0, 14 - r):14 + r] = 230
        out.append(image)
    return out


def child_pids() -> set[int]:
    """The pids of this process's children, zombies included (Linux)."""
    pid = os.getpid()
    return {int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()}


def exited(pid: int, within: float = 5.0) -> bool:
    """Whether process ``pid`` is gone (or a zombie: it has exited) within ``within`` s."""
    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (FileNotFoundError, ProcessLookupError):
            return True
        if state in ("Z", "X"):
            return True
        time.sleep(0.02)
    return False


def run_model(frames: Sequence[np.ndarray], params=None) -> dict[str, np.ndarray]:
    """Feed frames one at a time to a fresh AFVNN model; columns stacked over frames."""
    from afvnn_cli.models.afvnn import AFVNNModel

    model = AFVNNModel(params)
    rows = [model.step(f[None]) for f in frames]
    return {k: np.array([r[k][0] for r in rows]) for k in rows[0]}


FPS = 25.0


class ScriptedModel:
    """AFVNN's columns with values fixed in advance, so alarms and NaNs are known exactly."""

    name = "afvnn"
    columns = AFVNNModel.columns
    debug_columns = AFVNNModel.debug_columns
    style = AFVNNModel.style

    def __init__(self, alarms: list[int], bad: dict[int, float] | None = None):
        self.alarms, self.bad, self.k = alarms, bad or {}, 0
        self.params = Params()

    def step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        k, self.k = self.k, self.k + 1
        out: dict[str, np.ndarray] = {}
        for j, c in enumerate((*self.columns, *self.debug_columns)):
            # Thirds and sevenths: floats whose decimal repr must round-trip exactly.
            out[c] = np.array([k / 3 + j / 7 - float(frames.mean()) / 255])
        for c in ("spike", "direction_ok", "spike_ok", "direction_block"):
            out[c] = np.array([k % 2], dtype=np.int64)
        out["alarm"] = np.array([self.alarms[k]], dtype=np.int64)
        if k in self.bad:
            out["medulla_sum"] = np.array([self.bad[k]])
        return out


def scripted_info(model: Any, frames: int) -> RunInfo:
    return RunInfo(source="scripted", fps=FPS, width=32, height=24, frame_count=frames,
                   model=model.name, params=model.params.to_dict(),
                   columns=("frame", "time_s", *model.columns),
                   debug_columns=model.debug_columns, version=afvnn_cli.__version__,
                   style=model.style)


def images(n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(1)
    return [rng.integers(0, 256, (24, 32), dtype=np.uint8) for _ in range(n)]


# Per-run fields that legitimately differ between two identical evaluations.
TIMING = ("seconds", "created", "jobs", "command")


def invoke_batch(*args: str) -> Result:
    return CliRunner().invoke(cli, ["batch", *args])


def write_labels_csv(path: Path, rows: list[tuple[str, Any, Any]]) -> Path:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["video", "start_frame", "end_frame", "notes"])
        for video, a, b in rows:
            w.writerow([video, a, b, "ignored, with a comma"])
    return path


def batch_folder(tmp_path: Path) -> Path:
    """approach.avi (labelled 40-50), nested/loom.AVI (labelled 30-39), still.avi (negative).

    The labels are ``tmp_path / "labels.csv"``.
    """
    d = tmp_path / "videos"
    (d / "nested").mkdir(parents=True)
    write_video(d / "approach.avi", ground_approach_frames(60, contact=50))
    write_video(d / "nested" / "loom.AVI", looming_frames(40))
    write_video(d / "still.avi", [np.full((128, 128), 120, np.uint8)] * 20)
    (d / "notes.txt").write_text("not a video")
    write_labels_csv(tmp_path / "labels.csv",
            [("approach.avi", 40, 50), ("loom.AVI", 30, 39), ("still.avi", "", "")])
    return d


def without_timing(doc: dict[str, Any]) -> dict[str, Any]:
    doc = {k: v for k, v in doc.items() if k not in TIMING}
    doc["videos"] = [{k: v for k, v in video.items() if k != "seconds"}
                     for video in doc["videos"]]
    return doc


def read_video(path: Path) -> tuple[list[np.ndarray], float]:
    """Every frame of ``path`` as OpenCV decodes it (BGR), and the container's fps."""
    cap = cv2.VideoCapture(str(path))
    fps = cap.get(cv2.CAP_PROP_FPS)
    frames = []
    while True:
        ok, image = cap.read()
        if not ok:
            break
        frames.append(image)
    cap.release()
    return frames, fps


def colour_strip(frames: Sequence[np.ndarray], colour: tuple[int, int, int]) -> list[np.ndarray]:
    """Gray ``frames`` as BGR with their left quarter painted ``colour`` (BGR), every frame."""
    out = []
    for f in frames:
        image = cv2.cvtColor(f, cv2.COLOR_GRAY2BGR)
        image[:, : f.shape[1] // 4] = colour
        out.append(image)
    return out


def strip_colour(image: np.ndarray) -> np.ndarray:
    """The median BGR of a patch of the :func:`colour_strip` quarter that no overlay covers.

    Mid-height (the frame text is at the top, the strip chart at the bottom), inside
    the alarm border; the median ignores the 1-pixel outline of a winning block.
    """
    h, w = image.shape[:2]
    patch = image[3 * h // 8: 5 * h // 8, 8: w // 4 - 4].reshape(-1, 3)
    return np.median(patch, axis=0)


# ROS 2 bags, built with mcap-ros2-support's writer (no ROS install).
_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_SEP = "=" * 80
_IMAGE_DEF = (
    "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n"
    f"uint32 step\nuint8[] data\n{_SEP}\nMSG: std_msgs/Header\n{_HEADER}{_SEP}\n"
    f"MSG: builtin_interfaces/Time\n{_TIME}")
_COMPRESSED_DEF = (
    f"std_msgs/Header header\nstring format\nuint8[] data\n{_SEP}\nMSG: std_msgs/Header\n"
    f"{_HEADER}{_SEP}\nMSG: builtin_interfaces/Time\n{_TIME}")
BAG_T0 = 1_700_000_000  # header stamps: seconds since the epoch
BAG_FPS = 20.0


def write_bag(path: Path, topics: dict[str, str], images: Sequence[np.ndarray] | None = None,
              fps: float = BAG_FPS) -> Path:
    """A bag with one topic per entry: topic -> 'mono8', 'rgb8', 'bgr8', 'jpeg' or 'png'.

    ``images`` (default: 50 :func:`ground_approach_frames`) are gray or BGR; ``rgb8``
    stores them reordered. Message ``k`` is stamped ``BAG_T0 + k / fps`` seconds.
    """
    from mcap_ros2.writer import Writer  # the [ros] extra: callers importorskip it

    with path.open("wb") as f:
        w = Writer(f)
        image = w.register_msgdef("sensor_msgs/msg/Image", _IMAGE_DEF)
        compressed = w.register_msgdef("sensor_msgs/msg/CompressedImage", _COMPRESSED_DEF)
        for k, g in enumerate(ground_approach_frames(50) if images is None else images):
            ns = round(k / fps * 1e9)
            header = {"stamp": {"sec": BAG_T0 + ns // 10**9, "nanosec": ns % 10**9},
                      "frame_id": "camera"}
            t = BAG_T0 * 10**9 + ns
            for topic, enc in topics.items():
                if enc in ("jpeg", "png"):
                    ok, data = cv2.imencode("." + ("jpg" if enc == "jpeg" else "png"), g)
                    assert ok
                    msg = {"header": header, "format": enc, "data": data.tobytes()}
                    w.write_message(topic, compressed, msg, log_time=t, publish_time=t)
                    continue
                bgr = g if g.ndim == 3 else np.dstack([g, g, g])
                img = {"mono8": g, "rgb8": bgr[:, :, ::-1], "bgr8": bgr}
                pixels = np.ascontiguousarray(img[enc])
                h, wd = pixels.shape[:2]
                msg = {"header": header, "height": h, "width": wd, "encoding": enc,
                       "is_bigendian": 0, "step": pixels.strides[0], "data": pixels.tobytes()}
                w.write_message(topic, image, msg, log_time=t, publish_time=t)
        w.finish()
    return path
