#!/usr/bin/env bash
# Objects entering a still view: the negatives on which the time-to-contact cue is weakest
# (docs/evaluation.md, "Forward-camera configuration"). Renders 39 clips (a translation-near
# grid over radius, speed, direction and background; 2 translation-far; a fast crossing
# walker; seed 3) and counts the clips each configuration alarms on. About 1 min here.
#
#   benchmarks/entering_objects.sh [OUTDIR]        (default /tmp/afvnn-entering)
#
# Environment: FPS, the clips' frame rate (default: afvnn synth's 25, where the pooled
# retina runs; 30 for the full one); CONFIGS, the batch options of each configuration,
# ';'-separated (default the paper's table, forward-camera, LGMD).
set -euo pipefail

out=${1:-/tmp/afvnn-entering}
IFS=';' read -r -a configs <<< "${CONFIGS:---params table1;--params forward-camera;--model lgmd}"
rm -rf "$out/clips"
mkdir -p "$out/clips"
for r in 0.1 0.18 0.3; do
  for speed in 0.01 0.02 0.04; do
    for dir in 0 90; do
      for bg in texture uniform; do
        afvnn synth "$out/clips" ${FPS:+--fps "$FPS"} -s translation-near --name "tn_${r}_${speed}_${dir}_${bg}" \
          --seed 3 --set radius=$r --set speed=$speed --set direction=$dir \
          --set background=$bg --quiet
      done
    done
  done
done
for r in 0.05 0.1; do
  afvnn synth "$out/clips" ${FPS:+--fps "$FPS"} -s translation-far --name "tf_$r" --seed 3 --set radius=$r --quiet
done
afvnn synth "$out/clips" ${FPS:+--fps "$FPS"} -s crossing-walker --name cw_fast --seed 3 --set speed=0.012 --quiet

for config in "${configs[@]}"; do
  name=$(echo "$config" | tr -d ' -' | sed 's/params//; s/model//')
  # shellcheck disable=SC2086  # a configuration holds several words on purpose
  afvnn batch "$out/clips" --labels "$out/clips/labels.csv" $config --quiet \
    --json "$out/$name.json" > /dev/null
  python - "$out/$name.json" "$config" <<'PY'
import json, sys
doc = json.load(open(sys.argv[1]))
videos = doc["videos"]
alarmed = [v for v in videos if any(m["metrics"]["alarmed"] for m in v["models"].values())]
print(f"{sys.argv[2]:24s} alarmed on {len(alarmed)}/{len(videos)} negatives")
PY
done
