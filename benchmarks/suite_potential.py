"""When the membrane potential rises and the spikes come, relative to contact.

Usage::

    python benchmarks/suite_potential.py DIR      # DIR from afvnn synth DIR --suite approach

For every approach in ``DIR/labels.csv`` it runs the default AFVNN (the paper's
configuration) and prints, relative to the contact frame (the region's end):

- *rise*: the first frame of the last run of frames above ``median + 5·std`` of the
  potential over the clip's quiet part (frames before ``start − 20``, at least 10)
  that reaches contact; ``none`` when the potential is not above it at contact;
- *spikes*: the spike frames from 10 frames before the region to contact (more than
  six: their number and the first);
- *alarm*: the first alarmed frame from then on (``none`` if none up to contact + 5).
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import numpy as np

import afvnn_cli
from afvnn_cli.labels import read_labels

SIGMAS = 5.0


def rise(potential: np.ndarray, start: int, end: int) -> str:
    quiet = potential[: max(10, start - 20)]
    above = potential[: end + 1] > np.median(quiet) + SIGMAS * quiet.std()
    if not above[end]:
        return "none"
    f = end
    while f > 0 and above[f - 1]:
        f -= 1
    return f"{f - end:+d}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    folder = ap.parse_args().folder
    labels = read_labels(folder / "labels.csv")
    print("| clip | region | rise | spikes | alarm |")
    print("|---|---|---|---|---|")
    for video in sorted(v for v, regions in labels.items() if regions):
        (start, end), = labels[video]
        df = afvnn_cli.detect(folder / video)
        spikes = np.nonzero(df["spike"].to_numpy()[: end + 1])[0]
        near = [f"{s - end:+d}" for s in spikes if s >= start - 10]
        if len(near) > 6:  # many spikes: say how many and from when
            near = [f"{len(near)} from {near[0]}"]
        alarms = [f for f in np.nonzero(df["alarm"].to_numpy())[0] if start - 10 <= f <= end + 5]
        alarm = f"{alarms[0] - end:+d}" if alarms else "none"
        name = re.sub(r"\.\w+$", "", video)
        up = rise(df["membrane_potential"].to_numpy(), start, end)
        print(f"| `{name}` | {start}–{end} | {up} | {' '.join(near) or '-'} | {alarm} |")


if __name__ == "__main__":
    main()
