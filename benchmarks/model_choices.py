"""Evidence for the readings of the paper's open points (docs/model.md).

Runs every reading over the stimulus suite (rendered in memory at 128x128, several
seeds and variants) and over the real clips when ``../shared/data/real-clips`` is
present, and prints a Markdown table:

    python benchmarks/model_choices.py [--real DIR] [--seeds 3] [--only NAME ...]

Each row changes the default (afvnn_cli/configs/table1.yaml) in one place, or names a whole
reading. Success is the paper's Table 2 rule (afvnn_cli.evaluation.metrics);
"found" counts positives whose true region holds an alarm, "alarmed" counts
negatives with any alarm, "FA" counts alarm regions outside every true region.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from afvnn_cli.evaluation.metrics import score_video, totals
from afvnn_cli.labels import read_labels
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.params import Params
from afvnn_cli.pipeline import run
from afvnn_cli.regions import regions_from_flags
from afvnn_cli.synth import SCENARIOS, render

LITERAL = {"correlator_sign": 1, "lobula_input": "difference", "direction_sign": 1,
           "direction_input": "difference"}

READINGS: dict[str, dict[str, Any]] = {
    "default (table1.yaml)": {},
    "as printed (literal.yaml)": LITERAL,
    "correlator_sign=+1": {"correlator_sign": 1},
    "lobula_input=difference": {"lobula_input": "difference"},
    "direction_input=difference": {"direction_input": "difference"},
    "direction_sign=+1": {"direction_sign": 1},
    "shunting=literal": {"shunting": "literal"},
    "luminance_scale=8bit": {"luminance_scale": "8bit"},
    "border=zero": {"border": "zero"},
    "border=mean-existing": {"border": "mean-existing"},
    "medulla_sigmoid=exp(1-m)": {"medulla_sigmoid": "exp(1-m)"},
    "spike_at_zero=true": {"spike_at_zero": True},
    "lambda=0": {"lam": 0.0},
    "option: medulla_response=rectified": {"medulla_response": "rectified"},
    "option: alarm_rule=spikes": {"alarm_rule": "spikes"},
    "option: rectified + alarm_rule=spikes": {"medulla_response": "rectified",
                                              "alarm_rule": "spikes"},
    "option: alarm_rule=direction-or-expansion": {"alarm_rule": "direction-or-expansion"},
    "option: direction-or-expansion, threshold 0.3": {"alarm_rule": "direction-or-expansion",
                                                      "expansion_threshold": 0.3},
}

VARIANTS: dict[str, list[dict[str, Any]]] = {
    "translation-far": [{"direction": a} for a in range(0, 360, 45)],
    "translation-near": [{"direction": a} for a in range(0, 360, 90)],
}


def suite(seeds: int) -> list[tuple[str, list[np.ndarray], list[tuple[int, int]]]]:
    """Every scenario at 128x128, 25 fps, 60 frames, over seeds and direction variants."""
    clips = []
    for name in SCENARIOS:
        for seed in range(seeds):
            for extra in VARIANTS.get(name, [{}]):
                frames, regions = render(name, size=(128, 128), frames=60, fps=25.0,
                                         seed=seed, **extra)
                tag = ",".join(f"{k}={v}" for k, v in extra.items())
                clips.append((f"{name}[{seed}{',' + tag if tag else ''}]", list(frames),
                              regions))
    return clips


def score_synth(params: Params, clips: list) -> tuple[Any, dict[str, list[str]]]:
    scores, per_scenario = [], {}
    for name, frames, truth in clips:
        model = AFVNNModel(params)
        alarms = [int(model.step(f[None])["alarm"][0]) for f in frames]
        s = score_video(truth, regions_from_flags(alarms), len(frames), 25.0, tolerance=2)
        scores.append(s)
        base = name.split("[")[0]
        bad = (not s.negative and (s.success or 0) == 0) or (s.negative and s.alarmed)
        per_scenario.setdefault(base, []).append("x" if bad else ".")
    return totals(scores), per_scenario


def score_real(params: Params, folder: Path) -> Any:
    labels = read_labels(folder / "labels.csv")
    scores = []
    for video, truth in sorted(labels.items()):
        res = run(folder / video, params)
        scores.append(score_video(truth, res.regions, res.frames, res.info.fps, tolerance=3))
    return totals(scores)


def _cell(t: Any) -> str:
    success = 100 * t.score_sum / t.regions if t.regions else 0.0
    return (f"{t.found + t.partial}/{t.regions} | {success:.0f} % | "
            f"{t.negatives_alarmed}/{t.negatives} | {t.false_alarms}")


def potentials(clips: list) -> None:
    """Peak membrane potential before contact on approaches vs on negatives, per reading."""
    print("\n| reading | approach: peak Y_lob before contact | negatives: peak Y_lob | "
          "approach: min Y_lob |")
    print("|---|---|---|---|")
    for name in ("default (table1.yaml)", "as printed (literal.yaml)", "correlator_sign=+1",
                 "lobula_input=difference"):
        params = Params().replace(**READINGS[name])
        pos, neg, low = [], [], []
        for _, frames, truth in clips:
            model = AFVNNModel(params)
            y = np.array([model.step(f[None])["membrane_potential"][0] for f in frames])
            if truth:
                a, b = truth[0]
                pos.append(y[a:b + 1].max())
                low.append(y[a:b + 1].min())
            else:
                neg.append(y.max())
        print(f"| {name} | {np.median(pos):+.2f} (median) | {np.median(neg):+.2f} (median), "
              f"{max(neg):+.2f} (max) | {np.median(low):+.2f} (median) |")


def directions() -> None:
    """Share of frames whose direction lies within 45 degrees of a translating bar's."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from helpers import bar_frames

    print("\n| reading | frames within 45 deg of the bar's motion (8 directions) |")
    print("|---|---|")
    for name in ("default (table1.yaml)", "direction_input=difference", "direction_sign=+1"):
        params = Params().replace(**READINGS[name])
        hits = total = 0
        for angle in range(0, 360, 45):
            model = AFVNNModel(params)
            for f in bar_frames(angle):
                r = model.step(f[None])
                h, v = r["direction_h"][0], r["direction_v"][0]
                if abs(h) + abs(v) > 1e-3:
                    err = (np.degrees(np.arctan2(v, h)) - angle + 180) % 360 - 180
                    hits += abs(err) <= 45
                    total += 1
        print(f"| {name} | {100 * hits / total:.0f} % of {total} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = Path(__file__).resolve().parents[1]
    ap.add_argument("--real", type=Path, default=here.parent / "shared" / "data" / "real-clips")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--only", nargs="*", help="reading names to run (default: all)")
    args = ap.parse_args(argv)
    clips = suite(args.seeds)
    real = args.real if (args.real / "labels.csv").exists() else None
    print(f"stimulus suite: {len(clips)} clips; real clips: {real or 'absent'}\n")
    head = "| reading | synth found | synth success | synth negatives alarmed | synth FA |"
    if real:
        head += " real found | real success | real negatives alarmed | real FA |"
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    failures = {}
    for name, change in READINGS.items():
        if args.only and name not in args.only:
            continue
        params = Params().replace(**change)
        t, per = score_synth(params, clips)
        failures[name] = per
        row = f"| {name} | {_cell(t)} |"
        if real:
            row += f" {_cell(score_real(params, real))} |"
        print(row, flush=True)
    print("\nPer scenario (x = positive missed or negative alarmed), default reading:")
    for scen, marks in failures.get("default (table1.yaml)", {}).items():
        print(f"  {scen:18s} {''.join(marks)}")
    if not args.only:
        potentials(clips)
        directions()
    return 0


if __name__ == "__main__":
    sys.exit(main())
