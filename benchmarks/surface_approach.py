"""A camera flying at constant speed into a textured wall, which fills the view, scored
like the suite.

The clips are ``afvnn synth``'s ``wall`` suite (``afvnn_cli/synth/wall.py``): value noise
of eleven octaves of equal contrast laid on the wall, scaled by ``t_c / tau`` about the
point the camera heads for, the centre (``wall``) or (0.3, 0.4) of the frame
(``wall_oblique``), contact at 2.7 s of 3 s and its last 0.3 s labelled. The negatives
are the same wall receding and panned sideways at 0.375 of the side a second. 320 x 240,
sensor noise of std 2, mp4v, each suite seed at each rate. The table gives the frames
from the first alarm to contact (``-``: none from 10 frames before the label up to
contact; the scorer counts from there, so 18 frames at 30 fps and 27 at 60 are the most
a cell shows) and, for a negative, whether it alarmed; one cell per frame rate, the seeds
in order. Under two minutes for the four default configurations here (docs/evaluation.md,
*A surface that fills the view*; docs/model.md, ``ttc_surface_threshold``):

    python benchmarks/surface_approach.py [--out OUTDIR] [--fps 30 --fps 60] [--seed 1 ...]
                                          [--config "--params forward-camera" ...]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from independent_stimuli import scored_cells

from afvnn_cli.synth.registry import render as render_clip
from afvnn_cli.synth.suite import suite
from afvnn_cli.synth.writer import write_video

KINDS = {"wall": True, "wall_oblique": True, "wall_recede": False, "wall_pan": False}


def render(out: Path, rates: list[float], seeds: list[int]) -> None:
    """The wall suite at every rate and seed into ``out`` as ``KIND__RATE__sSEED.mp4``,
    with ``labels.csv``."""
    out.mkdir(parents=True, exist_ok=True)
    rows = [["video", "start_frame", "end_frame"]]
    for fps in rates:
        for e in suite("wall", fps):
            kind = e.stem.rsplit("_", 1)[0]
            for seed in seeds:
                frames, regions = render_clip(e.scenario, size=e.size, frames=e.frames,
                                              fps=e.fps, seed=seed, **e.params)
                file = f"{kind}__{fps:g}fps__s{seed}.mp4"
                write_video(out / file, frames, e.fps, e.size)
                rows += [[file, str(a), str(b)] for a, b in regions] or [[file, "", ""]]
    with open(out / "labels.csv", "w", newline="") as fh:
        csv.writer(fh).writerows(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/afvnn-surface"))
    parser.add_argument("--fps", type=float, action="append", help="default: 30 and 60")
    parser.add_argument("--seed", type=int, action="append", help="default: 1, 2 and 3")
    parser.add_argument("--config", action="append",
                        help="batch options of a configuration (repeatable; default: "
                        "--params forward-camera, the same without the surface cue, "
                        "--params table1 and --model lgmd)")
    args = parser.parse_args()
    rates, seeds = args.fps or [30.0, 60.0], args.seed or [1, 2, 3]
    configs = args.config or [
        "--params forward-camera", "--params forward-camera --set ttc_surface_threshold=0",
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
