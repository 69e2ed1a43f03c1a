#!/usr/bin/env bash
# How the warning before contact depends on the approach: the suite's constant-speed disc
# (ttc-looming, 320x240 at 30 fps, 90 frames, contact at frame 80) varied one parameter at
# a time (size, contrast, sensor noise, background, position, camera or object shake), 3
# seeds each, scored as docs/evaluation.md ("How much warning, and what takes it away")
# scores it: frames from the first alarm to contact, per seed ("-": no alarm from 10
# frames before the labelled region up to contact). About 1 min here.
#
#   benchmarks/approach_sensitivity.sh [OUTDIR]     (default /tmp/afvnn-sensitivity)
#
# Environment: AFVNN_PARAMS, an AFVNN table to add a column for (e.g. forward-camera with
# growth_floor 0.001 and ttc_min_level 0.01, its values before round 6); LGMD_PARAMS, an
# LGMD table to add a column for (e.g. the lgmd.yaml that benchmarks/tune_forward_camera.sh
# fits); SEEDS (default "11 12 13").
set -euo pipefail

out=${1:-/tmp/afvnn-sensitivity}
read -r -a seeds <<< "${SEEDS:-11 12 13}"
rm -rf "$out/clips" "$out/order"
mkdir -p "$out/clips"

# name, then the scenario parameters that differ from ttc-looming's defaults.
variants=(
  "default"
  "size_1s_0.005 size_1s=0.005"
  "size_1s_0.02 size_1s=0.02"
  "size_1s_0.04 size_1s=0.04"
  "object_110_on_150 object_level=110"
  "object_130_on_150 object_level=130"
  "bright_square shape=square object_level=220"
  "noise_6 noise=6"
  "bg_contrast_60 bg_contrast=60"
  "fine_texture texture_scale=0.05"
  "uniform_background background=uniform"
  "near_corner cx=0.15 cy=0.2"
  "shake_0.002 shake=0.002"
  "shake_0.004 shake=0.004"
  "shake_0.008 shake=0.008"
  "object_shake_0.004 object_shake=0.004"
  "object_shake_0.008 object_shake=0.008"
)
for variant in "${variants[@]}"; do
  read -r -a words <<< "$variant"
  echo "${words[0]}" >> "$out/order"
  sets=()
  for kv in "${words[@]:1}"; do sets+=(--set "$kv"); done
  for seed in "${seeds[@]}"; do
    afvnn synth "$out/clips" -s ttc-looming --name "${words[0]}__s$seed" --seed "$seed" \
      --size 320x240 --fps 30 --frames 90 "${sets[@]}" --quiet
  done
done

configs=("--params forward-camera")
[ -n "${AFVNN_PARAMS:-}" ] && configs+=("--params $AFVNN_PARAMS")
configs+=("--params table1" "--model lgmd")
[ -n "${LGMD_PARAMS:-}" ] && configs+=("--model lgmd --lgmd-params $LGMD_PARAMS")
for i in "${!configs[@]}"; do
  # shellcheck disable=SC2086  # a config holds several words on purpose
  afvnn batch "$out/clips" --labels "$out/clips/labels.csv" ${configs[$i]} --tolerance 10 \
    --jobs 2 --quiet --json "$out/config$i.json" > /dev/null
done

python - "$out" "${configs[@]}" <<'PY'
import json, sys

out, configs = sys.argv[1], sys.argv[2:]
rows = {}
order = open(f"{out}/order").read().split()
for i, config in enumerate(configs):
    for video in json.load(open(f"{out}/config{i}.json"))["videos"]:
        (model,) = video["models"].values()
        lat = model["metrics"]["regions"][0]["latency_frames"]
        variant = video["name"].split("__s")[0]
        rows.setdefault(variant, {}).setdefault(config, []).append("-" if lat is None else str(lat))
print("| approach | " + " | ".join(configs) + " |")
print("|---" * (len(configs) + 1) + "|")
for variant in order:
    print(f"| {variant} | " + " | ".join(", ".join(rows[variant][c]) for c in configs) + " |")
PY
