"""A camera flying at constant speed into a textured wall, which fills the view, scored
like the suite.

The wall is value noise of eleven octaves of equal contrast laid on it in world units,
so that its image has detail at every distance, as brick or foliage has. The image is
scaled by ``tau_0 / tau`` about the point the camera heads for, with contact 1/fps
after the last frame and the last 0.3 s labelled (``wall``), or heads for (0.3, 0.4) of
the frame (``wall_oblique``). The negatives are the same wall receding (the film played
backwards) and panned sideways at 3 px/frame. 320 x 240, 3 s, sensor noise of std 2,
mp4v. The table gives the frames from the first alarm to contact (``-``: none from 10
frames before the label up to contact; the scorer counts from there) and, for a
negative, whether it alarmed; one cell per frame rate, the seeds in order. About a
minute a configuration here (docs/model.md, ``ttc_surface_threshold``):

    python benchmarks/surface_approach.py [--out OUTDIR] [--fps 30 --fps 60] [--seed 1 ...]
                                          [--config "--params forward-camera" ...]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import cv2
import numpy as np
from independent_stimuli import scored_cells

W, H = 320, 240
LABELLED_S = 0.3
KINDS = {"wall": True, "wall_oblique": True, "wall_recede": False, "wall_pan": False}


def octaves(rng: np.random.Generator, extent: float) -> list[tuple[float, np.ndarray]]:
    """(cell size in world units, a random grid) for each octave, 64 down to 1/16."""
    grids = []
    for k in range(11):
        cell = 64.0 / 2 ** k
        n = min(int(extent / cell) + 3, 4096)  # the finest cover the middle only
        grids.append((cell, rng.standard_normal((n, n)).astype(np.float32)))
    return grids


def wall(grids: list[tuple[float, np.ndarray]], focus: tuple[float, float], scale: float,
         shift: float = 0.0) -> np.ndarray:
    """The wall's image scaled by ``scale`` about ``focus`` (pixels), shifted ``shift``."""
    xs = (np.arange(W, dtype=np.float32) - focus[0]) / scale + shift
    ys = (np.arange(H, dtype=np.float32) - focus[1]) / scale
    X, Y = np.meshgrid(xs, ys)
    out = np.zeros((H, W), np.float32)
    for cell, grid in grids:
        n = grid.shape[0]
        out += cv2.remap(grid, (X / cell + n / 2).astype(np.float32),
                         (Y / cell + n / 2).astype(np.float32), cv2.INTER_CUBIC,
                         borderMode=cv2.BORDER_REFLECT)
    return out


def render(out: Path, rates: list[float], seeds: list[int], seconds: float = 3.0) -> None:
    """Every kind at every rate and seed into ``out`` as mp4v, with ``labels.csv``."""
    out.mkdir(parents=True, exist_ok=True)
    rows = [["video", "start_frame", "end_frame"]]
    for kind, positive in KINDS.items():
        for fps in rates:
            for seed in seeds:
                rng = np.random.default_rng([seed, round(fps)])
                grids = octaves(rng, 2 * W)
                first = wall(grids, (W / 2, H / 2), 1.0)
                mean, std = float(first.mean()), float(first.std())
                n = round(seconds * fps)
                tau0 = n / fps  # at frame 0: contact 1/fps after the last frame
                focus = (0.3 * W, 0.4 * H) if kind == "wall_oblique" else (W / 2, H / 2)
                file = f"{kind}__{fps:g}fps__s{seed}.mp4"
                writer = cv2.VideoWriter(str(out / file), cv2.VideoWriter_fourcc(*"mp4v"),
                                         fps, (W, H), isColor=False)
                for i in range(n):
                    j = n - 1 - i if kind == "wall_recede" else i
                    scale = 1.0 if kind == "wall_pan" else tau0 / (tau0 - j / fps)
                    image = wall(grids, focus, scale, 3.0 * i if kind == "wall_pan" else 0.0)
                    image = 128 + 40 * (image - mean) / std + rng.normal(0, 2.0, image.shape)
                    writer.write(np.clip(np.rint(image), 0, 255).astype(np.uint8))
                writer.release()
                last = n - 1
                rows.append([file, str(last - round(LABELLED_S * fps)), str(last)] if positive
                            else [file, "", ""])
    with open(out / "labels.csv", "w", newline="") as fh:
        csv.writer(fh).writerows(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/afvnn-surface"))
    parser.add_argument("--fps", type=float, action="append", help="default: 30 and 60")
    parser.add_argument("--seed", type=int, action="append", help="default: 1, 2 and 3")
    parser.add_argument("--config", action="append",
                        help="batch options of a configuration (repeatable; default: "
                        "--params forward-camera, the same with --set "
                        "ttc_surface_threshold=0.8, --params table1 and --model lgmd)")
    args = parser.parse_args()
    rates, seeds = args.fps or [30.0, 60.0], args.seed or [1, 2, 3]
    configs = args.config or [
        "--params forward-camera", "--params forward-camera --set ttc_surface_threshold=0.8",
        "--params table1", "--model lgmd"]
    render(args.out, rates, seeds)
    tables = scored_cells(args.out, configs)
    print("| clip | collision? | " + " | ".join(f"`{c}`" for c in configs) + " |")
    print("|---|---|" + "---|" * len(configs))
    for kind, positive in KINDS.items():
        row = [" / ".join(", ".join(t[(kind, f"{fps:g}fps")]) for fps in rates) for t in tables]
        print(f"| {kind} | {'yes' if positive else 'no'} | " + " | ".join(row) + " |")
    print(f"\n(cells: {' / '.join(f'{fps:g} fps' for fps in rates)}, seeds {seeds})")


if __name__ == "__main__":
    main()
