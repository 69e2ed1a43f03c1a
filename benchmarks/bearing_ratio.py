"""Whether an image cue can tell the suite's near miss from its rolling ball.

An object whose course passes ``d`` of its radii beside the lens images at ``d`` image
radii from the point it heads for, and both scale as 1 / distance: its image's centre
drifts ``d`` times as fast as its radius grows (far from the camera). The suite's near
miss (``ttc_near_miss``) passes 3 radii beside the lens; its rolling ball
(``ttc_ground_ball``, a collision) passes 1.5 radii below it, since the camera is 2.5
ball radii above the floor, and strikes the robot's body. So a bearing cue would have to
split drift / growth at about 2.

Per clip of the approach suite, over the first half of its alarmed frames under
``--params``: the drift of the centre of the strongest medulla cells (|M| at least half
the frame's largest), in cells a second, its spread's growth, and their ratio (medians;
least-squares slopes over ``growth_window``). About 1 min a seed here::

    python benchmarks/bearing_ratio.py [--params forward-camera] [--seed 1 2 ...]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from afvnn_cli import pipeline
from afvnn_cli.avcdm.looming import slope_span, slope_weights
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import load_params
from afvnn_cli.synth.registry import render
from afvnn_cli.synth.suite import APPROACH, ROBOT
from afvnn_cli.synth.writer import write_video

#: Clip stems and the true offset of their course from the lens, in object radii.
CLIPS = {"ttc_near_miss": 3.0, "ttc_ground_ball": 1.5, "ttc_disc_offcentre": 0.0,
         "robot_oncoming": None}


class _Recording(AFVNNModel):
    """The shipped model, keeping each frame's medulla output (held between steps)."""

    def reset(self) -> None:
        super().reset()
        self.maps: list[np.ndarray] = []

    def _step(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        record = super()._step(frames)
        assert self._out is not None
        self.maps.append(np.abs(self._out.medulla[0]).astype(np.float64))
        return record


def strongest_moments(maps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centre ``(T, 2)`` and spread ``(T,)`` (the larger axis' std), in cells, of the
    cells of each frame of ``maps`` (``|M|``, ``(T, R, S)``) at least half its largest."""
    T, R, S = maps.shape
    half = 0.5 * maps.reshape(T, -1).max(axis=1)
    w = np.where(maps >= half[:, None, None], maps, 0.0)
    total = np.maximum(w.sum(axis=(1, 2)), 1e-300)
    rows, cols = w.sum(axis=2) / total[:, None], w.sum(axis=1) / total[:, None]
    centre = np.stack([rows @ np.arange(R), cols @ np.arange(S)], axis=1)
    var = np.stack([rows @ np.arange(R) ** 2, cols @ np.arange(S) ** 2], axis=1) - centre ** 2
    return centre, np.sqrt(np.maximum(var, 0.0)).max(axis=1)


def slopes(x: np.ndarray, span: int, fps: float) -> np.ndarray:
    """Least-squares slope per second over the last ``span`` values, along axis 0 (NaN
    until ``span`` came)."""
    out = np.full(x.shape, np.nan)
    w = slope_weights(span, fps)
    for i in range(span - 1, len(x)):
        out[i] = w @ x[i - span + 1:i + 1]
    return out


def measure(stem: str, seed: int, params_name: str, tmp: Path) -> tuple[float, float] | None:
    """Median drift and growth (cells/s) over the first half of the clip's alarms."""
    e = next(e for e in (*APPROACH, *ROBOT) if e.stem == stem)
    frames, _ = render(e.scenario, size=e.size, frames=e.frames, fps=e.fps, seed=seed,
                       **e.params)
    path = tmp / f"{stem}.mp4"
    write_video(path, frames, e.fps, e.size)
    model = _Recording(load_params(params_name))
    table = pipeline.run_models(path, [model], [[]])[0].table
    alarmed = np.flatnonzero(table["alarm"].to_numpy())
    if len(alarmed) == 0:
        return None
    centre, spread = strongest_moments(np.stack(model.maps))
    span = slope_span(model.params.growth_window, e.fps)
    first = alarmed[:max(1, len(alarmed) // 2)]
    drift = np.hypot(*slopes(centre, span, e.fps)[first].T)
    return float(np.median(drift)), float(np.median(slopes(spread, span, e.fps)[first]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default="forward-camera",
                    help="parameter YAML or shipped table (default forward-camera)")
    ap.add_argument("--seed", type=int, nargs="+", default=[1, 2], help="suite seeds")
    args = ap.parse_args()
    print("| seed | clip | offset (radii) | drift (cells/s) | growth (cells/s) | ratio |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="afvnn-bearing-") as tmp:
        for seed in args.seed:
            for base, offset in CLIPS.items():
                for fps in (30, 60):
                    stem = f"{base}_{fps}fps"
                    got = measure(stem, seed, args.params, Path(tmp))
                    where = "-" if offset is None else f"{offset:g}"
                    if got is None:
                        print(f"| {seed} | `{stem}` | {where} | no alarm | | |", flush=True)
                        continue
                    drift, growth = got
                    ratio = f"{drift / growth:.1f}" if growth > 0 else "growth <= 0"
                    print(f"| {seed} | `{stem}` | {where} | {drift:.1f} | {growth:.1f} | "
                          f"{ratio} |", flush=True)


if __name__ == "__main__":
    main()
