"""First alarm relative to contact, per clip, from ``afvnn batch --json`` results.

Usage::

    python benchmarks/suite_alarms.py default=r.json:afvnn,lgmd doe=r_doe.json:afvnn

Prints a markdown table (the one in ``docs/stimuli.md``): one row per clip, one column
per results file and model (``:MODELS``, default ``afvnn``). For an approach the cell
is the first alarmed frame from 10 frames before the labelled region on, minus the
contact frame (the region's end):
``-3`` is three frames before contact, ``+1`` one after, ``none`` no alarm from then on;
``*`` marks an alarm earlier in the clip. For a negative it is the first alarmed
frame and the number of alarmed frames, or ``-`` when it never alarms.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

WINDOW = 10
"""Frames before the labelled region from which an alarm counts (issue 14's hit window)."""


def cell(truth: list[list[int]], detected: list[list[int]]) -> str:
    alarms = [f for a, b in detected for f in range(a, b + 1)]
    if not truth:
        return f"{alarms[0]} ({len(alarms)})" if alarms else "-"
    start, end = truth[0]
    late = [f for f in alarms if f >= start - WINDOW]
    early = "*" if len(late) < len(alarms) else ""
    if not late:
        return "none" + early
    return f"{late[0] - end:+d}{early}"


def order(name: str) -> tuple[str, float]:
    m = re.fullmatch(r"(.*)_(\d+)fps\.\w+", name)
    return (m.group(1), float(m.group(2))) if m else (name, 0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="+", metavar="NAME=FILE[:MODELS]")
    args = ap.parse_args()
    columns = []  # (heading, {video: result}, model)
    for item in args.results:
        name, _, rest = item.partition("=")
        path, _, models = rest.partition(":")
        results = json.loads(Path(path).read_text(encoding="utf-8"))
        by_name = {v["name"]: v for v in results["videos"]}
        columns += [(f"{m} {name}", by_name, m) for m in (models or "afvnn").split(",")]
    videos = columns[0][1]
    print("| clip | region | " + " | ".join(c[0] for c in columns) + " |")
    print("|---|---|" + "---|" * len(columns))
    for video in sorted(videos, key=order):
        truth = videos[video]["truth"]
        region = f"{truth[0][0]}–{truth[0][1]}" if truth else "negative"
        cells = [cell(truth, by_name[video]["models"][m]["detected"])
                 for _, by_name, m in columns]
        print(f"| `{video}` | {region} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
