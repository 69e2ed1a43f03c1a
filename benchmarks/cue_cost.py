"""What `forward-camera`'s cues cost per frame, against the paper's table, side by side.

The AFVNN model alone (no decoding) steps the same 300 random 128x128 frames, one stream,
with ``table1``, with ``forward-camera`` without its block cue (``ttc_local_threshold: 0``),
without its cut gate (``ttc_cut_gate: 0``), without its leaving gate (``ttc_leaving_gate:
0``), without its entering gate (``ttc_entering_gate: 0``), without its falling gate
(``ttc_falling_gate: false``), without its coarse blocks (``ttc_coarse_blocks: false``),
without its surface cue (``ttc_surface_threshold: 0``), without its patch cue
(``ttc_patch_threshold: 0``, on since round 27), and as shipped, at 30 fps, and
``forward-camera`` told 15 fps (below ``retina_pool_below_fps``, so on a 64x64 retina). Then
``forward-camera`` on the frames each shown twice at 30 fps (15 fps content: pooled once
its step rate is known, ``retina_pool_rate: steps``), and on 300 frames of a still,
noiseless view, where that rate never comes and the pooled twin runs throughout, beside
``retina_pool_rate: fps`` on the same view. All interleaved over
``--repeats`` rounds so that the machine's load falls on all alike. Prints the median
milliseconds per frame and the ratios to ``table1``::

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
    doubled = frames[np.arange(len(frames)) // 2]
    still = np.full_like(frames, 128)
    shipped = load_params("forward-camera")
    configs = {"table1": (load_params("table1"), 30.0, frames),
               "forward-camera, no block cue": (replace(shipped, ttc_local_threshold=0.0), 30.0,
                                                frames),
               "forward-camera, no cut gate": (replace(shipped, ttc_cut_gate=0.0), 30.0, frames),
               "forward-camera, no leaving gate": (replace(shipped, ttc_leaving_gate=0.0), 30.0,
                                                   frames),
               "forward-camera, no entering gate": (replace(shipped, ttc_entering_gate=0.0),
                                                    30.0, frames),
               "forward-camera, no falling gate": (replace(shipped, ttc_falling_gate=False),
                                                   30.0, frames),
               "forward-camera, no coarse blocks": (replace(shipped, ttc_coarse_blocks=False),
                                                    30.0, frames),
               "forward-camera, no surface cue": (replace(shipped, ttc_surface_threshold=0.0),
                                                  30.0, frames),
               "forward-camera, no patch cue": (replace(shipped, ttc_patch_threshold=0.0),
                                                30.0, frames),
               "forward-camera": (shipped, 30.0, frames),
               "forward-camera at 15 fps (64x64 retina)": (shipped, 15.0, frames),
               "forward-camera, 15 fps content in 30 fps": (shipped, 30.0, doubled),
               "forward-camera, still view (twin throughout)": (shipped, 30.0, still),
               "forward-camera, still view, retina_pool_rate fps": (
                   replace(shipped, retina_pool_rate="fps"), 30.0, still)}
    times: dict[str, list[float]] = {name: [] for name in configs}
    for _ in range(args.repeats):
        for name, (params, fps, stream) in configs.items():
            times[name].append(per_frame(params, fps, stream))
    base = statistics.median(times["table1"])
    print("| configuration | ms per frame (median) | x table1 |")
    print("|---|---|---|")
    for name, values in times.items():
        median = statistics.median(values)
        print(f"| {name} | {median * 1e3:.3f} | {median / base:.2f} |")


if __name__ == "__main__":
    main()
