"""Hits, early hits and alarmed negatives in an ``afvnn batch --json`` report.

Scored as docs/evaluation.md scores a configuration: a collision is hit when an alarm
comes from ``--tolerance`` frames before its labelled region up to contact; ``(n)``
counts the hits at least 3 frames before contact; a negative is alarmed when any alarm
fires. Prints the line, then the clips that fall short of that::

    python benchmarks/hits.py REPORT.json [LABEL]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import NamedTuple


class Tally(NamedTuple):
    hits: int
    early: int
    positives: int
    alarmed: int
    negatives: int
    short: list[str]

    def __str__(self) -> str:
        return f"{self.hits}/{self.positives} ({self.early}) at {self.alarmed}/{self.negatives}"


def tally(report: Path) -> Tally:
    """Count the report's single model over its clips; ``short``: below 3 frames, or alarmed."""
    hits = early = alarmed = positives = negatives = 0
    short = []
    for video in json.loads(report.read_text())["videos"]:
        (model,) = video["models"].values()
        metrics = model["metrics"]
        if video["truth"]:
            positives += 1
            latency = metrics["regions"][0]["latency_frames"]
            hits += latency is not None
            early += latency is not None and latency >= 3
            if latency is None or latency < 3:
                short.append(f"{video['name']}:{'missed' if latency is None else latency}")
        else:
            negatives += 1
            alarmed += bool(metrics["alarmed"])
            if metrics["alarmed"]:
                short.append(f"{video['name']}:alarmed")
    return Tally(hits, early, positives, alarmed, negatives, sorted(short))


if __name__ == "__main__":
    result = tally(Path(sys.argv[1]))
    label = sys.argv[2] if len(sys.argv) > 2 else sys.argv[1]
    print(f"{label}: {result}")
    print("   short:", " ".join(result.short) or "none")
