"""What ``--video`` costs, and that keeping the input's colour costs nothing when it is off.

    python benchmarks/video_cost.py [--clip VIDEO] [--repeats N]

On one colour video (default: a real clip when present, else a tinted synthetic
640x360 approach), as ``afvnn detect`` runs it (``pipeline.run_models``, decode
ahead), the variants interleaved, median wall and CPU time of each (CPU: every
thread of the process, decoder and encoder included; less disturbed by a loaded
machine):

- ``detect``: no output; frames are converted to gray as decoded, no colour kept;
- ``colour kept``: a sink that asks for the input (``wants_source``) and does
  nothing: the cost of keeping each frame's BGR image for ``--video``;
- ``--video .mp4`` / ``.webm`` / ``.avi``: the annotated video, by codec.

It checks on the way that the model's outputs are the same with and without
the video (the CSV bytes equal).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from afvnn_cli.models import make_model
from afvnn_cli.pipeline import run_models
from afvnn_cli.synth import render
from afvnn_cli.writers.csv_writer import CSVWriter
from afvnn_cli.writers.video_writer import AnnotatedVideo

REAL = (Path(__file__).resolve().parents[2] / "shared" / "data" / "real-clips"
        / "pos_ens_balloon_headon.mp4")


class KeepsColour:
    """A sink that asks for the input frames and drops them."""

    wants_source = True

    def open(self, info: Any) -> None: ...
    def write(self, record: dict[str, Any], frame: Any = None) -> None: ...
    def close(self, partial: bool = False) -> None: ...
    def abort(self) -> None: ...


def synthetic(path: Path) -> Path:
    """A 300-frame 640x360 approach, tinted so that its three channels differ."""
    frames, _ = render("ground-approach", size=(640, 360), frames=300, seed=0)
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (640, 360))
    for f in frames:
        out.write((np.dstack([f, f, f]) * np.array([0.6, 0.9, 1.0])).astype(np.uint8))
    out.release()
    return path


def timed(variants: dict[str, Callable[[], Any]], repeats: int) -> dict[str, tuple[float, float]]:
    """Median (wall, CPU) seconds of each variant, the variants run in turn per repeat."""
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in variants}
    for _ in range(repeats):
        for name, fn in variants.items():
            wall, cpu = time.perf_counter(), time.process_time()
            fn()
            times[name].append((time.perf_counter() - wall, time.process_time() - cpu))
    return {name: (statistics.median(t[0] for t in ts), statistics.median(t[1] for t in ts))
            for name, ts in times.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clip", type=Path, help="a colour video (default: see above)")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="afvnn-video-") as name:
        tmp = Path(name)
        clip = args.clip or (REAL if REAL.exists() else synthetic(tmp / "tinted.mp4"))

        def detect(*sinks: Any) -> Any:
            return lambda: run_models(clip, [make_model("afvnn")], [list(sinks)])

        def video(suffix: str) -> Any:
            return lambda: run_models(clip, [make_model("afvnn")], [[AnnotatedVideo(
                tmp / f"v{suffix}", ["afvnn"]).sink("afvnn")]])

        run_models(clip, [make_model("afvnn")], [[CSVWriter(tmp / "plain.csv")]])
        [result] = run_models(clip, [make_model("afvnn")], [[
            CSVWriter(tmp / "annotated.csv"),
            AnnotatedVideo(tmp / "v.webm", ["afvnn"]).sink("afvnn")]])
        same = (tmp / "plain.csv").read_bytes() == (tmp / "annotated.csv").read_bytes()
        times = timed({"detect": detect(), "colour kept": detect(KeepsColour()),
                             "--video .mp4": video(".mp4"), "--video .webm": video(".webm"),
                             "--video .avi": video(".avi")}, args.repeats)
    info = result.info
    print(f"{info.source}: {result.frames} frames, {info.width}x{info.height}; "
          f"median of {args.repeats}, interleaved; CSV equal with and without --video: {same}")
    print("| variant | wall s | frames/s | CPU s | CPU / detect |\n|---|---:|---:|---:|---:|")
    base = times["detect"][1]
    for key, (wall, cpu) in times.items():
        print(f"| {key} | {wall:.3f} | {result.frames / wall:.0f} | {cpu:.3f} | "
              f"{cpu / base:.2f} |")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
