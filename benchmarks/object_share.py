"""How much of the medulla's summed output the approaching object holds, before contact.

The time-to-contact cue reads the growth of the *whole view's* sum M. Where something
else moves too (a street flowing past a moving camera, a shaking camera), that sum is
the object's share plus a background that does not grow, and the cue's estimate is
diluted: with a stationary background it reads about the true time to contact divided
by the object's share. This script measures that share on the stimulus suite's
approaches, to tell a clip the cue cannot warn from one it warns late.

Each approach of the ``approach`` and ``robot`` suites (``afvnn_cli.synth.suite``) is
rendered twice with one seed and through the same codec: as is, and as its *twin*, the
same clip with the object shrunk to nothing (same background, shake, noise). Both run
through ``--params`` (default ``forward-camera``). Per clip, at 6 and 3 frames before
contact (the region's end):

- *share*: ``1 - sum M(twin) / sum M(clip)``, the object's part of the sum;
- *read*: the time to contact the cue read on the clip, seconds (true: 6 or 3 frames);
- *warned*: frames from the first alarm (from 10 frames before the region) to contact;
- *object alone*: the warning the same cue gives on the object's own sum,
  ``max(sum M(clip) - sum M(twin), 0)``, without the gates, i.e. if the background
  were taken out exactly. Where it warns and the clip does not, the background hides
  the object; where it does not warn either, the object itself rises too late.

Usage (about 2 min here; clips go to a temporary directory)::

    python benchmarks/object_share.py [--params forward-camera] [--seed 1]
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from afvnn_cli import pipeline
from afvnn_cli.avcdm.looming import (
    GrowthRate,
    Persistence,
    slope_span,
    time_to_contact,
    window_frames,
)
from afvnn_cli.params import Params, load_params
from afvnn_cli.synth.registry import render
from afvnn_cli.synth.suite import APPROACH, ROBOT, Entry
from afvnn_cli.synth.writer import write_video

WINDOW = 10
"""Frames before the labelled region from which an alarm counts (issue 14's hit window)."""

#: Per scenario, the parameters that shrink its object to nothing and leave the rest.
VANISH: Mapping[str, Mapping[str, Any]] = {
    "ttc-looming": {"size_1s": 1e-4},
    "ttc-ground": {"size_1s": 1e-4},
    "ego-approach": {"object_size": 0.01},
}

#: Frames before contact at which the share and the estimate are shown.
BEFORE = (6, 3)


def warning(alarm: np.ndarray, start: int, contact: int) -> int | None:
    """Frames from the first alarm in ``[start - WINDOW, contact]`` to ``contact``; None: none.

    Examples
    --------
    >>> warning(np.array([0, 0, 1, 1, 0, 0]), start=3, contact=5)
    3
    >>> alarm = np.zeros(20, dtype=int); alarm[0] = 1  # long before the window
    >>> warning(alarm, start=15, contact=19) is None
    True
    """
    hits = np.flatnonzero(alarm[max(0, start - WINDOW):contact + 1])
    return None if len(hits) == 0 else int(contact - (max(0, start - WINDOW) + hits[0]))


def approaches(e: Entry) -> bool:
    """Whether ``e`` is an approach (it has a collision region); it must then be in VANISH."""
    _, regions = render(e.scenario, size=e.size, frames=e.frames, fps=e.fps, **e.params)
    if regions and e.scenario not in VANISH:
        raise SystemExit(f"{e.stem}: no twin for scenario {e.scenario!r}; add it to VANISH")
    return bool(regions)


def cue_alarm(medulla_sum: np.ndarray, fps: float, P: Params) -> np.ndarray:
    """The time-to-contact cue of ``P`` on a sum alone: no expansion, flicker or border gate."""
    growth = GrowthRate(slope_span(P.growth_window, fps), fps, P.growth_floor)
    persist = Persistence(window_frames(P.ttc_persist, fps))
    out = np.zeros(len(medulla_sum), dtype=bool)
    for i, s in enumerate(medulla_sum):
        ttc = time_to_contact(growth.step(np.array([s])), P.ttc_exponent)
        out[i] = persist.step((ttc <= P.ttc_threshold) & (np.array([s]) >= P.ttc_min_level))[0]
    return out


def _run(e: Entry, seed: int, path: Path, params: Params,
         **extra: Any) -> tuple[Any, list[tuple[int, int]]]:
    frames, regions = render(e.scenario, size=e.size, frames=e.frames, fps=e.fps, seed=seed,
                             **{**e.params, **extra})
    write_video(path, frames, e.fps, e.size)
    return pipeline.run(path, params).table, regions


def measure(e: Entry, seed: int, params: Params, tmp: Path) -> dict[str, Any]:
    """The row of :func:`main`'s table for entry ``e``."""
    clip, regions = _run(e, seed, tmp / f"{e.stem}.mp4", params)
    twin, _ = _run(e, seed, tmp / f"{e.stem}_twin.mp4", params, **VANISH[e.scenario])
    (start, contact), = regions
    total = clip["medulla_sum"].to_numpy()
    background = twin["medulla_sum"].to_numpy()
    own = np.maximum(total - background, 0.0)
    row: dict[str, Any] = {
        "clip": e.stem,
        "warned": warning(clip["alarm"].to_numpy(), start, contact),
        "alone": warning(cue_alarm(own, e.fps, params), start, contact),
    }
    for k in BEFORE:
        i = contact - round(k * e.fps / 30.0)
        row[f"share{k}"] = 1.0 - background[i] / total[i] if total[i] > 0 else float("nan")
        row[f"read{k}"] = float(clip["time_to_contact"].iloc[i])
    return row


def _frames(w: int | None) -> str:
    return "none" if w is None else f"{w}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default="forward-camera",
                    help="parameter YAML or shipped table (default forward-camera)")
    ap.add_argument("--seed", type=int, default=1, help="suite seed (default 1)")
    args = ap.parse_args()
    params = load_params(args.params)
    entries = [e for e in (*APPROACH, *ROBOT) if approaches(e)]
    print(f"`--params {args.params}`, suite seed {args.seed}; share and read at 6 and 3 "
          "frames (of 30 fps; 12 and 6 at 60 fps) before contact\n")
    print("| clip | warned (f) | share 6 f | read 6 f (s) | share 3 f | read 3 f (s) "
          "| object alone (f) |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="afvnn-share-") as tmp:
        for e in entries:
            r = measure(e, args.seed, params, Path(tmp))
            print(f"| `{r['clip']}` | {_frames(r['warned'])} | {r['share6']:.2f} | "
                  f"{r['read6']:.2f} | {r['share3']:.2f} | {r['read3']:.2f} | "
                  f"{_frames(r['alone'])} |", flush=True)


if __name__ == "__main__":
    main()
