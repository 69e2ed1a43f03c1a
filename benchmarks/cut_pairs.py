"""Cuts between shots: the real clips joined in pairs, as compilations and edited footage are.

Each of the 12 real negatives (``../shared/data/real-clips``, research use only: the joined
copies go to OUTDIR, never into the repository) is followed by the next negative, and by
one of the 12 collisions, with a hard cut between them: 24 clips, every frame resized to
432 x 240 and written as mp4v at the second clip's rate, labels shifted by the first
clip's length. Each configuration is scored by ``afvnn batch --tolerance 10``: the
negative pairs alarmed, the collisions hit (``(n)``: at least 3 frames before contact), and
the cuts followed by an alarm that begins within 0.5 s of them. About 2 min here::

    python benchmarks/cut_pairs.py [--real DIR] [--out OUTDIR] [--config "..." ...]
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import cv2
import numpy as np
from hits import real_clip_parser, scored

SIZE = (432, 240)
#: An alarm that begins this long after a cut counts as the cut's (seconds).
AFTER_CUT_S = 0.5


def _frames(path: Path) -> tuple[list[np.ndarray], float]:
    cap = cv2.VideoCapture(str(path))
    fps, frames = cap.get(cv2.CAP_PROP_FPS), []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(cv2.resize(frame, SIZE, interpolation=cv2.INTER_AREA))
    cap.release()
    return frames, fps


def render(real: Path, out: Path) -> dict[str, tuple[int, float]]:
    """The 24 joined clips and their labels into ``out``; name -> (cut frame, fps)."""
    out.mkdir(parents=True, exist_ok=True)
    with open(real / "labels.csv", newline="") as fh:
        rows = {row["video"]: row for row in csv.DictReader(fh)}
    negatives = sorted(v for v, r in rows.items() if not r["start_frame"])
    positives = sorted(v for v, r in rows.items() if r["start_frame"])
    pairs = [(f"cut_nn{i:02d}.mp4", n, negatives[(i + 1) % len(negatives)])
             for i, n in enumerate(negatives)]
    pairs += [(f"cut_np{i:02d}.mp4", negatives[i % len(negatives)], p)
              for i, p in enumerate(positives)]
    cuts, labels = {}, [("video", "start_frame", "end_frame")]
    for name, first, second in pairs:
        head, _ = _frames(real / first)
        tail, fps = _frames(real / second)
        writer = cv2.VideoWriter(str(out / name), cv2.VideoWriter_fourcc(*"mp4v"), fps, SIZE)
        for frame in head + tail:
            writer.write(frame)
        writer.release()
        row = rows[second]
        start, end = ((str(len(head) + int(row["start_frame"])),
                       str(len(head) + int(row["end_frame"]))) if row["start_frame"]
                      else ("", ""))
        labels.append((name, start, end))
        cuts[name] = (len(head), fps)
    with open(out / "labels.csv", "w", newline="") as fh:
        csv.writer(fh).writerows(labels)
    return cuts


def score(folder: Path, config: str, report: Path, cuts: dict[str, tuple[int, float]]) -> str:
    counted = scored(folder, config, report)
    after = 0
    for video in json.loads(report.read_text())["videos"]:
        (model,) = video["models"].values()
        cut, fps = cuts[video["name"]]
        after += any(cut <= start < cut + AFTER_CUT_S * fps for start, _ in model["detected"])
    return f"{counted} | {after}/{len(cuts)}"


def main() -> None:
    args = real_clip_parser(__doc__, Path("/tmp/afvnn-cut-pairs"),
                            "--params forward-camera, with and without its cut gate").parse_args()
    if not (args.real / "labels.csv").is_file():
        sys.exit(f"no real clips at {args.real} (give --real DIR)")
    configs = args.config or ["--params forward-camera",
                              "--params forward-camera --set ttc_cut_gate=0"]
    cuts = render(args.real, args.out)
    print("| configuration | hits (>= 3 f) at pairs of negatives alarmed | cuts alarmed "
          "within 0.5 s |")
    print("|---|---|---|")
    for i, config in enumerate(configs):
        print(f"| `{config}` | {score(args.out, config, args.out / f'cuts.{i}.json', cuts)} |",
              flush=True)


if __name__ == "__main__":
    main()
