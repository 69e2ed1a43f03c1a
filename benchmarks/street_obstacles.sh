#!/usr/bin/env bash
# Obstacles ahead of a moving camera, drawn away from the suite's one street (docs/model.md,
# "The block cue"): ego-approach with one parameter changed at a time (obstacle half-width
# 0.3 or 1.0 m, camera speed 8 or 20 m/s, obstacle standing or coming at 6 m/s, 0.5 m off
# the camera's line), and the negatives of the same street (a pedestrian passing 2-3.5 m
# beside the camera, or slowly; cruising; turning at 20 deg/s). 320x240 at 30 fps, 3 s,
# seeds 21 and 22 (nothing was fitted on them). Scored as docs/evaluation.md scores the
# suite: collisions hit (from 10 frames before the region up to contact), how many >= 3
# frames before contact, negatives alarmed, and the clips short of that. About 1 min here.
#
#   benchmarks/street_obstacles.sh [OUTDIR]        (default /tmp/afvnn-street)
#
# Environment: CONFIGS, the batch options of each configuration, ';'-separated (default
# "--params forward-camera;--params forward-camera --set ttc_local_threshold=0"); FPS, the
# frame rate of the clips (default 30; the 3 s and the scoring stay the same).
set -euo pipefail

out=${1:-/tmp/afvnn-street}
IFS=';' read -r -a configs <<< "${CONFIGS:---params forward-camera;--params forward-camera --set ttc_local_threshold=0}"
fps=${FPS:-30}
rm -rf "$out/clips"
mkdir -p "$out/clips"

# name, scenario, then the parameters that differ from the scenario's defaults.
variants=(
  "eo_os03 ego-approach object_size=0.3"
  "eo_os10 ego-approach object_size=1.0"
  "eo_sp8 ego-approach speed=8"
  "eo_sp20 ego-approach speed=20"
  "eo_ob0 ego-approach object_speed=0"
  "eo_ob6 ego-approach object_speed=6"
  "eo_xo05 ego-approach x_offset=0.5"
  "enm_nm35 ego-near-miss x_offset=-3.5"
  "enm_nm25 ego-near-miss x_offset=-2.5"
  "enm_nm20 ego-near-miss x_offset=2.0"
  "enm_slow ego-near-miss object_speed=3"
  "cruise ego-cruise"
  "turn ego-cruise yaw_rate=20"
)
for seed in 21 22; do
  for variant in "${variants[@]}"; do
    read -r -a words <<< "$variant"
    sets=()
    for kv in "${words[@]:2}"; do sets+=(--set "$kv"); done
    afvnn synth "$out/clips" -s "${words[1]}" --name "${words[0]}__s$seed" --seed "$seed" \
      --size 320x240 --fps "$fps" --frames $((3 * fps)) "${sets[@]}" --quiet
  done
done

for i in "${!configs[@]}"; do
  # shellcheck disable=SC2086  # a config holds several words on purpose
  afvnn batch "$out/clips" --labels "$out/clips/labels.csv" ${configs[$i]} --tolerance 10 \
    --jobs 2 --quiet --json "$out/config$i.json" > /dev/null
  python "$(dirname "$0")/hits.py" "$out/config$i.json" "${configs[$i]}"
done
