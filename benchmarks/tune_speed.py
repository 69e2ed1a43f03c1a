"""Seconds per trial of ``afvnn tune`` on the real clips, for AFVNN and LGMD, side by side.

    python benchmarks/tune_speed.py [--clips DIR] [--trials N] [--cache DIR]

A trial is what ``afvnn tune`` does per trial: one parameter table run over every
clip (frames already in memory) and scored. The settings are drawn from the
default search space (seeded), the same for every variant; the variants (model x
jobs) are interleaved so that load from other processes hits them alike, and
each figure is the median over the trials, in wall-clock and parent CPU seconds.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import time
from pathlib import Path

from afvnn_cli.models import model_class
from afvnn_cli.params import ParamError
from afvnn_cli.tuning.clips import load_clips, pair_sources, plan_clips
from afvnn_cli.tuning.evaluator import Evaluator
from afvnn_cli.tuning.space import Dimension, build_space

REAL_CLIPS = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real-clips"


def draw(dim: Dimension, rng: random.Random) -> object:
    if dim.kind == "choice":
        return rng.choice(dim.choices)
    if dim.kind == "int":
        return rng.randint(int(dim.low), int(dim.high))  # type: ignore[arg-type]
    return rng.uniform(dim.low, dim.high)  # type: ignore[arg-type]


def settings(model: str, n: int, seed: int) -> list[object]:
    """``n`` valid tables drawn at random from the model's default search space."""
    cls = model_class(model).table
    space = build_space(model, cls, cls())
    rng, out = random.Random(seed), []
    while len(out) < n:
        try:
            out.append(space.table(cls(), {d.key: draw(d, rng) for d in space.dims}))
        except ParamError:
            continue
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clips", type=Path, default=REAL_CLIPS)
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--cache", help="frame-cache folder (default: decode into memory)")
    args = ap.parse_args()
    planned = plan_clips(pair_sources([str(args.clips)], []), print)
    t0 = time.perf_counter()
    clips = load_clips(planned, (128, 128), 2, print, args.cache)
    frames = sum(len(c.frames) for c in clips)
    print(f"{len(clips)} clips, {frames} frames, loaded in {time.perf_counter() - t0:.1f} s "
          f"({'cache ' + args.cache if args.cache else 'decoded'}); {os.cpu_count()} CPUs, "
          f"load {os.getloadavg()[0]:.1f}")
    every = list(range(len(clips)))
    variants = [(m, j) for m in ("afvnn", "lgmd") for j in (1, 2)]
    tables = {m: settings(m, args.trials, seed=1) for m in ("afvnn", "lgmd")}
    wall: dict[tuple[str, int], list[float]] = {v: [] for v in variants}
    evaluators = {v: Evaluator(clips, v[0], 10, v[1]) for v in variants}
    try:
        for i in range(args.trials):
            for v in variants:
                t = time.perf_counter()
                evaluators[v].scores(tables[v[0]][i], every)
                wall[v].append(time.perf_counter() - t)
    finally:
        for e in evaluators.values():
            e.close()
    print("| model | --jobs | s per trial (median) | min | max | frames/s |")
    print("|---|---:|---:|---:|---:|---:|")
    for (m, j), times in wall.items():
        med = statistics.median(times)
        print(f"| {m} | {j} | {med:.2f} | {min(times):.2f} | {max(times):.2f} | "
              f"{frames / med:,.0f} |")


if __name__ == "__main__":
    main()
