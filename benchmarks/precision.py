"""What ``precision: float32`` costs against float64 (docs/performance.md).

Runs both precisions over the stimulus suite (benchmarks/model_choices.py's clips)
and over the real clips when present, and counts every per-frame decision that
differs (spike, I_D, I_P, alarm), the collision regions that differ, and the
largest difference of the membrane potential:

    python benchmarks/precision.py [--real DIR] [--seeds 2]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from afvnn_cli.params import Params
from afvnn_cli.pipeline import run
from afvnn_cli.regions import regions_from_flags

sys.path.insert(0, str(Path(__file__).resolve().parent))
from model_choices import suite

DECISIONS = ("spike", "direction_ok", "spike_ok", "alarm")


def _run_frames(params: Params, frames: list[np.ndarray]) -> dict[str, np.ndarray]:
    from afvnn_cli.models.afvnn import AFVNNModel

    model = AFVNNModel(params)
    rows = [model.step(f[None]) for f in frames]
    return {k: np.array([r[k][0] for r in rows]) for k in rows[0]}


def compare(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> tuple[int, int, bool, float]:
    """(frames, differing decisions, regions equal, max |dY_lob|)."""
    diff = sum(int((a[k] != b[k]).sum()) for k in DECISIONS)
    same = regions_from_flags(a["alarm"]) == regions_from_flags(b["alarm"])
    dy = float(np.max(np.abs(a["membrane_potential"] - b["membrane_potential"])))
    return len(a["alarm"]), diff, same, dy


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parents[1]
    ap.add_argument("--real", type=Path, default=here.parent / "shared" / "data" / "real-clips")
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args(argv)
    p64, p32 = Params(precision="float64"), Params(precision="float32")
    rows = []
    for name, frames, _ in suite(args.seeds):
        rows.append((name, *compare(_run_frames(p64, frames), _run_frames(p32, frames))))
    if (args.real / "labels.csv").exists():
        for video in sorted(args.real.glob("*.mp4")) + sorted(args.real.glob("*.avi")):
            a, b = run(video, p64).table, run(video, p32).table
            rows.append((video.name, *compare({k: a[k].to_numpy() for k in a},
                                              {k: b[k].to_numpy() for k in b})))
    frames = sum(r[1] for r in rows)
    decisions = sum(r[2] for r in rows)
    print(f"{len(rows)} clips, {frames} frames: {decisions} of {frames * len(DECISIONS)} "
          f"decisions differ; regions differ in {sum(not r[3] for r in rows)} clips; "
          f"max |dY_lob| {max(r[4] for r in rows):.2e}")
    for name, _, diff, same, dy in rows:
        if diff or not same:
            print(f"  {name}: {diff} decisions differ, regions {'same' if same else 'DIFFER'}, "
                  f"max |dY_lob| {dy:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
