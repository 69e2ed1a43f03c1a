#!/usr/bin/env bash
# Fit and cross-validate the forward-camera configuration and the LGMD baseline with the same
# budget and the same folds (docs/evaluation.md, "Forward-camera configuration").
#
#   benchmarks/tune_forward_camera.sh [OUTDIR]        (default /tmp/afvnn-tune)
#
# Environment: AFVNN_REAL_CLIPS (default ../shared/data/real-clips beside the repository),
# TRIALS (40), JOBS (2), SEED (1: the fold and sampler seeds), REPEATS (1: with R, each
# model's cross-validation runs R times, repeat r on the folds of seed + r - 1, and the
# held-out score is their mean, since one 40-trial cross-validation's figure moves with
# its split and the sampler's path, docs/evaluation.md). About 6 min on 2 idle cores with
# REPEATS=1, 15 with 3 (1.8-2.3 s a trial for AFVNN, 0.2 s for LGMD, on the 24 real clips
# plus the 55-clip suite; 2026-12-24); with the wall suite and the surface cue (round 25)
# 41 min with REPEATS=3 on a busy machine (6.0 s a trial, 0.4 s for LGMD; 2026-12-25).
# The real clips are read in place, never copied.
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-/tmp/afvnn-tune}
clips=${AFVNN_REAL_CLIPS:-$here/../shared/data/real-clips}
trials=${TRIALS:-40}
jobs=${JOBS:-2}
seed=${SEED:-1}
repeats=${REPEATS:-1}
mkdir -p "$out"

# A fresh suite each time: 'afvnn synth' merges into an existing labels.csv. The wall
# suite (round 25) holds what only the surface cue warns, so that its two values are
# fitted on clips that can reward them.
rm -rf "$out/suite-all" "$out/suite-wall"
afvnn synth "$out/suite-all" --suite all --seed 1 --quiet
afvnn synth "$out/suite-wall" --suite wall --seed 1 --quiet

cat > "$out/space-forward-camera.yaml" <<'YAML'
search: [ttc_threshold, ttc_min_level, growth_window, growth_floor, ttc_expansion_gate, ttc_persist,
         ttc_local_threshold, ttc_local_expansion_gate, ttc_local_radius,
         ttc_surface_threshold, ttc_surface_fit]
ttc_threshold: {low: 0.2, high: 3.0, log: true}
ttc_min_level: {low: 0.001, high: 2.0, log: true}
growth_window: [0.1, 0.6]
growth_floor: {low: 0.0001, high: 0.5, log: true}
ttc_expansion_gate: [-1.0, 0.6]
ttc_persist: [0.0, 0.3]
ttc_local_threshold: [0.0, 1.0]
ttc_local_expansion_gate: [0.3, 0.9]
ttc_local_radius: [3.0, 10.0]
ttc_surface_threshold: [0.0, 1.5]
ttc_surface_fit: [0.3, 0.8]
YAML

# Same clips and seed, so the same folds for both models.
common=(--trials "$trials" --folds 3 --repeats "$repeats" --seed "$seed" --jobs "$jobs"
        --cache "$out/frames")
afvnn tune "$clips" "$out/suite-all" "$out/suite-wall" --model afvnn --params forward-camera \
    --space "$out/space-forward-camera.yaml" --keep-tuned "${common[@]}" \
    --out "$out/forward-camera.yaml" --report "$out/forward-camera.md" \
    --json "$out/forward-camera.json"
afvnn tune "$clips" "$out/suite-all" "$out/suite-wall" --model lgmd "${common[@]}" \
    --out "$out/lgmd.yaml" --report "$out/lgmd.md" --json "$out/lgmd.json"
echo "reports: $out/forward-camera.md $out/lgmd.md"
