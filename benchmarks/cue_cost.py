"""What `forward-camera`'s cues cost per frame, against the paper's table, side by side.

The AFVNN model alone (no decoding) steps the same 300 random 128x128 frames, one stream,
with ``table1``, with ``forward-camera`` without its block cue (``ttc_local_threshold: 0``)
and with it, interleaved over ``--repeats`` rounds so that the machine's load falls on
all three alike. Prints the median milliseconds per frame and the ratios to ``table1``::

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


def per_frame(params: Params, frames: np.ndarray) -> float:
    """Seconds per frame of a fresh model stepping ``frames`` ``(n, 1, H, W)`` at 30 fps."""
    model = AFVNNModel(params)
    model.set_frame_rate(30.0)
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
    configs = {"table1": load_params("table1"),
               "forward-camera, no block cue": replace(shipped, ttc_local_threshold=0.0),
               "forward-camera": shipped}
    times: dict[str, list[float]] = {name: [] for name in configs}
    for _ in range(args.repeats):
        for name, params in configs.items():
            times[name].append(per_frame(params, frames))
    base = statistics.median(times["table1"])
    print("| configuration | ms per frame (median) | x table1 |")
    print("|---|---|---|")
    for name, values in times.items():
        median = statistics.median(values)
        print(f"| {name} | {median * 1e3:.3f} | {median / base:.2f} |")


if __name__ == "__main__":
    main()
