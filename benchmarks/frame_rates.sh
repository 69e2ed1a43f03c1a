#!/usr/bin/env bash
# How much warning the time-to-contact cue gives at each frame rate: the sensitivity disc of
# benchmarks/approach_sensitivity.sh (ttc-looming, 320x240, 3 s, contact 0.3 s before the
# end) and one twice its size, rendered at 10, 15, 20, 25, 30 and 60 fps, 3 seeds each, and
# scored as docs/evaluation.md scores them ("Filmed differently"): the frames and seconds
# from the first alarm to contact, the seeds' range. About 30 s here.
#
#   benchmarks/frame_rates.sh [OUTDIR]     (default /tmp/afvnn-frame-rates)
#
# Environment: PARAMS (default forward-camera), SEEDS (default "11 12 13").
set -euo pipefail

out=${1:-/tmp/afvnn-frame-rates}
params=${PARAMS:-forward-camera}
read -r -a seeds <<< "${SEEDS:-11 12 13}"
rates=(10 15 20 25 30 60)
rm -rf "$out/clips"
mkdir -p "$out/clips"

for fps in "${rates[@]}"; do
  for size in 0.01 0.02; do
    for seed in "${seeds[@]}"; do
      afvnn synth "$out/clips" -s ttc-looming --name "d${size}_f${fps}__s$seed" --seed "$seed" \
        --size 320x240 --fps "$fps" --frames $((3 * fps)) --set "size_1s=$size" --quiet
    done
  done
done
afvnn batch "$out/clips" --labels "$out/clips/labels.csv" --params "$params" --tolerance 10 \
  --jobs 2 --quiet --json "$out/report.json" > /dev/null

python - "$out/report.json" "${rates[@]}" <<'PY'
import json, sys

report, rates = sys.argv[1], sys.argv[2:]
cells = {}
for video in json.load(open(report))["videos"]:
    (model,) = video["models"].values()
    region = model["metrics"]["regions"][0]
    key = video["name"].split("__s")[0]
    cells.setdefault(key, []).append((region["latency_frames"], region["latency_s"]))


def cell(values):
    if any(f is None for f, _ in values):
        return "missed on " + str(sum(f is None for f, _ in values))
    frames = sorted(f for f, _ in values)
    secs = sorted(s for _, s in values)
    f = f"{frames[0]}" if frames[0] == frames[-1] else f"{frames[0]}–{frames[-1]}"
    s = f"{secs[0]:.2g}" if secs[0] == secs[-1] else f"{secs[0]:.2g}–{secs[-1]:.2g}"
    return f"{f} f, {s} s"


print("| fps | " + " | ".join(rates) + " |")
print("|---" * (len(rates) + 1) + "|")
for size, label in (("0.01", "default disc (size_1s 0.01)"), ("0.02", "twice the size (0.02)")):
    print(f"| {label} | " + " | ".join(cell(cells[f"d{size}_f{r}"]) for r in rates) + " |")
PY
