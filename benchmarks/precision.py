"""What ``precision: float32`` costs against float64 (docs/performance.md), per model.

Runs both precisions of a model over the stimulus suite (benchmarks/model_choices.py's
clips) and over the real clips when present (decoded once into a frame cache), and
counts every per-frame decision that differs (AFVNN: spike, I_D, I_P, alarm; LGMD:
raw spike, FFI, spike, alarm), the collision regions that differ, and the largest
difference of the membrane potential (Y_lob; LGMD: kappa):

    python benchmarks/precision.py [--model afvnn|lgmd] [--real DIR] [--seeds 2]
                                   [--cache DIR]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from afvnn_cli.batch import find_videos
from afvnn_cli.frame_cache import load_frames
from afvnn_cli.models import make_model, model_class
from afvnn_cli.regions import regions_from_flags

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model_choices import suite

DECISIONS = {"afvnn": ("spike", "direction_ok", "spike_ok", "alarm"),
             "lgmd": ("raw_spike", "ffi", "spike", "alarm")}


def _run_frames(model_name: str, params: object, frames: Iterable[np.ndarray]
                ) -> dict[str, np.ndarray]:
    model = make_model(model_name, params)
    rows = [model.step(f[None]) for f in frames]
    return {k: np.array([r[k][0] for r in rows]) for k in rows[0]}


def compare(a: dict[str, np.ndarray], b: dict[str, np.ndarray],
            decisions: tuple[str, ...]) -> tuple[int, int, bool, float]:
    """(frames, differing decisions, regions equal, max |d membrane potential|)."""
    diff = sum(int((a[k] != b[k]).sum()) for k in decisions)
    same = regions_from_flags(a["alarm"]) == regions_from_flags(b["alarm"])
    dy = float(np.max(np.abs(a["membrane_potential"] - b["membrane_potential"])))
    return len(a["alarm"]), diff, same, dy


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parents[1]
    ap.add_argument("--model", choices=tuple(DECISIONS), default="afvnn")
    ap.add_argument("--real", type=Path, default=here.parent / "shared" / "data" / "real-clips")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--cache", type=Path, help="frame cache of the real clips (default: a "
                    "temporary folder)")
    args = ap.parse_args(argv)
    table = model_class(args.model).table
    p64, p32 = table(precision="float64"), table(precision="float32")
    decisions = DECISIONS[args.model]

    def both(frames: list[np.ndarray] | np.ndarray) -> tuple[int, int, bool, float]:
        return compare(_run_frames(args.model, p64, frames),
                       _run_frames(args.model, p32, frames), decisions)

    rows = [(name, *both(frames)) for name, frames, _ in suite(args.seeds)]
    if (args.real / "labels.csv").exists():
        with tempfile.TemporaryDirectory(prefix="afvnn-frames-") as tmp:
            cache = args.cache or Path(tmp)
            for video in find_videos(args.real):
                size = (p64.width, p64.height)
                rows.append((video.name, *both(load_frames(video, size=size,
                                                           cache_dir=cache).frames)))
    frames = sum(r[1] for r in rows)
    differ = sum(r[2] for r in rows)
    print(f"{args.model}: {len(rows)} clips, {frames} frames: {differ} of "
          f"{frames * len(decisions)} decisions differ; regions differ in "
          f"{sum(not r[3] for r in rows)} clips; max |d membrane potential| "
          f"{max(r[4] for r in rows):.2e}")
    for name, _, diff, same, dy in rows:
        if diff or not same:
            print(f"  {name}: {diff} decisions differ, regions {'same' if same else 'DIFFER'}, "
                  f"max |d membrane potential| {dy:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
