#!/usr/bin/env bash
# Near misses at a range of offsets: the suite's ttc-near-miss (a dark disc on a texture,
# 320x240, 3 s, approaching at 25 radii/s from 60 radii) with its course 3 to 15 radii
# beside the lens, at 30 and 60 fps, seeds 1-3 (docs/evaluation.md, "Near misses that
# pass wide"). Prints, per offset, the clips alarmed of 6 and their alarmed frames, for
# each configuration. About 1 min here.
#
#   benchmarks/near_misses.sh [OUTDIR]        (default /tmp/afvnn-near-misses)
#
# Environment: CONFIGS, the batch options of each configuration, ';'-separated (default
# forward-camera, forward-camera without ttc_leaving_gate, the paper's table, LGMD).
set -euo pipefail

out=${1:-/tmp/afvnn-near-misses}
IFS=';' read -r -a configs <<< "${CONFIGS:---params forward-camera;--params forward-camera --set ttc_leaving_gate=0;--params table1;--model lgmd}"
rm -rf "$out/clips"
mkdir -p "$out/clips"
for offset in 3 4 5 6 8 10 15; do
  for fps in 30 60; do
    for seed in 1 2 3; do
      afvnn synth "$out/clips" -s ttc-near-miss --name "nm_o${offset}_${fps}fps_s$seed" \
        --seed "$seed" --size 320x240 --fps "$fps" --frames $((fps * 3)) \
        --set offset="$offset" --quiet
    done
  done
done

i=0
for config in "${configs[@]}"; do
  # shellcheck disable=SC2086  # a configuration holds several words on purpose
  afvnn batch "$out/clips" --labels "$out/clips/labels.csv" $config --quiet \
    --json "$out/$i.json" > /dev/null
  python - "$out/$i.json" "$config" <<'PY'
import collections, json, sys
doc = json.load(open(sys.argv[1]))
clips, frames, offsets = collections.Counter(), collections.Counter(), set()
for v in doc["videos"]:
    offset = int(v["name"].split("_o")[1].split("_")[0])
    offsets.add(offset)
    regions = [r for m in v["models"].values() for r in m["detected"]]
    clips[offset] += bool(regions)
    frames[offset] += sum(b - a + 1 for a, b in regions)
cells = " | ".join(f"{k}: {clips[k]}/6 ({frames[k]} f)" for k in sorted(offsets))
print(f"{sys.argv[2]:45s} | {cells}")
PY
  i=$((i + 1))
done
