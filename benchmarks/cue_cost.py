"""What `forward-camera`'s cues cost per frame, against the paper's table, side by side.

The AFVNN model alone (no decoding) steps the same 300 random 128x128 frames, one stream,
with ``table1``, with ``forward-camera`` without its block cue (``ttc_local_threshold: 0``)
and with it, at 30 fps, and ``forward-camera`` told 15 fps (below ``retina_pool_below_fps``,
so on a 64x64 retina), interleaved over ``--repeats`` rounds so that the machine's load
falls on all four alike. Prints the median milliseconds per frame and the ratios to ``table1``::

    python benchmarks/cue_cost.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import numpy as np

from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import Params, load_params


def per_frame(params: Params, fps: float, frames: np.ndarray) -> float:
    """Seconds per frame of a fresh model stepping ``frames`` ``(n, 1, H, W)`` at ``fps``."""
    model = AFVNNModel(params)
    model.set_frame_rate(fps)
    start = time.perf_counter()
    for frame in frames:
        model.step(frame)
    return (time.perf_counter() - start) / len(frames)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    frames = np.random.default_rng(0).integers(0, 256, (300, 1, 128, 128), dtype=np.uint8)
    shipped = load_params("forward-camera")
    configs = {"table1": (load_params("table1"), 30.0),
               "forward-camera, no block cue": (replace(shipped, ttc_local_threshold=0.0), 30.0),
               "forward-camera": (shipped, 30.0),
               "forward-camera at 15 fps (64x64 retina)": (shipped, 15.0)}
    times: dict[str, list[float]] = {name: [] for name in configs}
    for _ in range(args.repeats):
        for name, (params, fps) in configs.items():
            times[name].append(per_frame(params, fps, frames))
    base = statistics.median(times["table1"])
    print("| configuration | ms per frame (median) | x table1 |")
    print("|---|---|---|")
    for name, values in times.items():
        median = statistics.median(values)
        print(f"| {name} | {median * 1e3:.3f} | {median / base:.2f} |")


if __name__ == "__main__":
    main()
