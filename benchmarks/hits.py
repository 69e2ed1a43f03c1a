"""Hits, early hits and alarmed negatives in an ``afvnn batch --json`` report.

Scored as docs/evaluation.md scores a configuration: a collision is hit when an alarm
comes from ``--tolerance`` frames before its labelled region up to contact; ``(n)``
counts the hits at least 3 frames before contact; a negative is alarmed when any alarm
fires. Prints the line, then the clips that fall short of that::

    python benchmarks/hits.py REPORT.json [LABEL]

Also what the benchmarks over derived copies of the real clips share: their arguments and
the batch run that scores a folder.
"""

from __future__ import annotations

import argparse
import json
import shlex
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

#: The shared real clips, beside the repository (research use only: never copied into it).
REAL_CLIPS = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "real-clips"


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


def scored(folder: Path, config: str, report: Path) -> Tally:
    """``afvnn batch --tolerance 10`` of ``folder`` (its ``labels.csv``) with the batch
    options ``config``, its JSON written to ``report``, counted."""
    subprocess.run([sys.executable, "-m", "afvnn_cli", "batch", str(folder), "--labels",
                    str(folder / "labels.csv"), *shlex.split(config), "--tolerance", "10",
                    "--quiet", "--json", str(report)], check=True, stdout=subprocess.DEVNULL)
    return tally(report)


def real_clip_parser(doc: str, out: Path, configs: str) -> argparse.ArgumentParser:
    """``--real``, ``--out`` (default ``out``) and repeatable ``--config`` (``configs``: the
    default's description), after a benchmark's docstring ``doc``."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--real", type=Path, default=REAL_CLIPS)
    parser.add_argument("--out", type=Path, default=out)
    parser.add_argument("--config", action="append",
                        help=f"batch options of a configuration (repeatable; default: {configs})")
    return parser


if __name__ == "__main__":
    result = tally(Path(sys.argv[1]))
    label = sys.argv[2] if len(sys.argv) > 2 else sys.argv[1]
    print(f"{label}: {result}")
    print("   short:", " ".join(result.short) or "none")
